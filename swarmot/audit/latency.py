"""Report delivery latency from the companions' own logs.

For every HEADING and ARRIVED a drone issued (its first `report_sent` record of that report),
and every peer that applied it (that peer's first `report_received` record of the same
report), the delivery took `received.t - sent.t`. On one host the logs share a clock; across
drones it is as good as their clock sync (GPS time on real drones). A report a peer never
applied (superseded before it arrived, or the peer was down) is not a delivery.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from swarmot.log_kinds import REPORT_KINDS, LogKind

MEASURED = ("Heading", "Arrived")
_Identity = tuple[str, int, int, int | None]  # report kind, sender, waypoint, Heading version


@dataclass(frozen=True)
class Delivery:
    origin: int
    receiver: int
    report: str
    sent_t: float
    latency_s: float


@dataclass(frozen=True)
class LatencySummary:
    deliveries: int
    p50_s: float | None
    p99_s: float | None
    max_s: float | None

    def as_dict(self) -> dict[str, Any]:
        return {"deliveries": self.deliveries, "p50_s": _round(self.p50_s), "p99_s": _round(self.p99_s),
                "max_s": _round(self.max_s)}


def _identity(record: Mapping[str, Any]) -> _Identity | None:
    kind = record.get("report")
    if kind not in MEASURED:
        return None
    try:
        drone, waypoint = int(record["drone"]), int(record["waypoint"])
        third = int(record["version"]) if kind == "Heading" else None
    except (KeyError, TypeError, ValueError):
        return None
    return (kind, drone, waypoint, third)


class LatencyTracker:
    """Deliveries measured as the logs grow (the runner feeds it the new lines of each log).

    A report received before its sender's own record was read waits until that record comes.
    """

    def __init__(self) -> None:
        self._sent: dict[_Identity, float] = {}
        self._received: dict[tuple[int, _Identity], float] = {}
        self._waiting: dict[_Identity, list[tuple[int, float]]] = {}
        self.deliveries: list[Delivery] = []

    def feed(self, drone: int, records: Iterable[Mapping[str, Any]]) -> None:
        for rec in records:
            kind = rec.get("kind")
            if kind not in REPORT_KINDS:
                continue
            ident = _identity(rec)
            t = rec.get("t")
            if ident is None or isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
                continue
            if kind == LogKind.REPORT_SENT:
                if ident[1] == drone and ident not in self._sent:
                    self._sent[ident] = float(t)
                    for receiver, at in self._waiting.pop(ident, []):
                        self._add(ident, receiver, at)
            elif ident[1] != drone and (drone, ident) not in self._received:
                self._received[(drone, ident)] = float(t)
                if ident in self._sent:
                    self._add(ident, drone, float(t))
                else:
                    self._waiting.setdefault(ident, []).append((drone, float(t)))

    def _add(self, ident: _Identity, receiver: int, at: float) -> None:
        sent = self._sent[ident]
        self.deliveries.append(Delivery(ident[1], receiver, ident[0], sent, max(at - sent, 0.0)))


def deliveries(logs: Mapping[int, Iterable[Mapping[str, Any]]]) -> list[Delivery]:
    """Every measured delivery in `logs` (drone id -> its records, in log order)."""
    tracker = LatencyTracker()
    for drone, records in logs.items():
        tracker.feed(drone, records)
    return sorted(tracker.deliveries, key=lambda d: (d.sent_t, d.receiver))


def percentile(values: list[float], q: float) -> float | None:
    """The q-quantile (0..1) by the nearest-rank method; None for no values."""
    if not values:
        return None
    ordered = sorted(values)
    rank = max(1, math.ceil(q * len(ordered)))
    return ordered[min(rank, len(ordered)) - 1]


def summarize(items: Iterable[Delivery], *, since: float | None = None) -> LatencySummary:
    """p50 / p99 / max latency, optionally of the deliveries sent at or after `since`."""
    values = [d.latency_s for d in items if since is None or d.sent_t >= since]
    return LatencySummary(len(values), percentile(values, 0.5), percentile(values, 0.99),
                          max(values) if values else None)


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 4)
