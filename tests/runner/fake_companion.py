"""A stand-in for `swarmot companion` with the same command line, for process-management tests.

Behaviour from $FAKE_COMPANION_MODE:
  sleep   (default) log a start line, wait for SIGINT/SIGTERM, log it, exit 130
  crash   write an error to stderr and exit 1 at once
  ignore  ignore SIGINT and SIGTERM (only SIGKILL ends it)
  done    exit 0 after $FAKE_COMPANION_SECONDS (default 1)
  takeoff-crash   arm and take off over MAVLink (pymavlink), then die with exit 1 in the air
$FAKE_COMPANION_MODE_<id> overrides the mode for drone <id>.
Each writes its pid to <log>.pid so tests can check that it is gone.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time

from swarmot.exit_codes import ExitCode

p = argparse.ArgumentParser()
for name in ("--id", "--connect", "--mission", "--swarm", "--key", "--log", "--strategy", "--speed", "--flight",
             "--sim-speed-up"):
    p.add_argument(name)
args = p.parse_args()
mode = os.environ.get(f"FAKE_COMPANION_MODE_{args.id}", os.environ.get("FAKE_COMPANION_MODE", "sleep"))
with open(args.log + ".pid", "w") as f:
    f.write(str(os.getpid()))


def log(kind: str, **fields) -> None:
    with open(args.log, "a") as f:
        f.write(json.dumps({"t": time.time(), "kind": kind, **fields}) + "\n")


log("start", drone=int(args.id), mode=mode, argv=sys.argv[1:])
if mode == "crash":
    print(f"fake companion {args.id}: error: vehicle unreachable at {args.connect}", file=sys.stderr)
    sys.exit(1)
if mode == "takeoff-crash":
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(args.connect.replace("udpin://", "udpin:"), source_system=200,
                                      source_component=190, dialect="common")
    conn.wait_heartbeat(timeout=10)
    sysid = int(args.id)
    for command, params in ((400, [1.0]), (22, [float("nan")] * 7)):
        p = params + [0.0] * (7 - len(params))
        conn.mav.command_long_send(sysid, 1, command, 0, *p)
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=3,
                              condition=f"COMMAND_ACK.command=={command}")
        log("command_result", command=command, result=None if ack is None else ack.result)
    deadline = time.time() + 15
    while time.time() < deadline:
        ext = conn.recv_match(type="EXTENDED_SYS_STATE", blocking=True, timeout=1)
        if ext is not None and ext.landed_state == 2:  # MAV_LANDED_STATE_IN_AIR
            break
    print(f"fake companion {args.id}: error: crashed in the air", file=sys.stderr)
    sys.exit(1)
if mode == "done":
    time.sleep(float(os.environ.get("FAKE_COMPANION_SECONDS", "1")))
    sys.exit(0)
if mode == "ignore":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    while True:
        time.sleep(1)
got = []
signal.signal(signal.SIGINT, lambda s, f: got.append(s))
signal.signal(signal.SIGTERM, lambda s, f: got.append(s))
while not got:
    time.sleep(0.05)
log("signal", signal=signal.Signals(got[0]).name)
sys.exit(ExitCode.INTERRUPTED)
