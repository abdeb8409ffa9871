"""Exit codes: the one table of what every swarmot command's exit status means.

Scripts and the runner tell outcomes apart by these numbers, so each has one definition here,
on the ground floor, and every other module imports it: the companion's core decides 0 and
5-9, its process adds 3, 4 and 130, the command line 2, `swarmot run` and the other commands
0, 1, 2 and 130. `swarmot companion --help` prints `COMPANION` through `describe`, so the help
cannot drift from the codes (`tests/test_log_kinds.py` finds no code written as a literal in
the companion, the runner or the command line).
"""

from __future__ import annotations

import textwrap
from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0  # done: the mission complete, the command carried out
    INCOMPLETE = 1  # `swarmot run`: the run finished, but not complete (results.json says why)
    BAD_INPUT = 2  # a wrong option, a bad file (one line on stderr)
    NO_AUTOPILOT = 3
    TIME_LIMIT = 4
    HOMED_ELSEWHERE = 5
    CANNOT_REPORT = 6
    NOT_READY = 7
    REFUSED = 8
    BATTERY = 9
    FENCE = 10
    OPERATOR = 11  # returned (or landed) on the operator's command (RETURN_ALL, LAND)
    INTERRUPTED = 130  # SIGINT / SIGTERM (128 + SIGINT, the shell's convention)
    READER_GONE = 141  # 128 + SIGPIPE, what a shell reports: stdout's reader went away (`| head`)


# What a companion's exit status says (the reason is the last line on its stderr and its log's
# "exit" record).
COMPANION: dict[ExitCode, str] = {
    ExitCode.OK: "mission complete",
    ExitCode.BAD_INPUT: "bad input (one line on stderr)",
    ExitCode.NO_AUTOPILOT: "no autopilot answered on --connect",
    ExitCode.TIME_LIMIT: "mission time limit reached (--max-mission-time)",
    ExitCode.HOMED_ELSEWHERE: "preflight refused: the vehicle is homed too far from the mission's home or from "
                              "this drone's launch slot",
    ExitCode.CANNOT_REPORT: "cannot take part in the swarm: the log (--log) is of this flight but another "
                            "mission file, or this drone's report versions are used up",
    ExitCode.NOT_READY: "vehicle not ready within --preflight-timeout: no position, no home, not armable, "
                        "battery, or arming refused, with the autopilot's own words",
    ExitCode.REFUSED: "the autopilot kept refusing a command (take-off, goto, return, land); the drone was "
                      "landed or returned first where it still could be",
    ExitCode.BATTERY: "repeated low-battery dropouts in a short time: the drone stays landed",
    ExitCode.FENCE: "the geofence: the autopilot would not take it (upload or read-back failed: no take-off), or "
                    "the vehicle left it (it returned and landed, and stays down)",
    ExitCode.OPERATOR: "returned and landed (or landed where it was) on the operator's command: a RETURN_ALL "
                       "or LAND on the swarm channel (`swarmot run`'s Ctrl-C, the live page)",
    ExitCode.INTERRUPTED: "stopped by SIGINT / SIGTERM",
}

# What `swarmot run`'s exit status says.
RUN: dict[ExitCode, str] = {
    ExitCode.OK: "every strategy's run complete (every waypoint visited once, separation and ceiling held)",
    ExitCode.INCOMPLETE: "a run finished incomplete: a timeout, a crashed companion, a waypoint not visited, "
                         "separation or ceiling broken (results.json and the summary say why)",
    ExitCode.BAD_INPUT: "bad input (one line on stderr)",
    ExitCode.INTERRUPTED: "interrupted (Ctrl-C): the drones were brought home, what was recorded is kept",
}

# The exits a companion decides itself, on the ground and saying why; any other non-zero
# status is a crash.
DECIDED = (ExitCode.HOMED_ELSEWHERE, ExitCode.CANNOT_REPORT, ExitCode.NOT_READY, ExitCode.REFUSED,
           ExitCode.BATTERY, ExitCode.FENCE, ExitCode.OPERATOR)
# Exits after which the peers must still hear the companion's last reports (it lingers).
LINGERING = (ExitCode.OK, ExitCode.NOT_READY, ExitCode.REFUSED, ExitCode.BATTERY, ExitCode.FENCE, ExitCode.OPERATOR)


def describe(table: dict[ExitCode, str], width: int = 100) -> str:
    """The table as help text: one code a line, long meanings wrapped under their text."""
    lines = []
    for code, meaning in table.items():
        wrapped = textwrap.wrap(meaning, width=width - 7) or [""]
        lines.append(f"  {int(code):<4} {wrapped[0]}")
        lines += [f"       {more}" for more in wrapped[1:]]
    return "\n".join(lines)


__all__ = ["COMPANION", "DECIDED", "LINGERING", "RUN", "ExitCode", "describe"]
