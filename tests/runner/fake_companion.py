"""A stand-in for `swarmot companion` with the same command line, for process-management tests.

Behaviour from $FAKE_COMPANION_MODE:
  sleep   (default) log a start line, wait for SIGINT/SIGTERM, log it, exit 130
  crash   write an error to stderr and exit 1 at once
  ignore  ignore SIGINT and SIGTERM (only SIGKILL ends it)
  done    exit 0 after $FAKE_COMPANION_SECONDS (default 1)
Each writes its pid to <log>.pid so tests can check that it is gone.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time

p = argparse.ArgumentParser()
for name in ("--id", "--connect", "--mission", "--swarm", "--key", "--log", "--strategy", "--speed"):
    p.add_argument(name)
args = p.parse_args()
mode = os.environ.get("FAKE_COMPANION_MODE", "sleep")
with open(args.log + ".pid", "w") as f:
    f.write(str(os.getpid()))


def log(kind: str, **fields) -> None:
    with open(args.log, "a") as f:
        f.write(json.dumps({"t": time.time(), "kind": kind, **fields}) + "\n")


log("start", drone=int(args.id), mode=mode, argv=sys.argv[1:])
if mode == "crash":
    print(f"fake companion {args.id}: error: vehicle unreachable at {args.connect}", file=sys.stderr)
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
sys.exit(130)
