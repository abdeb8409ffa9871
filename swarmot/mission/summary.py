"""A few human-readable lines about a mission, for `swarmot mission check` (pure)."""

from __future__ import annotations

import math

from swarmot.mission.airspace import altitude_plan
from swarmot.mission.model import Mission, Waypoint


def waypoints_in_sources(mission: Mission) -> list[Waypoint]:
    """Waypoints within some source's radius: the ones a binary sensor reads as 1."""
    return [
        w for w in mission.waypoints
        if any(math.hypot(w.east - s.east, w.north - s.north) <= s.radius_m for s in mission.world.sources)
    ]


def _ids(values: list[int]) -> str:
    return ", ".join(str(v) for v in values)


def slot_lines(mission: Mission) -> list[str]:
    """Where to put each vehicle: its slot in the mission frame and as latitude, longitude, so
    that a field team (or a SITL's home parameters) can place it; its companion refuses a home
    farther from it than the mission allows."""
    out = []
    for d in mission.drones:
        east, north = mission.slot(d.id)
        p = mission.frame.to_geo(east, north)
        out.append(f"slot       drone {d.id}: {east:g} m E, {north:g} m N of home = {p.lat:.7f}, {p.lon:.7f}")
    return out


def launch_line(mission: Mission) -> str:
    """The launch layout: how it was made, the closest two slots and the extent around home."""
    slots = [mission.slot(d.id) for d in mission.drones]
    layout = mission.launch_layout
    if layout.kind == "slots":
        kind = "given slots"
    else:
        spacing = layout.spacing_m if layout.spacing_m is not None else 2.0 * mission.min_separation_m
        kind = f"{layout.kind} (spacing {spacing:g} m" + (f", turned {layout.heading_deg:g} deg)"
                                                          if layout.heading_deg else ")")
    easts = [e for e, _ in slots]
    norths = [n for _, n in slots]
    closest = min((math.dist(a, b) for i, a in enumerate(slots) for b in slots[i + 1:]), default=None)
    apart = f", closest pair {closest:.1f} m apart" if closest is not None else ""
    return (f"launch     {kind}, {len(slots)} slot(s){apart}, extent {max(easts) - min(easts):.0f} m E-W x "
            f"{max(norths) - min(norths):.0f} m N-S (east {min(easts):.0f}..{max(easts):.0f}, "
            f"north {min(norths):.0f}..{max(norths):.0f})")


def summarize(mission: Mission) -> list[str]:
    """Lines describing drones, waypoints and their extent, the launch slots, the airspace,
    the world and the swarm link."""
    easts = [w.east for w in mission.waypoints]
    norths = [w.north for w in mission.waypoints]
    farthest = max(math.hypot(e, n) for e, n in zip(easts, norths, strict=True))
    d0 = mission.drones[0]
    same_battery = all((d.start_percent, d.dropout_percent, d.reserve_percent)
                       == (d0.start_percent, d0.dropout_percent, d0.reserve_percent) for d in mission.drones)
    battery = (f"start {d0.start_percent:g}%, drop out below {d0.dropout_percent:g}%"
               + (f", reserve {d0.reserve_percent:g}%" if d0.reserve_percent is not None else "")
               if same_battery else "per-drone battery overrides")
    world = mission.world
    hits = waypoints_in_sources(mission)
    swarm = mission.swarm
    key = (f"key {swarm.key_file.name} ({len(swarm.key or b'')} bytes)" if swarm.key_file
           else "NO KEY FILE (set swarm.key_file before flying)")
    return [
        f"mission    {mission.name!r} (id {mission.id}), strategy {mission.strategy}, "
        f"altitude {mission.altitude_m:g} m, cruise {mission.cruise_speed_m_s:g} m/s, "
        f"acceptance {mission.acceptance_radius_m:g} m, dwell {mission.dwell_s:g} s",
        f"home       {mission.home.lat:.7f}, {mission.home.lon:.7f}, {mission.home.alt:g} m AMSL",
        f"drones     {len(mission.drones)} (ids {_ids([d.id for d in mission.drones])}), {battery}",
        f"waypoints  {len(mission.waypoints)}, extent {max(easts) - min(easts):.0f} m E-W x "
        f"{max(norths) - min(norths):.0f} m N-S (east {min(easts):.0f}..{max(easts):.0f}, "
        f"north {min(norths):.0f}..{max(norths):.0f}), farthest {farthest:.0f} m from home",
        launch_line(mission),
        f"airspace   min separation {mission.min_separation_m:g} m (3-D, airborne), "
        f"ceiling {mission.max_altitude_m:g} m above home; {_layers(mission)}",
        *(("fence      " if k == 0 else " " * 11) + line for k, line in enumerate(mission.geofence.describe())),
        f"world      sensor {world.sensor.name} ({world.sensor.model}, {world.sensor.rate_hz:g} Hz), "
        f"{len(world.sources)} chemical source(s); waypoints inside a source: "
        f"{_ids([w.id for w in hits]) or 'none'}",
        f"swarm      {swarm.address}:{swarm.port}, heartbeat {swarm.heartbeat_s:g} s, "
        f"silence timeout {swarm.silence_timeout_s:g} s, {key}",
        "signatures " + (f"per-drone Ed25519, {len(mission.signatures.public_keys)} public keys (102-byte packets)"
                         if mission.signatures is not None else "none: HMAC only (38-byte packets)"),
    ]


def _layers(mission: Mission) -> str:
    plan = altitude_plan(mission)
    most = max(sum(1 for d in plan.assignment if plan.layer_of(d) == k) for k in range(len(plan.layers)))
    return (f"{len(plan.layers)} cruise layer(s) at {', '.join(f'{a:g}' for a in plan.layers)} m, "
            f"passing bands {plan.band_offset_m:g} m above each, up to {most} drone(s) a layer")
