"""``swarmot-sitl``: run N simulated PX4 or ArduCopter multicopters, or talk to a running simulator.

    swarmot-sitl --vehicles 5 --speed 12 --truth-dir runs/truth --control-port 14600
    swarmot-sitl --autopilot ardupilot --vehicles 3          # TCP 5760, 5770, 5780
    swarmot-sitl ctl --port 14600 --vehicle 2 battery 15
    swarmot-sitl ctl --port 14600 --vehicle 2 wind --east 8 --north 0 --seconds 20

Runs until SIGINT/SIGTERM, then flushes truth and tlog files and exits 0. Bad arguments give
one error line and exit 2, never a traceback.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import signal
import socket
import sys
from pathlib import Path
from typing import NoReturn

from sitl.config import ARDUPILOT_PARAMS, AUTOPILOTS, BATTERY_MODELS, PX4_COMMAND_INT_FRAMES, PX4_UNUSED_PARAMS
from sitl.control import ACTIONS
from sitl.defaults import DEFAULT_BASE_PORT, DEFAULT_GCS_LOCAL_BASE, DEFAULT_HOME, DEFAULT_TCP_BASE_PORT
from sitl.files import FileRefused, check_output_dir
from sitl.geo import GeoPoint, LocalFrame
from sitl.truth import TRUTH_CLOCK_PREFIX

# The fleet (and pymavlink) is imported inside main(), after SIGTERM/SIGINT already mean
# "exit 0", so a launcher that stops us during start-up still sees a clean exit.


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage dump
        self.exit(2, f"swarmot-sitl: error: {message}\n")


def _home(text: str) -> GeoPoint:
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"home must be LAT,LON,ALT numbers, got {text!r}") from None
    if len(parts) not in (2, 3) or not all(math.isfinite(p) for p in parts):
        raise argparse.ArgumentTypeError(f"home must be LAT,LON[,ALT], got {text!r}")
    if not (-90 <= parts[0] <= 90 and -180 <= parts[1] <= 180):
        raise argparse.ArgumentTypeError(f"home latitude/longitude out of range: {text!r}")
    return GeoPoint(parts[0], parts[1], parts[2] if len(parts) == 3 else 0.0)


def _param(text: str) -> tuple[str, float]:
    """NAME=VALUE; the name and range are checked against the chosen autopilot's table later."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--param must be NAME=VALUE, got {text!r}")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--param {name}: value must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"--param {name}: value must be finite, got {value!r}")
    return name, number


def _check_params(autopilot: str, config, pairs: list[tuple[str, float]]) -> None:
    """Each --param must name a parameter of ``autopilot`` and be a value it would accept."""
    from sitl.personality import personality

    table = personality(autopilot).new_params(config)
    for name, number in pairs:
        p = table.get(name)
        if p is None:
            raise ValueError(f"--param {name}: no such {autopilot} parameter; known: {', '.join(table.names())}")
        if not table.set(name, number) or (table.store_any and not table.in_range(name, number)):
            raise ValueError(f"--param {name}: value must be within {p.minimum:g}..{p.maximum:g}")


def _bounded(kind, low: float, high: float, name: str):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (low <= value <= high):
            raise argparse.ArgumentTypeError(f"{name} must be within {low}..{high}, got {text}")
        return value

    return parse


def build_run_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="swarmot-sitl", description="Simulated PX4 or ArduCopter multicopters for MAVSDK (see sitl/).")
    p.add_argument("--autopilot", choices=AUTOPILOTS, default="px4",
                   help="personality: px4 (UDP, streams from boot) or ardupilot "
                        "(ArduCopter 4.7: TCP, silent until asked)")
    p.add_argument("--transport", choices=("udp", "tcp"), default=None,
                   help="override the autopilot's own transport (px4: udp, ardupilot: tcp)")
    p.add_argument("--tcp-base-port", type=_bounded(int, 1, 65535, "--tcp-base-port"), default=DEFAULT_TCP_BASE_PORT,
                   help="TCP: system id s listens on base + 10 (s - 1), as ArduPilot SITL instance s - 1")
    p.add_argument("--vehicles", type=_bounded(int, 1, 250, "--vehicles"), default=1)
    p.add_argument("--first-id", type=_bounded(int, 1, 254, "--first-id"), default=1,
                   help="system id of the first vehicle")
    p.add_argument("--home", type=_home, default=DEFAULT_HOME, help="LAT,LON,ALT of the fleet home (AMSL metres)")
    p.add_argument("--spacing", type=_bounded(float, 0, 10_000, "--spacing"), default=0.0,
                   help="metres east between the start points of vehicles the scenario's [[vehicles]] does not "
                        "place (default 0: all at home)")
    p.add_argument("--base-port", type=_bounded(int, 1, 65000, "--base-port"), default=DEFAULT_BASE_PORT,
                   help="vehicle i sends to 127.0.0.1:(base+i), PX4's convention")
    p.add_argument("--target-host", default="127.0.0.1", help="where vehicles send telemetry")
    p.add_argument("--bind-host", default="127.0.0.1", help="address vehicle sockets bind to")
    p.add_argument("--gcs-port", type=_bounded(int, 1, 65535, "--gcs-port"), default=None,
                   help="UDP: give every vehicle a GCS link, as PX4 SITL does, sending to --target-host:PORT "
                        "(QGroundControl / MAVProxy / Mission Planner listen on 14550); its own channel at PX4's "
                        "'normal' stream rates")
    p.add_argument("--gcs-local-base", type=_bounded(int, 0, 65000, "--gcs-local-base"),
                   default=DEFAULT_GCS_LOCAL_BASE,
                   help="vehicle i's GCS link binds base + i (PX4 SITL: 18570 + instance); 0: any free port")
    p.add_argument("--tcp-serials", type=int, choices=(1, 3), default=1,
                   help="TCP: 3 also serves SERIAL1 on base + 2 and SERIAL2 on base + 3 (+10 per instance), "
                        "as ArduPilot SITL does, for a GCS or MAVProxy beside the companion on SERIAL0")
    p.add_argument("--control-port", type=_bounded(int, 1, 65535, "--control-port"), default=None,
                   help="loopback UDP port for fault injection (sitl.control)")
    stock = " (default: the autopilot's stock value)"
    p.add_argument("--speed", type=_bounded(float, 0.5, 200, "--speed"), default=None,
                   help="cruise speed m/s (PX4 MPC_XY_CRUISE, ArduPilot WP_SPD)" + stock)
    p.add_argument("--climb-rate", type=_bounded(float, 0.1, 100, "--climb-rate"), default=None, help="m/s" + stock)
    p.add_argument("--descent-rate", type=_bounded(float, 0.1, 100, "--descent-rate"), default=None, help="m/s" + stock)
    p.add_argument("--land-speed", type=_bounded(float, 0.1, 100, "--land-speed"), default=None, help="m/s" + stock)
    p.add_argument("--accel", type=_bounded(float, 0.1, 200, "--accel"), default=None,
                   help="horizontal acceleration limit m/s^2" + stock)
    p.add_argument("--takeoff-alt", type=_bounded(float, 0.5, 500, "--takeoff-alt"), default=None,
                   help="PX4 MIS_TAKEOFF_ALT, m (ArduPilot takes the height with each take-off)" + stock)
    p.add_argument("--rtl-alt", type=_bounded(float, 0, 500, "--rtl-alt"), default=None,
                   help="m above home (PX4 RTL_RETURN_ALT, ArduPilot RTL_ALT_M or RTL_ALT)" + stock)
    p.add_argument("--disarm-after-land", type=_bounded(float, -1, 20, "--disarm-after-land"), default=None,
                   help="PX4 COM_DISARM_LAND seconds, -1 never (ArduPilot disarms at touchdown)" + stock)
    p.add_argument("--battery-model", choices=BATTERY_MODELS, default="physics",
                   help="px4-sih: PX4's SITL battery (linear SIM_BAT_DRAIN, floor SIM_BAT_MIN_PCT, full when disarmed)")
    p.add_argument("--px4-command-int-frames", choices=PX4_COMMAND_INT_FRAMES, default="any",
                   help="any: ignore the frame, as PX4 releases and main (since PR #26626) do; global-int: refuse "
                        "COMMAND_INT in other frames as PX4 PR #26408 did (Feb 2026), a stricter test")
    p.add_argument("--px4-unused-params", choices=PX4_UNUSED_PARAMS, default="deny",
                   help="deny: MAV_RESULT_DENIED for a command setting a param it does not use (not NaN or 0), as "
                        "PX4 main since PR #27541 does; accept: ignore them, as PX4 before it")
    p.add_argument("--ardupilot-params", choices=ARDUPILOT_PARAMS, default="4.7",
                   help="ardupilot: parameter names of the build: 4.7 (SI: RTL_ALT_M, WP_SPD, LAND_SPD_MS, ...) or "
                        "4.7-dev-2025-05 (a 4.7.0-dev of May 2025, before the SI renames: RTL_ALT cm, WPNAV_SPEED "
                        "cm/s, LAND_SPEED cm/s, ...)")
    p.add_argument("--gps-fix-s", type=_bounded(float, 0, 600, "--gps-fix-s"), default=10.0,
                   help="ardupilot: seconds from boot to a 3D GPS fix")
    p.add_argument("--ekf-ready-s", type=_bounded(float, 0, 600, "--ekf-ready-s"), default=40.0,
                   help="ardupilot: seconds from boot until EKF3 uses GPS and home is set")
    p.add_argument("--battery-start", type=_bounded(float, 0, 100, "--battery-start"), default=100.0, help="percent")
    p.add_argument("--drain-multiplier", type=_bounded(float, 0, 100_000, "--drain-multiplier"), default=1.0)
    p.add_argument("--capacity-mah", type=_bounded(float, 1, 1_000_000, "--capacity-mah"), default=None,
                   help="battery capacity (default: ArduCopter's stock BATT_CAPACITY 3300; PX4 5000)")
    p.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter of the chosen autopilot at start, e.g. COM_LOW_BAT_ACT=0 or MAV1_POSITION=10 "
                        "(repeatable; wins over --speed etc.)")
    p.add_argument("--scenario", type=Path, default=None,
                   help="scenario TOML: sensor, sources, vehicle start points (see sitl/scenario.py)")
    p.add_argument("--truth-dir", type=Path, default=None, help="write vehicle_<id>.jsonl ground truth here")
    p.add_argument("--truth-rate", type=_bounded(float, 0.1, 100, "--truth-rate"), default=5.0,
                   help="truth records per second")
    p.add_argument("--tlog-dir", type=Path, default=None, help="write vehicle_<id>.tlog MAVLink logs here")
    p.add_argument("--tick-hz", type=_bounded(float, 1, 1000, "--tick-hz"), default=50.0, help="physics rate")
    p.add_argument("--quiet", action="store_true", help="no start-up lines on stdout")
    return p


def build_ctl_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="swarmot-sitl ctl", description="Send a control command to a running simulator.")
    p.add_argument("--port", type=_bounded(int, 1, 65535, "--port"), required=True)
    p.add_argument("--vehicle", type=_bounded(int, 0, 255, "--vehicle"), default=None)
    p.add_argument("--timeout", type=_bounded(float, 0.01, 3600, "--timeout"), default=2.0,
                   help="seconds to wait for the reply")
    p.add_argument("action", choices=ACTIONS)
    p.add_argument("value", nargs="?", type=_bounded(float, 0, 1_000_000, "value"),
                   help="percent / seconds / multiplier")
    p.add_argument("--east", type=float, default=None, help="wind: m/s toward east (negative: west)")
    p.add_argument("--north", type=float, default=None, help="wind: m/s toward north (negative: south)")
    p.add_argument("--seconds", type=float, default=None, help="wind: how long the gust blows (0, 120]")
    return p


def _ctl(argv: list[str]) -> int:
    from sitl.control import send_command

    args = build_ctl_parser().parse_args(argv)
    key = {"battery": "percent", "link_cut": "seconds", "drain": "multiplier"}.get(args.action)
    kwargs = {}
    if key is not None:
        if args.value is None:
            print(f"swarmot-sitl ctl: error: {args.action} needs a value ({key})", file=sys.stderr)
            return 2
        kwargs[key] = args.value
    if args.action == "wind":
        if args.seconds is None or (args.east is None and args.north is None):
            print("swarmot-sitl ctl: error: wind needs --seconds and --east and/or --north", file=sys.stderr)
            return 2
        kwargs.update(east=args.east or 0.0, north=args.north or 0.0, seconds=args.seconds)
    try:
        reply = send_command(args.port, args.vehicle, args.action, timeout=args.timeout, **kwargs)
    except (TimeoutError, OSError) as exc:
        print(f"swarmot-sitl ctl: error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(reply))
    return 0 if reply.get("ok") else 1


def config_from_args(args: argparse.Namespace):
    """The FleetConfig the parsed arguments describe (ScenarioError/ValueError if bad)."""
    from sitl.config import VehicleConfig
    from sitl.fleet import FleetConfig
    from sitl.scenario import Scenario, load_scenario

    frame = LocalFrame(args.home)
    scenario = load_scenario(args.scenario, frame) if args.scenario else Scenario()
    for option, folder in (("--truth-dir", args.truth_dir), ("--tlog-dir", args.tlog_dir)):
        if folder is not None:
            check_output_dir(folder, option)  # a file, /proc, a read-only folder: one line now, not errno later
    for option, host in (("--bind-host", args.bind_host), ("--target-host", args.target_host)):
        _check_host(option, host)
    vehicle = VehicleConfig(
        autopilot=args.autopilot, cruise_speed=args.speed, climb_rate=args.climb_rate,
        descent_rate=args.descent_rate, land_speed=args.land_speed, accel=args.accel,
        takeoff_alt=args.takeoff_alt, rtl_return_alt=args.rtl_alt, disarm_after_land_s=args.disarm_after_land,
        battery_start_pct=args.battery_start, drain_multiplier=args.drain_multiplier,
        battery_model=args.battery_model, px4_command_int_frames=args.px4_command_int_frames,
        px4_unused_params=args.px4_unused_params, ardupilot_params=args.ardupilot_params,
        capacity_mah=args.capacity_mah, gps_fix_s=args.gps_fix_s, ekf_ready_s=args.ekf_ready_s,
    )
    vehicle.validate()
    _check_params(args.autopilot, vehicle, args.param)
    vehicle.extra_params = dict(args.param)
    cfg = FleetConfig(
        vehicles=args.vehicles, first_id=args.first_id, home=args.home, spacing=args.spacing,
        starts=scenario.starts,
        base_port=args.base_port, tcp_base_port=args.tcp_base_port, transport=args.transport,
        target_host=args.target_host, bind_host=args.bind_host,
        gcs_port=args.gcs_port, gcs_local_base=args.gcs_local_base or None, tcp_serials=args.tcp_serials,
        control_port=args.control_port, tick_hz=args.tick_hz,
        truth_dir=args.truth_dir, truth_rate_hz=args.truth_rate, tlog_dir=args.tlog_dir,
        scenario=scenario, vehicle=vehicle,
    )
    cfg.validate()
    return cfg


def _check_host(option: str, host: str) -> None:
    """A host the sockets can use: an IPv4 address or a name that resolves to one (ValueError)."""
    try:
        socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_DGRAM)
    except (OSError, UnicodeError) as exc:
        raise ValueError(f"{option} {host!r}: not an IPv4 address or a host name that resolves "
                         f"({getattr(exc, 'strerror', None) or exc})") from None


async def _serve(cfg, quiet: bool) -> None:
    from sitl.fleet import Fleet

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with Fleet(cfg) as fleet:
        if not quiet:
            for vid in fleet.vehicle_ids:
                if cfg.link_transport == "udp":
                    where = (f"sends to {cfg.target_host}:{cfg.base_port + vid} "
                             f"from udp {cfg.bind_host}:{fleet.local_port(vid)}")
                    links = fleet.endpoint(vid).links
                    if len(links) > 1:
                        where += (f"; GCS link from udp {cfg.bind_host}:{links[1].local_port} "
                                  f"to {cfg.target_host}:{cfg.gcs_port}")
                else:
                    ports = [link.local_port for link in fleet.endpoint(vid).links]
                    where = f"{cfg.vehicle.autopilot} serves tcp {cfg.bind_host}:{ports[0]}"
                    if len(ports) > 1:
                        where += f" (SERIAL0), SERIAL1 on {ports[1]}, SERIAL2 on {ports[2]}"
                print(f"swarmot-sitl: vehicle {vid}: sysid {vid}, {where}", flush=True)
            if cfg.control_port:
                print(f"swarmot-sitl: control on udp 127.0.0.1:{cfg.control_port}", flush=True)
            print(f"{TRUTH_CLOCK_PREFIX}{fleet.start_unix:.3f}", flush=True)
            print("swarmot-sitl: ready", flush=True)
        await fleet.run_until(stop)


class _Stop(Exception):
    """A signal arrived before the event loop took over signal handling."""


def _early_stop(signum, frame) -> None:
    raise _Stop()


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "ctl":
        return _ctl(argv[1:])
    if argv and argv[0] == "conformance":  # record a real autopilot's answers, or replay them (sitl/conformance/)
        from sitl.conformance.__main__ import main as conformance

        return conformance(argv[1:], prog="swarmot-sitl conformance")
    args = build_run_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _early_stop)
    try:
        return _run(args)
    except (_Stop, KeyboardInterrupt):
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    from sitl.fleet import PortTaken
    from sitl.scenario import ScenarioError

    try:
        cfg = config_from_args(args)
    except (ScenarioError, ValueError) as exc:
        print(f"swarmot-sitl: error: {exc}", file=sys.stderr)
        return 2
    try:
        asyncio.run(_serve(cfg, args.quiet))
    except (FileRefused, PortTaken) as exc:  # a truth or tlog file that is a FIFO, a device; a GCS port in use
        print(f"swarmot-sitl: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else f" (--bind-host {cfg.bind_host}, ports {cfg.base_port}+)"
        print(f"swarmot-sitl: error:{where}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
