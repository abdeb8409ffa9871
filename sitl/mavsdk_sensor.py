"""Reading the simulator's payload sensor (NAMED_VALUE_FLOAT) through MAVSDK 4's MavlinkDirect.

MAVSDK has no typed plugin for NAMED_VALUE_FLOAT; its MavlinkDirect plugin hands over any
incoming message by name, with the fields as a JSON string::

    '{"message_id":251,"message_name":"NAMED_VALUE_FLOAT","name":"CHEM","time_boot_ms":221,"value":2.0}'

This is the companion-side recipe (works against a real PX4 that forwards a payload's
NAMED_VALUE_FLOAT, too)::

    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
    direct = MavlinkDirectAsync(system)                 # system from Mavsdk.first_autopilot()
    async for msg in direct.subscribe_message("NAMED_VALUE_FLOAT"):
        fields = json.loads(msg.fields_json)
        if fields["name"] == "CHEM":
            reading = fields["value"]

:func:`sensor_readings` wraps exactly that. Notes: the subscription yields only messages that
arrive after it starts (no replay of the last value); ``msg.system_id`` is the sender's sysid;
``name`` arrives with its NUL padding already stripped.
"""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from dataclasses import dataclass


@dataclass(frozen=True)
class SensorReading:
    name: str
    value: float
    time_boot_ms: int
    system_id: int


async def sensor_readings(system, name: str = "CHEM") -> AsyncIterator[SensorReading]:
    """Yield each NAMED_VALUE_FLOAT called ``name`` that ``system`` sends (async generator)."""
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync

    direct = MavlinkDirectAsync(system)
    async for msg in direct.subscribe_message("NAMED_VALUE_FLOAT"):
        try:
            fields = json.loads(msg.fields_json)
        except ValueError:
            continue
        if fields.get("name") == name:
            yield SensorReading(name, float(fields["value"]), int(fields.get("time_boot_ms", 0)), msg.system_id)
