"""The project's own error types: one base class for every error a user can cause.

Like h11's `ProtocolError` or python-can's `CanError`, every problem swarmot reports to a person
on purpose derives from `SwarmotError`, and its message is one line naming the file, field or
option and what is wrong with it. The command line (`swarmot.cli.main`) catches exactly
`SwarmotError` and `OSError` and prints that line; any other exception is a bug in swarmot and
keeps its traceback, so a real bug is never disguised as a user error.

Errors that were `ValueError`s before this hierarchy existed (`MissionError`, `KeyLoadError`,
`swarm.packet.PacketError`) still are, so existing `except ValueError` callers keep working.
Further subclasses live next to the code that raises them: `runner.options.RunError`,
`runner.bundled.MissionNotFound`, `swarm.packet.PacketError`.
"""

from __future__ import annotations

from swarmot.exit_codes import ExitCode


class SwarmotError(Exception):
    """Base of every user-facing swarmot error; `str(exc)` is the one-line message.

    `exit_code` is what the command line exits with (BAD_INPUT, 2, like argparse's usage errors, unless a
    subclass documents another).
    """

    exit_code: int = ExitCode.BAD_INPUT


class UsageError(SwarmotError):
    """A command-line option or argument is wrong (`swarmot.cli.CliError` is this class)."""


class MissionError(SwarmotError, ValueError):
    """A mission file, imported plan or other input file is unusable.

    The message reads `<file>: <field>: <what is wrong>`, so the user knows where to look.
    """


class KeyLoadError(SwarmotError, ValueError):
    """The mission key is missing, empty, malformed or too short (the message says where)."""


class FlightIdError(SwarmotError, ValueError):
    """A flight id is not 32 hexadecimal digits (see `swarmot.swarm.flight`)."""


class JournalError(SwarmotError):
    """A companion's durable log cannot be used for this flight (see `companion.journal`)."""
