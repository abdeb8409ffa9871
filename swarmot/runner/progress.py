"""Live progress (pure rendering): a compact table redrawn in place on a terminal, plain lines
otherwise. The runner fills `DroneRow`s from the simulator's control port (mode, battery, in
air), from its passive swarm listener (target = reservation, visited count) and from the
companions' logs as they grow (report delivery latency)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

CURSOR_UP_AND_CLEAR = "\x1b[{n}F\x1b[J"


@dataclass(frozen=True)
class DroneRow:
    drone: int
    mode: str | None = None  # simulator flight mode; None when the status poll failed
    armed: bool | None = None
    in_air: bool | None = None
    battery_pct: float | None = None
    target: int | None = None
    visited: int = 0
    companion: str = "running"  # "running", "exit 0", "exit 3", "dropped"

    @property
    def state(self) -> str:
        if self.mode is None:
            return "?"
        if self.in_air:
            return self.mode.lower()
        if self.visited:
            return "landed"
        return "armed" if self.armed else "ground"


@dataclass(frozen=True)
class Header:
    strategy: str
    elapsed_s: float
    visited: int
    total: int
    timeout_s: float | None = None
    latency_p50_s: float | None = None  # report delivery latency over the last half minute
    latency_p99_s: float | None = None

    @property
    def latency(self) -> str:
        if self.latency_p50_s is None or self.latency_p99_s is None:
            return ""
        return f"   report latency p50 {self.latency_p50_s:.2f} s, p99 {self.latency_p99_s:.2f} s"


def _target(row: DroneRow) -> str:
    return "-" if row.target is None else f"WP{row.target}"


def _battery(row: DroneRow) -> str:
    return "-" if row.battery_pct is None else f"{row.battery_pct:.0f}%"


def render_table(header: Header, rows: Sequence[DroneRow]) -> list[str]:
    """The TTY form: a title line and one line per drone."""
    limit = f" / limit {header.timeout_s:.0f} s" if header.timeout_s else ""
    lines = [f"[{header.strategy}] {header.elapsed_s:6.1f} s{limit}   waypoints visited "
             f"{header.visited}/{header.total}{header.latency}",
             f"  {'UAV':>3}  {'state':<8} {'batt':>5}  {'target':<7} {'visited':>7}  companion"]
    for r in rows:
        lines.append(f"  {r.drone:>3}  {r.state:<8} {_battery(r):>5}  {_target(r):<7} {r.visited:>7}  {r.companion}")
    return lines


def render_line(header: Header, rows: Sequence[DroneRow]) -> str:
    """The non-TTY form: one line for the whole swarm."""
    parts = [f"UAV{r.drone} {r.state} {_battery(r)} ->{_target(r)} v{r.visited}"
             + ("" if r.companion == "running" else f" ({r.companion})") for r in rows]
    latency = "" if header.latency_p99_s is None else f" latency p99 {header.latency_p99_s:.2f}s"
    return (f"[{header.strategy}] {header.elapsed_s:.0f}s visited {header.visited}/{header.total}{latency}: "
            + "; ".join(parts))


class ProgressPrinter:
    """Writes progress to a stream: redraws the table in place on a TTY, else prints a line
    every `line_interval_s`. Event lines (arrivals, errors) scroll above the table."""

    def __init__(self, stream, tty: bool | None = None, line_interval_s: float = 5.0) -> None:
        self.stream = stream
        self.tty = stream.isatty() if tty is None else tty
        self.line_interval_s = line_interval_s
        self._drawn = 0
        self._last_line = -1e9

    def _clear(self) -> None:
        if self.tty and self._drawn:
            self.stream.write(CURSOR_UP_AND_CLEAR.format(n=self._drawn))
            self._drawn = 0

    def update(self, header: Header, rows: Sequence[DroneRow], now: float, force: bool = False) -> None:
        if self.tty:
            self._clear()
            lines = render_table(header, rows)
            self.stream.write("\n".join(lines) + "\n")
            self._drawn = len(lines)
        elif force or now - self._last_line >= self.line_interval_s:
            self._last_line = now
            self.stream.write(render_line(header, rows) + "\n")
        self.stream.flush()

    def event(self, text: str) -> None:
        self._clear()
        self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        """Leave the last table on screen; the next output starts below it."""
        self._drawn = 0
