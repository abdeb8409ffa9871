"""Point-mass motion toward a target under speed and acceleration limits (pure).

The profile is the usual trapezoid: accelerate at ``accel`` up to ``max_speed``, and brake
so that the vehicle can stop at the target (v <= sqrt(2 a d)). Steps take an explicit dt so
tests can fly a whole mission without sleeping.
"""

from __future__ import annotations

import math


def approach_2d(
    pos: tuple[float, float],
    vel: tuple[float, float],
    target: tuple[float, float],
    max_speed: float,
    accel: float,
    dt: float,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """One step of horizontal motion; returns (new position, new velocity)."""
    dx, dy = target[0] - pos[0], target[1] - pos[1]
    dist = math.hypot(dx, dy)
    speed_now = math.hypot(*vel)
    if dist < 1e-6 and speed_now < 1e-6:
        return target, (0.0, 0.0)
    desired_speed = min(max_speed, math.sqrt(2.0 * accel * dist)) if dist > 0 else 0.0
    ux, uy = (dx / dist, dy / dist) if dist > 0 else (0.0, 0.0)
    want = (ux * desired_speed, uy * desired_speed)
    dvx, dvy = want[0] - vel[0], want[1] - vel[1]
    dv = math.hypot(dvx, dvy)
    max_dv = accel * dt
    if dv > max_dv:
        dvx, dvy = dvx * max_dv / dv, dvy * max_dv / dv
    vx, vy = vel[0] + dvx, vel[1] + dvy
    step = math.hypot(vx, vy) * dt
    # Arrive exactly rather than oscillate when the remaining distance fits in one step.
    if dist <= step and dist <= max(accel * dt * dt, 0.5 * max_speed * dt, 0.05):
        return target, (0.0, 0.0)
    return (pos[0] + vx * dt, pos[1] + vy * dt), (vx, vy)


def approach_1d(
    pos: float, vel: float, target: float, max_up: float, max_down: float, accel: float, dt: float
) -> tuple[float, float]:
    """One step of vertical motion with separate climb and descent speed limits."""
    d = target - pos
    if abs(d) < 1e-6 and abs(vel) < 1e-6:
        return target, 0.0
    limit = max_up if d > 0 else max_down
    desired = math.copysign(min(limit, math.sqrt(2.0 * accel * abs(d))), d)
    dv = max(-accel * dt, min(accel * dt, desired - vel))
    vel += dv
    if abs(d) <= abs(vel) * dt and abs(d) <= max(accel * dt * dt, 0.5 * limit * dt, 0.02):
        return target, 0.0
    return pos + vel * dt, vel
