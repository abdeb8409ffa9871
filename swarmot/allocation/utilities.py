"""Utility builders: what makes a waypoint attractive to a drone, as the allocator's gamma, delta.

Mapping (all linear, as the paper's §III-A):

- Drone side, from travel distance: `gamma[i, j] = distance_weight * (1 - d_ij / distance_scale)`,
  where d_ij is the ground distance from drone i's reference position (the waypoint it is
  flying to or hovering at, else its position) to waypoint j, and `distance_scale` is a fixed
  length for the mission (e.g. the diagonal of its area). With each drone taking one waypoint,
  maximising sum(gamma) is minimising total distance; a fixed scale keeps utilities stable
  as waypoints are visited.
- Waypoint side, from importance: `delta[i, j] = importance_weight * importance[j]` for every
  drone i, with `importance[j] = base[j] + detection_gain * sum_k r_k * exp(-(d_jk / radius)^2)`
  over visited waypoints k with a positive reading r_k. A detection raises the importance of
  the waypoints around it, so the swarm converges on the plume (the paper's chemical survey).
  A waypoint with no reading contributes nothing: missing data never counts as a detection.
- Ties: `tie_breaker` gives each (drone id, waypoint id) pair a fixed pseudo-random number in
  [0, 1), the same on every machine, so that a tiny multiple of it makes the optimum unique.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from swarmot.allocation.problem import FloatArray


def distance_matrix(sources: ArrayLike, targets: ArrayLike) -> FloatArray:
    """Ground distances (n, m) between (n, 2) and (m, 2) east/north positions."""
    src = np.asarray(sources, dtype=float).reshape(-1, 2)
    dst = np.asarray(targets, dtype=float).reshape(-1, 2)
    distances: FloatArray = np.hypot(src[:, None, 0] - dst[None, :, 0], src[:, None, 1] - dst[None, :, 1])
    return distances


def gamma_from_distance(
    drone_positions: ArrayLike,
    waypoint_positions: ArrayLike,
    *,
    distance_scale: float,
    distance_weight: float = 10.0,
) -> FloatArray:
    """Drone-side utility: `distance_weight` at distance 0, falling linearly by distance."""
    if not distance_scale > 0:
        raise ValueError(f"distance_scale must be positive, got {distance_scale}")
    d = distance_matrix(drone_positions, waypoint_positions)
    return distance_weight * (1.0 - d / distance_scale)


def importance(
    waypoint_positions: ArrayLike,
    base: ArrayLike,
    readings: Mapping[int, float | None],
    *,
    detection_gain: float = 1.0,
    radius: float = 30.0,
) -> FloatArray:
    """Waypoint importance after the readings so far (index -> reading, None = no reading)."""
    pos = np.asarray(waypoint_positions, dtype=float).reshape(-1, 2)
    value = np.array(base, dtype=float).reshape(-1).copy()
    if value.shape[0] != pos.shape[0]:
        raise ValueError(f"{value.shape[0]} base importances for {pos.shape[0]} waypoints")
    for k in sorted(readings):
        r = readings[k]
        if r is None or not np.isfinite(r) or r <= 0:
            continue
        d = np.hypot(*(pos - pos[k]).T)
        value += detection_gain * r * np.exp(-((d / radius) ** 2))
    return value


def delta_from_importance(
    n_drones: int, waypoint_importance: ArrayLike, *, importance_weight: float = 10.0
) -> FloatArray:
    """Waypoint-side utility: the same importance for every drone."""
    imp = np.asarray(waypoint_importance, dtype=float).reshape(1, -1)
    return np.repeat(importance_weight * imp, n_drones, axis=0)


def tie_breaker(drone_ids: Sequence[int], waypoint_ids: Sequence[int]) -> FloatArray:
    """A fixed pseudo-random matrix in [0, 1) keyed by ids, not positions in the arrays."""
    out = np.empty((len(drone_ids), len(waypoint_ids)))
    for a, i in enumerate(drone_ids):
        for b, j in enumerate(waypoint_ids):
            digest = hashlib.blake2b(f"{int(i)}:{int(j)}".encode(), digest_size=8).digest()
            out[a, b] = int.from_bytes(digest, "big") / 2.0**64
    return out
