"""Telemetry logs in the standard .tlog format: 8-byte big-endian UNIX microseconds, then
one raw MAVLink packet, repeated. QGroundControl, MAVProxy and
``pymavlink.mavutil.mavlink_connection(path)`` all read it."""

from __future__ import annotations

import struct
import time
from pathlib import Path
from typing import IO

from sitl import files


class TlogWriter:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] | None = files.open_output(self.path, "wb")  # a FIFO or device: refused

    def write(self, packet: bytes, timestamp: float | None = None) -> None:
        """Append one packet (one MAVLink frame, either direction)."""
        if self._file is None:
            return
        usec = int((time.time() if timestamp is None else timestamp) * 1e6)
        self._file.write(struct.pack(">Q", usec) + packet)

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
