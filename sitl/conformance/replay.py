"""Replay a fixture against swarmot-sitl: the same scripts, the same requests, and every answer compared.

The simulator is started with the fixture's personality, home and ``simulator_options`` (the
options that model the recorded build), on free ports; the scripts are rebuilt from the
fixture's header, so a replay sends exactly the recorded requests (a request that differs is
itself reported: the scripts changed since the recording). Answers are compared after
normalization; a difference listed in :mod:`sitl.conformance.exceptions` is kept apart.
"""

from __future__ import annotations

import json
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sitl import files
from sitl.conformance import normalize as norm
from sitl.conformance.exceptions import allowed
from sitl.conformance.runner import Session, context_from_fixture
from sitl.conformance.scripts import scripts_for

REPO = Path(__file__).resolve().parents[2]
MAX_FIXTURE_BYTES = 64 * files.MIB  # a recorded autopilot session (JSON): a few MB at most


@dataclass(frozen=True)
class Mismatch:
    autopilot: str
    script: str
    phase: str
    step: str
    request: dict[str, Any]
    real: Any
    ours: Any
    excepted: str | None = None  # the exceptions list's reason, if it lists this one


@dataclass
class ReplayResult:
    fixture: Path
    autopilot: str
    compared: int = 0
    mismatches: list[Mismatch] = field(default_factory=list)  # not in the exceptions list
    excepted: list[Mismatch] = field(default_factory=list)
    aborted: list[dict[str, Any]] = field(default_factory=list)


def real_answer(exchange: dict[str, Any]) -> Any:
    """The recorded answer, normalized again from the raw message where the fixture kept it."""
    raw = exchange.get("raw")
    answer = exchange["answer"]
    if isinstance(raw, list) and "answers" in answer:
        return {"answers": norm.unique([norm.normalize(norm.unjson(m)) for m in raw])}
    if isinstance(raw, dict) and "mavpackettype" in raw:
        return norm.normalize(norm.unjson(raw))
    return answer


def compare(fixture: dict[str, Any], ours: list[dict[str, Any]]) -> tuple[int, list[Mismatch], list[Mismatch]]:
    """(exchanges compared, mismatches, mismatches the exceptions list allows)."""
    autopilot = fixture["autopilot"]
    by_key = {(e["script"], e["step"]): e for e in ours}
    bad: list[Mismatch] = []
    excused: list[Mismatch] = []
    for rec in fixture["exchanges"]:
        key = (rec["script"], rec["step"])
        mine = by_key.get(key)
        real = real_answer(rec)
        if mine is None:
            got: Any = "not run (an earlier setup step of the script failed)"
        elif mine["request"] != rec["request"]:
            got = {"request differs (the scripts changed since the recording)": mine["request"]}
        else:
            got = real_answer(mine)
            if got == real:
                continue
        entry = allowed(autopilot, *key)
        m = Mismatch(autopilot, rec["script"], rec["phase"], rec["step"], rec["request"], real, got,
                     entry.reason if entry else None)
        (excused if entry else bad).append(m)
    return len(fixture["exchanges"]), bad, excused


def _free_port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Simulator:
    """``python3 -m sitl`` for one vehicle, on free ports; waits for its 'ready' line."""

    def __init__(self, autopilot: str, home: dict[str, float], options: list[str]) -> None:
        udp = _free_port(socket.SOCK_DGRAM)
        self.base_port = udp - 1  # vehicle 1 sends to base + 1
        self.tcp_port = _free_port(socket.SOCK_STREAM)
        cmd = [sys.executable, "-m", "sitl", "--autopilot", autopilot, "--vehicles", "1",
               "--home", f"{home['lat']},{home['lon']},{home['alt']}", "--base-port", str(self.base_port),
               "--tcp-base-port", str(self.tcp_port), "--control-port", str(_free_port(socket.SOCK_DGRAM)),
               *options]
        self.url = f"udpin:127.0.0.1:{udp}" if autopilot == "px4" else f"tcp:127.0.0.1:{self.tcp_port}"
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        lines: queue.Queue[str] = queue.Queue()
        out = self.proc.stdout
        assert out is not None

        def pump() -> None:
            for x in out:
                lines.put(x)

        threading.Thread(target=pump, daemon=True).start()
        deadline = time.monotonic() + 30
        seen: list[str] = []
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=0.2)
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
                continue
            seen.append(line)
            if line.strip() == "swarmot-sitl: ready":
                return
        self.stop()
        raise RuntimeError(f"swarmot-sitl did not start: {cmd} {seen}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def replay(fixture: dict[str, Any], path: Path, url: str | None = None, log: Any = None) -> ReplayResult:
    """Run the fixture's scripts against swarmot-sitl (or the vehicle at `url`) and compare."""
    ctx = context_from_fixture(fixture)
    sim = None if url else Simulator(ctx.autopilot, fixture["home"], list(fixture.get("simulator_options", [])))
    session = Session(url or (sim.url if sim else ""), ctx.sysid, log=log or (lambda _line: None))
    try:
        if not session.wait_heartbeat(60.0):
            raise RuntimeError("no HEARTBEAT from the simulator")
        ours, aborted = session.run_scripts(scripts_for(ctx))
    finally:
        session.close()
        if sim is not None:
            sim.stop()
    compared, bad, excused = compare(fixture, ours)
    return ReplayResult(path, ctx.autopilot, compared, bad, excused, aborted)


def replay_file(path: Path, url: str | None = None, log: Any = None) -> ReplayResult:
    text = files.read_bytes(path, MAX_FIXTURE_BYTES, "conformance fixture").decode("utf-8")
    return replay(json.loads(text), path, url, log)


def _short(value: Any) -> str:
    if isinstance(value, dict):
        value = {k: v for k, v in value.items() if k != "type" or v is None}
        if not value:
            return "-"
    return json.dumps(value, separators=(",", ":"))


def describe_request(req: dict[str, Any]) -> str:
    """The request in one line: the message type and the fields that vary between steps."""
    skip = {"target_system", "target_component", "confirmation", "current", "autocontinue", "opaque_id", "message",
            "wait"}
    head = req.get("message", req.get("wait", ""))
    return " ".join([str(head)] + [f"{k}={v}" for k, v in req.items() if k not in skip])


def format_report(result: ReplayResult, show_excepted: bool = True) -> str:
    """A readable diff: one block per differing exchange, in fixture order."""
    lines = [f"conformance {result.autopilot} ({result.fixture.name}): {result.compared} exchanges, "
             f"{len(result.mismatches)} differ, {len(result.excepted)} excepted"]
    for a in result.aborted:
        lines.append(f"  simulator aborted {a['script']}: {a['reason']}")
    shown = result.mismatches + (result.excepted if show_excepted else [])
    for m in shown:
        tag = f" [excepted: {m.excepted}]" if m.excepted else ""
        lines.append(f"- {m.script} / {m.phase} / {m.step}{tag}")
        lines.append(f"    request: {describe_request(m.request)}")
        lines.append(f"    real:    {_short(m.real)}")
        lines.append(f"    ours:    {_short(m.ours)}")
    return "\n".join(lines)
