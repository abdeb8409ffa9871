"""Point-mass motion toward a target under speed and acceleration limits (pure).

The profile is the usual trapezoid: accelerate at ``accel`` up to ``max_speed``, and brake
so that the vehicle can stop at the target (v <= sqrt(2 a d)). Steps take an explicit dt so
tests can fly a whole mission without sleeping.
"""

from __future__ import annotations

import math


def braking_speed(dist: float, accel: float, dt: float) -> float:
    """Highest speed from which braking at ``accel`` in steps of ``dt`` stops within ``dist``
    (the discrete form of sqrt(2 a d), which would overshoot by up to a step)."""
    half = 0.5 * accel * dt
    return min(math.sqrt(2.0 * accel * dist + half * half) - half, dist / dt)


def approach_2d(
    pos: tuple[float, float],
    vel: tuple[float, float],
    target: tuple[float, float],
    max_speed: float,
    accel: float,
    dt: float,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """One step of horizontal motion; returns (new position, new velocity).

    The final snap onto the target removes at most 2 * accel * dt of speed, so the step
    never exceeds twice the acceleration limit and never oscillates around the target.
    """
    dx, dy = target[0] - pos[0], target[1] - pos[1]
    dist = math.hypot(dx, dy)
    speed_now = math.hypot(*vel)
    if dist < 1e-6 and speed_now < 1e-6:
        return target, (0.0, 0.0)
    desired_speed = min(max_speed, braking_speed(dist, accel, dt)) if dist > 0 else 0.0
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
    if (dist <= step and math.hypot(vx, vy) <= 2.0 * accel * dt) or dist < 1e-4:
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
    desired = math.copysign(min(limit, braking_speed(abs(d), accel, dt)), d)
    dv = max(-accel * dt, min(accel * dt, desired - vel))
    vel += dv
    if (abs(d) <= abs(vel) * dt and abs(vel) <= 2.0 * accel * dt) or abs(d) < 1e-4:
        return target, 0.0
    return pos + vel * dt, vel
