"""MAVSDK connection URLs, checked before anything starts (pure: text in, the URL or a ValueError out).

`swarmot run --vehicles udpin://0.0.0.0:99999,...` once started every companion, whose MAVSDK
refused the URL (`CONNECTION_URL_INVALID`) on its own stderr, and the run exited 1 after 8 s
with nothing on its own (issue #23). This is the one parser `swarmot run --vehicles` and
`swarmot companion --connect` share, so both refuse such a URL at once with one line.

Accepted, as MAVSDK's `CliArg` reads them:

- `udpin://HOST:PORT`, `udpout://HOST:PORT`, `tcpin://HOST:PORT`, `tcpout://HOST:PORT`
  (HOST an IPv4 address or a host name, PORT 1-65535);
- the older `udp://[HOST][:PORT]` and `tcp://[HOST][:PORT]`;
- `serial://DEVICE[:BAUD]` and `serial_flowcontrol://DEVICE[:BAUD]` (BAUD a positive integer).
"""

from __future__ import annotations

import re

SCHEMES = ("udpin", "udpout", "tcpin", "tcpout", "serial", "serial_flowcontrol", "udp", "tcp")
_HOST = re.compile(r"^(?=.{1,253}$)[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?(?:\.[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}"
                   r"[A-Za-z0-9])?)*$")
MAX_BAUD = 100_000_000


def parse_connection_url(url: str) -> str:
    """`url` if MAVSDK would take it; else a ValueError saying what is wrong (without the option name)."""
    url = url.strip()
    scheme, sep, rest = url.partition("://")
    shown = repr(url[:80])
    if not sep or scheme not in SCHEMES:
        raise ValueError(f"{shown} is not a MAVSDK connection URL (udpin://HOST:PORT, udpout://, tcpin://, "
                         "tcpout://HOST:PORT, serial://DEVICE:BAUD)")
    if scheme.startswith("serial"):
        device, colon, baud = rest.rpartition(":") if ":" in rest else (rest, "", "")
        if not device:
            raise ValueError(f"{shown}: no serial device (serial:///dev/ttyUSB0:57600)")
        if colon and not (baud.isdigit() and 0 < int(baud) <= MAX_BAUD):
            raise ValueError(f"{shown}: the baud rate must be a positive integer, got {baud[:20]!r}")
        return url
    host, colon, port = rest.rpartition(":") if ":" in rest else (rest, "", "")
    legacy = scheme in ("udp", "tcp")
    if not colon and not legacy:
        raise ValueError(f"{shown}: expected {scheme}://HOST:PORT")
    if host and not _HOST.match(host):
        raise ValueError(f"{shown}: {host[:60]!r} is not an IPv4 address or host name")
    if not host and not legacy:
        raise ValueError(f"{shown}: no host (e.g. {scheme}://0.0.0.0:14540)")
    if colon and not (port.isdigit() and len(port) <= 5 and 1 <= int(port) <= 65535):
        raise ValueError(f"{shown}: port must be between 1 and 65535, got {port[:20]!r}")
    return url


__all__ = ["SCHEMES", "parse_connection_url"]
