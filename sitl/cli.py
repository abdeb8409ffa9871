"""``swarmot-sitl``: run N simulated PX4 multicopters, or talk to a running simulator.

    swarmot-sitl --vehicles 5 --speed 12 --truth-dir runs/truth --control-port 14600
    swarmot-sitl ctl --port 14600 --vehicle 2 battery 15

Runs until SIGINT/SIGTERM, then flushes truth and tlog files and exits 0. Bad arguments give
one error line and exit 2, never a traceback.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import signal
import sys
from pathlib import Path

from sitl.defaults import DEFAULT_BASE_PORT, DEFAULT_HOME
from swarmot.geo import GeoPoint, LocalFrame

# The fleet (and pymavlink) is imported inside main(), after SIGTERM/SIGINT already mean
# "exit 0", so a launcher that stops us during start-up still sees a clean exit.


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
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
    from sitl.params import ParamTable

    name, sep, value = text.partition("=")
    table = ParamTable()
    if not sep or name not in table:
        raise argparse.ArgumentTypeError(f"--param must be NAME=VALUE with NAME one of {', '.join(table.names())}")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--param {name}: value must be a number, got {value!r}") from None
    if not table.set(name, number):
        p = table.get(name)
        raise argparse.ArgumentTypeError(f"--param {name}: value must be within {p.minimum:g}..{p.maximum:g}")
    return name, number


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
    p = _Parser(prog="swarmot-sitl", description="Simulated PX4 multicopters for MAVSDK (see sitl/).")
    p.add_argument("--vehicles", type=_bounded(int, 1, 250, "--vehicles"), default=1)
    p.add_argument("--first-id", type=_bounded(int, 1, 254, "--first-id"), default=1, help="system id of the first vehicle")
    p.add_argument("--home", type=_home, default=DEFAULT_HOME, help="LAT,LON,ALT of the fleet home (AMSL metres)")
    p.add_argument("--spacing", type=_bounded(float, 0, 10_000, "--spacing"), default=0.0,
                   help="metres east between vehicles' start points (default 0: all at home)")
    p.add_argument("--base-port", type=_bounded(int, 1, 65000, "--base-port"), default=DEFAULT_BASE_PORT,
                   help="vehicle i sends to 127.0.0.1:(base+i), PX4's convention")
    p.add_argument("--target-host", default="127.0.0.1", help="where vehicles send telemetry")
    p.add_argument("--bind-host", default="127.0.0.1", help="address vehicle sockets bind to")
    p.add_argument("--gcs-port", type=_bounded(int, 1, 65535, "--gcs-port"), default=None,
                   help="also stream every vehicle to this port (QGroundControl / MAVProxy: 14550)")
    p.add_argument("--control-port", type=_bounded(int, 1, 65535, "--control-port"), default=None,
                   help="loopback UDP port for fault injection (sitl.control)")
    p.add_argument("--speed", type=_bounded(float, 0.5, 200, "--speed"), default=5.0, help="cruise speed m/s (MPC_XY_CRUISE)")
    p.add_argument("--climb-rate", type=_bounded(float, 0.1, 100, "--climb-rate"), default=3.0)
    p.add_argument("--descent-rate", type=_bounded(float, 0.1, 100, "--descent-rate"), default=1.5)
    p.add_argument("--land-speed", type=_bounded(float, 0.1, 100, "--land-speed"), default=0.7)
    p.add_argument("--accel", type=_bounded(float, 0.1, 200, "--accel"), default=3.0, help="horizontal acceleration limit m/s^2")
    p.add_argument("--takeoff-alt", type=_bounded(float, 0.5, 500, "--takeoff-alt"), default=2.5, help="MIS_TAKEOFF_ALT, m")
    p.add_argument("--rtl-alt", type=_bounded(float, 0, 500, "--rtl-alt"), default=60.0, help="RTL_RETURN_ALT, m")
    p.add_argument("--disarm-after-land", type=_bounded(float, -1, 20, "--disarm-after-land"), default=2.0,
                   help="COM_DISARM_LAND seconds (-1: never)")
    p.add_argument("--battery-start", type=_bounded(float, 0, 100, "--battery-start"), default=100.0, help="percent")
    p.add_argument("--drain-multiplier", type=_bounded(float, 0, 100_000, "--drain-multiplier"), default=1.0)
    p.add_argument("--capacity-mah", type=_bounded(float, 1, 1_000_000, "--capacity-mah"), default=5000.0)
    p.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="set a vehicle parameter at start, e.g. COM_LOW_BAT_ACT=0 (repeatable)")
    p.add_argument("--scenario", type=Path, default=None, help="sensor scenario TOML (see sitl/scenario.py)")
    p.add_argument("--truth-dir", type=Path, default=None, help="write vehicle_<id>.jsonl ground truth here")
    p.add_argument("--truth-rate", type=_bounded(float, 0.1, 100, "--truth-rate"), default=5.0, help="truth records per second")
    p.add_argument("--tlog-dir", type=Path, default=None, help="write vehicle_<id>.tlog MAVLink logs here")
    p.add_argument("--tick-hz", type=_bounded(float, 1, 1000, "--tick-hz"), default=50.0, help="physics rate")
    p.add_argument("--quiet", action="store_true", help="no start-up lines on stdout")
    return p


def build_ctl_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="swarmot-sitl ctl", description="Send a control command to a running simulator.")
    p.add_argument("--port", type=_bounded(int, 1, 65535, "--port"), required=True)
    p.add_argument("--vehicle", type=int, default=None)
    p.add_argument("--timeout", type=float, default=2.0)
    p.add_argument("action", choices=["status", "battery", "link_cut", "kill", "battery_swap", "drain", "list", "ping"])
    p.add_argument("value", nargs="?", type=float, help="percent / seconds / multiplier")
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
    try:
        reply = send_command(args.port, args.vehicle, args.action, timeout=args.timeout, **kwargs)
    except (TimeoutError, OSError) as exc:
        print(f"swarmot-sitl ctl: error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(reply))
    return 0 if reply.get("ok") else 1


def config_from_args(args: argparse.Namespace):
    """The FleetConfig the parsed arguments describe (ScenarioError/ValueError if bad)."""
    from sitl.fleet import FleetConfig
    from sitl.scenario import Scenario, load_scenario
    from sitl.vehicle import VehicleConfig

    frame = LocalFrame(args.home)
    scenario = load_scenario(args.scenario, frame) if args.scenario else Scenario()
    vehicle = VehicleConfig(
        cruise_speed=args.speed, climb_rate=args.climb_rate, descent_rate=args.descent_rate,
        land_speed=args.land_speed, accel=args.accel, takeoff_alt=args.takeoff_alt,
        rtl_return_alt=args.rtl_alt, disarm_after_land_s=args.disarm_after_land,
        battery_start_pct=args.battery_start, drain_multiplier=args.drain_multiplier,
        extra_params=dict(args.param),
    )
    vehicle.battery.capacity_mah = args.capacity_mah
    cfg = FleetConfig(
        vehicles=args.vehicles, first_id=args.first_id, home=args.home, spacing=args.spacing,
        base_port=args.base_port, target_host=args.target_host, bind_host=args.bind_host,
        gcs_port=args.gcs_port, control_port=args.control_port, tick_hz=args.tick_hz,
        truth_dir=args.truth_dir, truth_rate_hz=args.truth_rate, tlog_dir=args.tlog_dir,
        scenario=scenario, vehicle=vehicle,
    )
    cfg.validate()
    return cfg


async def _serve(cfg, quiet: bool) -> None:
    from sitl.fleet import Fleet

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with Fleet(cfg) as fleet:
        if not quiet:
            for vid in fleet.vehicle_ids:
                print(f"swarmot-sitl: vehicle {vid}: sysid {vid}, sends to {cfg.target_host}:{cfg.base_port + vid} "
                      f"from udp {cfg.bind_host}:{fleet.local_port(vid)}", flush=True)
            if cfg.control_port:
                print(f"swarmot-sitl: control on udp 127.0.0.1:{cfg.control_port}", flush=True)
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
    args = build_run_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _early_stop)
    try:
        return _run(args)
    except (_Stop, KeyboardInterrupt):
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    from sitl.scenario import ScenarioError

    try:
        cfg = config_from_args(args)
    except (ScenarioError, ValueError) as exc:
        print(f"swarmot-sitl: error: {exc}", file=sys.stderr)
        return 2
    try:
        asyncio.run(_serve(cfg, args.quiet))
    except OSError as exc:
        print(f"swarmot-sitl: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
