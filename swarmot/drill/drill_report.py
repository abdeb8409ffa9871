"""The drill's table and results document (pure)."""

from __future__ import annotations

from typing import Any

from swarmot.drill.checker import Verdict

COLUMNS = ("scenario", "loss cfg", "loss meas", "forged", "replayed", "x-flight", "insider", "garbage", "rejected",
           "waypoints", "visited once", "readings lost", "mission s", "result")


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def row(v: Verdict) -> tuple[str, ...]:
    m = v.metrics
    return (
        v.scenario, _pct(m.get("loss_configured")), _pct(m.get("loss_measured")),
        str(m.get("forged_sent", 0)), str(m.get("replayed_sent", 0)), str(m.get("crossflight_sent", 0)),
        str(m.get("insider_sent", 0)), str(m.get("garbage_sent", 0)),
        str(sum((m.get("rejections") or {}).values())),
        str(m.get("waypoints", 0)), f"{m.get('visited_once', 0)}/{m.get('waypoints', 0)}",
        str(m.get("readings_lost", 0)),
        "-" if m.get("mission_time_s") is None else f"{m['mission_time_s']:.1f}",
        "PASS" if v.ok else "FAIL",
    )


def table(verdicts: list[Verdict]) -> str:
    rows = [COLUMNS] + [row(v) for v in verdicts]
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS))]
    lines = []
    for k, r in enumerate(rows):
        cells = [c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True))]
        lines.append("  ".join(cells).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def failure_lines(verdicts: list[Verdict]) -> list[str]:
    out = []
    for v in verdicts:
        for c in v.failures():
            out.append(f"{v.scenario}: {c.name}: {c.detail}")
        for note in v.notes:
            out.append(f"{v.scenario}: note: {note}")
    return out


def rejection_lines(verdicts: list[Verdict]) -> list[str]:
    """One line per scenario whose companions rejected datagrams: counts by reason."""
    out = []
    for v in verdicts:
        rej = v.metrics.get("rejections") or {}
        if rej:
            out.append(f"{v.scenario}: rejected by reason (final states): "
                       + ", ".join(f"{k} {n}" for k, n in sorted(rej.items())))
    return out


def results_document(verdicts: list[Verdict], *, mission: str, wall_s: float, jobs: int,
                     errors: dict[str, str] | None = None) -> dict[str, Any]:
    return {
        "mission": mission,
        "ok": bool(verdicts) and all(v.ok for v in verdicts) and not errors,
        "wall_time_s": round(wall_s, 1),
        "jobs": jobs,
        "scenarios": [v.to_dict() for v in verdicts],
        "errors": errors or {},
        "table": table(verdicts),
    }
