"""Maps of a run like the paper's Fig. 4 (matplotlib, Agg backend; no display needed).

Panel (a): the waypoints, blue where there is no chemical and orange where there is (from the
mission's simulated world, and from positive readings reported in flight); panels (b), (c), ...:
one per strategy, each drone's ground-truth path in its own colour, numbered visit order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

NO_CHEMICAL = "tab:blue"
CHEMICAL = "tab:orange"
DRONE_COLOURS = ["tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]
TITLES = {"ot": "Optimal transport (dynamic ADMM)", "greedy": "Greedy allocation"}


def _waypoints(ax, waypoints: Sequence[Mapping[str, Any]], chemical: set[int], labels: bool = True) -> None:
    for w in waypoints:
        colour = CHEMICAL if w["id"] in chemical else NO_CHEMICAL
        ax.scatter([w["east"]], [w["north"]], s=70, color=colour, edgecolors="black", linewidths=0.6, zorder=3)
        if labels:
            ax.annotate(str(w["id"]), (w["east"], w["north"]), textcoords="offset points", xytext=(5, 5),
                        fontsize=8, zorder=4)
    ax.scatter([0.0], [0.0], marker="^", s=90, color="black", zorder=3)
    ax.annotate("home", (0.0, 0.0), textcoords="offset points", xytext=(6, -10), fontsize=8)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def draw_maps(path: str | Path, waypoints: Sequence[Mapping[str, Any]],
              panels: Mapping[str, Mapping[int, Sequence[tuple[float, float]]]],
              chemical: Sequence[int] = (), sources: Sequence[Mapping[str, float]] = (),
              distances: Mapping[str, Mapping[int, float]] | None = None, title: str = "") -> Path:
    """Write a PNG: waypoint map, then one panel per strategy of drone paths (east, north)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    chem = set(chemical)
    n = 1 + len(panels)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 5.4), squeeze=False)
    ax0 = axes[0][0]
    for s in sources:
        ax0.add_patch(plt.Circle((s["east"], s["north"]), s["radius_m"], color=CHEMICAL, alpha=0.15, zorder=1))
    _waypoints(ax0, waypoints, chem)
    ax0.scatter([], [], color=NO_CHEMICAL, label="no chemical")
    ax0.scatter([], [], color=CHEMICAL, label="chemical")
    ax0.legend(loc="lower right", fontsize=8)
    ax0.set_title("(a) Waypoint map")
    for k, (strategy, paths) in enumerate(panels.items(), start=1):
        ax = axes[0][k]
        _waypoints(ax, waypoints, chem)
        for i, drone in enumerate(sorted(paths)):
            pts = list(paths[drone])
            colour = DRONE_COLOURS[i % len(DRONE_COLOURS)]
            label = f"UAV {drone}"
            if distances and drone in distances.get(strategy, {}):
                label += f" ({distances[strategy][drone]:.0f} m)"
            if pts:
                xs, ys = zip(*pts)
                ax.plot(xs, ys, color=colour, linewidth=1.6, label=label, zorder=2)
            else:
                ax.plot([], [], color=colour, label=label + " (no track)")
        ax.legend(loc="lower right", fontsize=8)
        ax.set_title(f"({chr(ord('a') + k)}) {TITLES.get(strategy, strategy)}")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
