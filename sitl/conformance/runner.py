"""Runs the scripts on one MAVLink connection (the shell shared by ``record`` and ``replay``).

pymavlink, one thread: every wait pumps the link, keeps the vehicle's armed bit, relative
altitude and landed state, and sends the GCS heartbeat once a second (PX4 and ArduCopter watch
for it before they arm).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

os.environ.setdefault("MAVLINK20", "1")  # mission_type and the other extensions
from pymavlink import mavutil

from sitl.conformance import normalize as norm
from sitl.conformance.scripts import Context, Script, Step, request_record

mavlink: Any = mavutil.mavlink

GCS_SYSID = 245
GCS_COMPID = 190


@dataclass
class VehicleState:
    armed: bool | None = None
    relative_alt_m: float | None = None
    heartbeat: dict[str, Any] | None = None
    extended: dict[str, Any] | None = None


@dataclass
class Session:
    """One connection to one vehicle (system `sysid`, autopilot component 1)."""

    url: str
    sysid: int = 1
    log: Callable[[str], None] = print
    state: VehicleState = field(default_factory=VehicleState)

    def __post_init__(self) -> None:
        self.conn: Any = mavutil.mavlink_connection(self.url, source_system=GCS_SYSID, source_component=GCS_COMPID,
                                                    dialect="common")
        self._last_heartbeat = 0.0

    def close(self) -> None:
        self.conn.close()

    # --- the link ---------------------------------------------------------------------------

    def _beat(self) -> None:
        now = time.monotonic()
        if now - self._last_heartbeat >= 1.0 and self.conn.mav is not None:
            try:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self._last_heartbeat = now
            except OSError:  # udpin before the vehicle's first packet: nowhere to send yet
                pass

    def recv(self, timeout: float) -> Any | None:
        """The next message from the vehicle (any component), or None after `timeout`."""
        deadline = time.monotonic() + timeout
        while True:
            self._beat()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=min(left, 0.2))
            if msg is None or msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != self.sysid:
                continue
            self._track(msg)
            return msg

    def _track(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.type != mavlink.MAV_TYPE_GCS:
            self.state.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            self.state.heartbeat = msg.to_dict()
        elif kind == "GLOBAL_POSITION_INT":
            self.state.relative_alt_m = msg.relative_alt / 1000.0
        elif kind == "EXTENDED_SYS_STATE":
            self.state.extended = msg.to_dict()

    def drain(self) -> None:
        """Drop what is queued, so an old answer cannot pass for the next one."""
        deadline = time.monotonic() + 0.3
        while time.monotonic() < deadline and self.recv(0.02) is not None:
            pass

    def wait_heartbeat(self, timeout: float = 60.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.recv(1.0)
            if msg is not None and msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                return True
        return False

    def send(self, kind: str, fields: dict[str, Any]) -> None:
        cls = getattr(mavlink, f"MAVLink_{kind.lower()}_message")
        values = {k: (v.encode() if isinstance(v, str) else v) for k, v in fields.items()}
        self.conn.mav.send(cls(**values))

    # --- one step ---------------------------------------------------------------------------

    def autopilot_version(self) -> dict[str, Any]:
        """AUTOPILOT_VERSION (REQUEST_MESSAGE 148), as the fixture header keeps it."""
        for _ in range(5):
            self.send("COMMAND_LONG", {"target_system": self.sysid, "target_component": 1,
                                       "command": mavlink.MAV_CMD_REQUEST_MESSAGE, "confirmation": 0,
                                       "param1": 148.0, "param2": 0.0, "param3": 0.0, "param4": 0.0,
                                       "param5": 0.0, "param6": 0.0, "param7": 0.0})
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                msg = self.recv(deadline - time.monotonic())
                if msg is not None and msg.get_type() == "AUTOPILOT_VERSION":
                    return version_record(msg.to_dict())
        return {}

    def _matches(self, msg: Any, step: Step) -> bool:
        assert step.expect is not None
        if msg.get_type() not in step.expect.types:
            return False
        d = msg.to_dict()
        for k, v in step.expect.match.items():
            if d.get(k, 0) != v:
                return False
        if msg.get_type() == "COMMAND_ACK" and msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
            return False  # the final answer follows
        return True

    def run_once(self, step: Step) -> dict[str, Any]:
        """The normalized answer, with the raw message(s) under "raw" (kept in the fixture, so a
        better normalization can be applied later without recording again)."""
        self.drain()
        if step.send is not None:
            self.send(step.send.type, dict(step.send.fields))
        if step.wait is not None:
            return self._wait(step)
        if step.expect is None:
            return dict(norm.NO_ANSWER)
        ex = step.expect
        if ex.collect_s > 0:
            got: list[dict[str, Any]] = []
            deadline = time.monotonic() + ex.collect_s
            while time.monotonic() < deadline:
                msg = self.recv(deadline - time.monotonic())
                if msg is not None and self._matches(msg, step):
                    got.append(msg.to_dict())
            return {"answers": norm.unique([norm.normalize(m) for m in got]), "raw": got}
        deadline = time.monotonic() + ex.timeout_s
        while time.monotonic() < deadline:
            msg = self.recv(deadline - time.monotonic())
            if msg is not None and self._matches(msg, step):
                return {**norm.normalize(msg.to_dict()), "raw": msg.to_dict()}
        return dict(norm.NO_ANSWER)

    def _wait(self, step: Step) -> dict[str, Any]:
        w = step.wait
        assert w is not None
        start = time.monotonic()
        deadline = start + w.timeout_s
        if w.kind == "state":
            self.state.heartbeat = self.state.extended = None
        while True:
            s = self.state
            if w.kind == "armed" and s.armed:
                return {"wait": w.kind, "reached": True}
            if w.kind == "disarmed" and s.armed is False:
                return {"wait": w.kind, "reached": True}
            if w.kind == "alt_above" and s.relative_alt_m is not None and s.relative_alt_m >= w.value:
                return {"wait": w.kind, "reached": True}
            if w.kind == "seconds" and time.monotonic() - start >= w.value:
                return {"wait": w.kind, "reached": True}
            if w.kind == "state" and s.heartbeat is not None and s.extended is not None:
                hb, ext = norm.normalize(s.heartbeat), norm.normalize(s.extended)
                return {"wait": "state", "armed": hb["armed"], "custom_mode": hb["custom_mode"],
                        "system_status": hb["system_status"], "landed_state": ext["landed_state"],
                        "raw": {"heartbeat": s.heartbeat, "extended": s.extended}}
            if time.monotonic() >= deadline:
                if w.kind == "state":
                    hb = norm.normalize(s.heartbeat) if s.heartbeat else {}
                    return {"wait": "state", "armed": hb.get("armed"), "custom_mode": hb.get("custom_mode"),
                            "system_status": hb.get("system_status"), "landed_state": None}
                return {"wait": w.kind, "reached": False}
            self.recv(min(0.2, max(0.01, deadline - time.monotonic())))

    def run_step(self, step: Step) -> tuple[dict[str, Any], int]:
        """The step's answer and how many attempts it took (setup steps retry until `want`)."""
        answer: dict[str, Any] = {}
        for attempt in range(1, max(1, step.attempts) + 1):
            answer = self.run_once(step)
            if step.want is None or norm.contains(answer, step.want):
                return answer, attempt
            if attempt < step.attempts:
                pause = time.monotonic() + step.retry_s
                while time.monotonic() < pause:
                    self.recv(pause - time.monotonic())
        return answer, max(1, step.attempts)

    def run_scripts(self, scripts: tuple[Script, ...], only: set[str] | None = None) -> tuple[list[dict[str, Any]],
                                                                                                  list[dict[str, Any]]]:
        """Every exchange of every script; and the scripts stopped early because a setup step failed."""
        exchanges: list[dict[str, Any]] = []
        aborted: list[dict[str, Any]] = []
        for script in scripts:
            if only is not None and script.name not in only:
                continue
            self.log(f"conformance: script {script.name}")
            for step in script.steps:
                try:
                    answer, attempts = self.run_step(step)
                except Exception as exc:  # noqa: BLE001 - one broken step must not lose the recording
                    why = f"{type(exc).__name__}: {exc} (the vehicle is gone?)"
                    self.log(f"  ABORT the session at {script.name} / {step.name}: {why}")
                    aborted.append({"script": script.name, "step": step.name, "reason": why})
                    return exchanges, aborted
                raw = answer.pop("raw", None)
                record: dict[str, Any] = {"script": script.name, "phase": step.phase, "step": step.name,
                                          "request": request_record(step), "answer": answer}
                if step.setup:
                    record["setup"] = True
                    record["attempts"] = attempts
                if raw is not None:
                    record["raw"] = norm.jsonable(raw)
                exchanges.append(record)
                self.log(f"  {step.phase:16} {step.name}: {compact(answer)}"
                         + (f" ({attempts} attempts)" if attempts > 1 else ""))
                if step.want is not None and not norm.contains(answer, step.want):
                    why = f"setup step {step.name!r} never answered {dict(step.want)} (last: {compact(answer)})"
                    self.log(f"  ABORT {script.name}: {why}")
                    aborted.append({"script": script.name, "step": step.name, "reason": why})
                    break
        return exchanges, aborted


def version_record(v: dict[str, Any]) -> dict[str, Any]:
    """AUTOPILOT_VERSION's identifying fields, flight_sw_version also as text (major.minor.patch-type)."""
    sw = int(v.get("flight_sw_version", 0))
    kinds = {0: "dev", 64: "alpha", 128: "beta", 192: "rc", 255: "official"}
    custom = bytes(int(b) & 0xFF for b in v.get("flight_custom_version", []))
    return {
        "flight_sw_version": sw,
        "flight_sw_version_text": (f"{sw >> 24 & 0xFF}.{sw >> 16 & 0xFF}.{sw >> 8 & 0xFF}"
                                   f"-{kinds.get(sw & 0xFF, sw & 0xFF)}"),
        "flight_custom_version": custom.rstrip(b"\0").decode("ascii", "replace"),
        "flight_custom_version_hex": custom.hex(),
        # PX4 puts its git hash here least significant byte first: 0000006f3b3ee702 is 02e73e3b6f...
        "flight_custom_version_reversed_hex": custom[::-1].hex(),
        "capabilities": int(v.get("capabilities", 0)),
        "board_version": int(v.get("board_version", 0)),
        "vendor_id": int(v.get("vendor_id", 0)),
        "product_id": int(v.get("product_id", 0)),
        "middleware_sw_version": int(v.get("middleware_sw_version", 0)),
        "os_sw_version": int(v.get("os_sw_version", 0)),
    }


def compact(answer: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in answer.items())


def context_from_fixture(fixture: dict[str, Any]) -> Context:
    home = fixture["home"]
    return Context(fixture["autopilot"], float(home["lat"]), float(home["lon"]), float(home["alt"]),
                   int(fixture.get("sysid", 1)))


def finite_or_none(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None
