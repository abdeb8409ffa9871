"""`swarmot replay RUN_DIR`: play a finished run in the live page, with a time slider and speed.

RUN_DIR is the --out folder of `swarmot run`: the drones' tracks (simulator ground truth, or
tlogs), the companions' logs (phases, the reports each sent on the swarm channel) and
results.json are read back, and the page shows the run as it was at the time the slider says
(docs/replay-monitor.md). `--check` serves nothing: it plays the whole run and compares the end
state with results.json (visits, by whom, readings, reports not flown, exit codes), exit 0 if
they agree, 1 if not. A folder that is not a run, a truncated log or a missing truth file: one
line, exit 2.
"""

from __future__ import annotations

import argparse
import sys
import time

from swarmot.cli import CliError, add_command
from swarmot.exit_codes import ExitCode


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "replay", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", metavar="RUN_DIR", help="the --out folder of a finished `swarmot run`")
    p.add_argument("--strategy", help="which strategy's flight (default: the first in results.json)")
    p.add_argument("--live", default="127.0.0.1:0", metavar="HOST:PORT",
                   help="where to serve the page (default 127.0.0.1 on a free port)")
    p.add_argument("--speed", type=float, default=1.0, help="playing speed, 0.1 to 20 (default 1)")
    p.add_argument("--paused", action="store_true", help="start paused at the beginning")
    p.add_argument("--check", action="store_true",
                   help="serve nothing: compare the replay's end state with results.json (exit 0 same, 1 not)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarmot.live.replay import PlayClock
    from swarmot.live.run_dir import load_run
    from swarmot.live.server import LiveError, parse_live

    if not PlayClock.MIN_SPEED <= args.speed <= PlayClock.MAX_SPEED:
        raise CliError(f"--speed {args.speed:g}: give {PlayClock.MIN_SPEED:g} to {PlayClock.MAX_SPEED:g}")
    try:
        host, port = parse_live(args.live)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    recorded = load_run(args.run_dir, args.strategy)
    from swarmot.live.replay_session import ReplaySession, results_end_state, snapshot_end_state

    began = time.perf_counter()
    session = ReplaySession(recorded)
    loaded = time.perf_counter() - began
    if args.check:
        doc = session.snapshot(session.end)
        got = snapshot_end_state(doc)
        want = results_end_state(recorded.results, {d: r.log for d, r in recorded.drones.items()})
        differences = [f"{name}: replay {getattr(got, name)!r}, results.json {getattr(want, name)!r}"
                       for name in ("visits", "unvisited", "not_flown", "exits", "dropped")
                       if getattr(got, name) != getattr(want, name)]
        for line in differences:
            print(f"differs: {line}")
        print(f"{recorded.strategy}: {len(session.steps)} inputs, {session.end - session.start:.1f} s, "
              f"{'same end state as results.json' if not differences else 'end state differs from results.json'}")
        return ExitCode.INCOMPLETE if differences else ExitCode.OK
    from swarmot.live.replay_server import ReplayServer, ReplayShared

    shared = ReplayShared(session, speed=args.speed, playing=not args.paused)
    server = ReplayServer(shared, host=host, port=port)
    try:
        url = server.start()
    except LiveError as exc:
        raise CliError(str(exc)) from None
    print(f"replay of {args.run_dir} ({recorded.strategy}, {len(recorded.drones)} drones, "
          f"{session.end - session.start:.0f} s; read in {loaded:.1f} s): {url}", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("replay stopped", file=sys.stderr)
        return ExitCode.OK
    finally:
        server.stop()
