"""The vehicle's own telemetry as a .tlog, recorded by the companion (`swarmot companion --tlog`).

MAVSDK 4 writes no tlog and its MavlinkDirect plugin hands messages over as JSON fields, so
each received message is encoded again with pymavlink (same message, same fields, the
vehicle's system and component id) and stored in the standard tlog layout: an 8-byte
big-endian microsecond UNIX timestamp before every packet. pymavlink
(`mavutil.mavlink_connection(path)`), QGroundControl and MAVProxy read the result. Sequence
numbers and signatures are the writer's, not the vehicle's: the file says what arrived, not
the bytes it arrived in.

`swarmot run --vehicles` uses these files instead of simulator ground truth
(`swarmot.runner.tracks`).
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import IO, Any

from pymavlink.dialects.v20 import common as mavlink

from swarmot import files

FLUSH_EVERY_S = 1.0


class _Sink:
    """pymavlink's MAVLink wants a file-like object with write(); we take the packed bytes."""

    def __init__(self) -> None:
        self.data = b""

    def write(self, data: bytes) -> None:
        self.data = bytes(data)


class TlogWriter:
    """Append MavlinkDirect messages (name, ids, JSON fields) to a .tlog; bad input is counted."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._file: IO[bytes] = files.open_output(path, "ab")  # a FIFO or device is refused, not waited on
        self._sink = _Sink()
        self._encoders: dict[tuple[int, int], mavlink.MAVLink] = {}
        self._by_name = {cls.msgname: cls for cls in mavlink.mavlink_map.values()}
        self._last_flush = -math.inf
        self.written = 0
        self.skipped = 0

    def write(self, name: str, system_id: int, component_id: int, fields_json: str, unix_time: float) -> bool:
        packet = self.encode(name, system_id, component_id, fields_json)
        if packet is None:
            self.skipped += 1
            return False
        self._file.write(struct.pack(">Q", int(unix_time * 1e6)) + packet)
        self.written += 1
        if unix_time - self._last_flush >= FLUSH_EVERY_S:
            self._last_flush = unix_time
            self._file.flush()
        return True

    def encode(self, name: str, system_id: int, component_id: int, fields_json: str) -> bytes | None:
        cls = self._by_name.get(name)
        if cls is None:
            return None
        try:
            fields = json.loads(fields_json)
            message = cls(**{f: _value(fields[f], cls, f) for f in cls.fieldnames if f in fields})
            encoder = self._encoders.get((system_id, component_id))
            if encoder is None:
                encoder = mavlink.MAVLink(self._sink, srcSystem=system_id & 0xFF, srcComponent=component_id & 0xFF)
                self._encoders[(system_id, component_id)] = encoder
            encoder.send(message)
        except (ValueError, TypeError, KeyError, struct.error):
            return None
        return self._sink.data

    def close(self) -> None:
        try:
            self._file.flush()
        finally:
            self._file.close()


def _value(value: Any, cls: Any, field: str) -> Any:
    """JSON null is NaN for float fields; char arrays travel as text."""
    kind = cls.fieldtypes[cls.fieldnames.index(field)]
    if isinstance(value, list):
        return [math.nan if v is None else v for v in value]
    if value is None:
        return math.nan if kind in ("float", "double") else 0
    if kind == "char" and isinstance(value, str):
        return value.encode("utf-8", "replace")
    return value
