"""Maps of a run like the paper's Fig. 4 (matplotlib, Agg backend; no display needed).

Panel (a): the waypoints, blue where there is no chemical and orange where there is (from the
mission's simulated world, and from positive readings reported in flight); panels (b), (c), ...:
one per strategy, each drone's ground-truth path in its own colour, numbered visit order.
Given each strategy's separation verdict (`swarmot.audit.separation`, as in results.json), a
strategy's panel also marks where the closest approach happened and between which pair, and in
red every pair that came closer than the separation and every drone above the ceiling, so a
broken rule is seen where it happened.

Given each strategy's fence (results.json's `"fence"`, `swarmot.runner.results`), every panel
shows it: inclusion zones as a dashed outline, exclusion zones hatched light red; and a
strategy's panel marks each breach in red at its farthest point with the drone's id and how far
out it was. The panels' extent includes the whole fence.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Circle, Polygon

NO_CHEMICAL = "tab:blue"
CHEMICAL = "tab:orange"
DRONE_COLOURS = ["tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]
LINESTYLES = ["-", "--", ":", "-."]


def drone_style(k: int, n: int) -> tuple[Any, str]:
    """Colour and line style of the k-th of n drones: distinct colours (never the waypoints'
    blue and orange), then line styles once the colours run out."""
    if n <= len(DRONE_COLOURS):
        return DRONE_COLOURS[k], "-"
    palette = [plt.get_cmap("tab20")(i) for i in range(4, 20)]  # tab20 without blues and oranges
    return palette[k % len(palette)], LINESTYLES[(k // len(palette)) % len(LINESTYLES)]
TITLES = {"ot": "Optimal transport (dynamic ADMM)", "greedy": "Greedy allocation"}
BROKEN = "red"
MAX_LABELLED = 8  # violations labelled with their pair; the rest are marked only
FENCE = "dimgray"
EXCLUDED = (1.0, 0.0, 0.0, 0.12)  # light red: where no drone may fly
MAX_BREACHES_LABELLED = 8  # the worst breaches labelled with drone and distance; the rest are marked only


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


def _separation(ax, sep: Mapping[str, Any]) -> None:
    """The closest approach (black, or red if it broke the separation), every other violating
    pair and every ceiling breach (red), on a strategy's panel."""
    violations = list(sep.get("violations") or [])
    for k, v in enumerate(violations):
        ax.scatter([v["east"]], [v["north"]], marker="x", s=60, color=BROKEN, linewidths=1.8, zorder=6)
        if 0 < k < MAX_LABELLED:
            ax.annotate(f"{v['drones'][0]}-{v['drones'][1]} {v['distance_m']:.1f} m", (v["east"], v["north"]),
                        textcoords="offset points", xytext=(5, -10), fontsize=7, color=BROKEN, zorder=6)
    closest = sep.get("closest_approach")
    if closest:
        broken = bool(violations)
        colour = BROKEN if broken else "black"
        ax.scatter([closest["east"]], [closest["north"]], marker="D", s=55, facecolors="none", edgecolors=colour,
                   linewidths=1.6, zorder=7,
                   label=f"closest {closest['distance_m']:.1f} m: UAV {closest['drones'][0]} & {closest['drones'][1]}"
                         + (f" (< {sep.get('min_separation_m', 0):g} m)" if broken else ""))
        if broken:  # held: the legend names it; a label beside the marker would cover the launch area
            ax.annotate(f"{closest['drones'][0]}-{closest['drones'][1]} {closest['distance_m']:.1f} m",
                        (closest["east"], closest["north"]), textcoords="offset points", xytext=(6, 6),
                        fontsize=8, color=colour, fontweight="bold", zorder=7)
    for b in sep.get("altitude_breaches") or []:
        ax.scatter([b["east"]], [b["north"]], marker="^", s=70, color=BROKEN, edgecolors="black", linewidths=0.6,
                   zorder=7)
        ax.annotate(f"UAV {b['drone']} {b['up']:.0f} m", (b["east"], b["north"]), textcoords="offset points",
                    xytext=(6, -12), fontsize=7, color=BROKEN, zorder=7)
    if violations or sep.get("altitude_breaches"):
        ax.scatter([], [], marker="x", color=BROKEN,
                   label=f"broken: {len(violations)} pairs < {sep.get('min_separation_m', 0):g} m, "
                         f"{len(sep.get('altitude_breaches') or [])} above {sep.get('max_altitude_m', 0):g} m")


def _fence(ax, fence: Mapping[str, Any]) -> None:
    """The fence's zones: inclusions dashed, exclusions hatched light red (patches widen the axes' extent)."""
    first = {True: True, False: True}
    for z in fence.get("zones") or []:
        inclusion = bool(z.get("inclusion", True))
        style: dict[str, Any] = ({"fill": False, "linestyle": "--", "edgecolor": FENCE, "linewidth": 1.3}
                                 if inclusion else
                                 {"facecolor": EXCLUDED, "edgecolor": "red", "hatch": "//", "linewidth": 0.8})
        zorder = 1.0 if inclusion else 2.5  # a no-fly zone over the paths (it is translucent): seen where crossed
        label = None
        if first[inclusion]:
            how = "derived" if fence.get("derived") else "given"
            label = f"fence ({how})" if inclusion else "no-fly zone"
            first[inclusion] = False
        if z.get("shape") == "circle":
            patch: Any = Circle(tuple(z["center"]), float(z["radius_m"]), zorder=zorder, label=label, **style)
        else:
            patch = Polygon([tuple(p) for p in z["points"]], closed=True, zorder=zorder, label=label, **style)
        ax.add_patch(patch)


def _breaches(ax, fence: Mapping[str, Any]) -> None:
    """Each breach in red at its farthest point: the drone's id and how far past the fence."""
    breaches = list(fence.get("breaches") or [])
    for k, b in enumerate(breaches):
        ax.scatter([b["east"]], [b["north"]], marker="X", s=80, color=BROKEN, edgecolors="black", linewidths=0.6,
                   zorder=8, label=f"fence breaches: {len(breaches)}" if k == 0 else None)
        if k < MAX_BREACHES_LABELLED:
            far = (f"{b['outside_m']:.1f} m out" if b["outside_m"] > 0 else
                   f"+{max(b['above_ceiling_m'], b['below_floor_m']):.1f} m " +
                   ("up" if b["above_ceiling_m"] > 0 else "down"))
            ax.annotate(f"UAV {b['drone']} {far}", (b["east"], b["north"]), textcoords="offset points",
                        xytext=(7, 5), fontsize=7, color=BROKEN, fontweight="bold", zorder=8)


def draw_maps(path: str | Path, waypoints: Sequence[Mapping[str, Any]],
              panels: Mapping[str, Mapping[int, Sequence[tuple[float, float]]]],
              chemical: Sequence[int] = (), sources: Sequence[Mapping[str, float]] = (),
              distances: Mapping[str, Mapping[int, float]] | None = None, title: str = "",
              separation: Mapping[str, Mapping[str, Any]] | None = None,
              fence: Mapping[str, Mapping[str, Any]] | None = None) -> Path:
    """Write a PNG: waypoint map, then one panel per strategy of drone paths (east, north);
    `separation`: each strategy's verdict (`SeparationVerdict.as_dict()`) to mark on its panel;
    `fence`: each strategy's results.json `"fence"` (zones on every panel, its breaches on its own)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    chem = set(chemical)
    n = 1 + len(panels)
    drones = max((len(p) for p in panels.values()), default=0)
    height = 5.4 + (0.25 * math.ceil(drones / 4) + 0.4 if drones > 4 else 0.0)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, height), squeeze=False)
    ax0 = axes[0][0]
    for s in sources:
        ax0.add_patch(plt.Circle((s["east"], s["north"]), s["radius_m"], color=CHEMICAL, alpha=0.15, zorder=1))
    _waypoints(ax0, waypoints, chem)
    any_fence = next((f for f in (fence or {}).values() if f), None)
    if any_fence:
        _fence(ax0, any_fence)
    ax0.scatter([], [], color=NO_CHEMICAL, label="no chemical")
    ax0.scatter([], [], color=CHEMICAL, label="chemical")
    ax0.legend(loc="lower right", fontsize=8)
    ax0.set_title("(a) Waypoint map")
    for k, (strategy, paths) in enumerate(panels.items(), start=1):
        ax = axes[0][k]
        _waypoints(ax, waypoints, chem)
        own_fence = (fence or {}).get(strategy) or any_fence
        if own_fence:
            _fence(ax, own_fence)
        for i, drone in enumerate(sorted(paths)):
            pts = list(paths[drone])
            colour, style = drone_style(i, len(paths))
            label = f"UAV {drone}"
            if distances and drone in distances.get(strategy, {}):
                label += f" ({distances[strategy][drone]:.0f} m)"
            if pts:
                xs, ys = zip(*pts, strict=True)
                ax.plot(xs, ys, color=colour, linestyle=style, linewidth=1.6, label=label, zorder=2)
            else:
                ax.plot([], [], color=colour, label=label + " (no track)")
        if separation and separation.get(strategy):
            _separation(ax, separation[strategy])
        if fence and fence.get(strategy):
            _breaches(ax, fence[strategy])
        if len(paths) <= 4:
            ax.legend(loc="lower right", fontsize=8)
        else:  # below the panel, so it hides no path
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=7, ncol=min(4, len(paths)))
        ax.set_title(f"({chr(ord('a') + k)}) {TITLES.get(strategy, strategy)}")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
