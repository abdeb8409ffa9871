"""MAVSDK connection URLs, checked before anything starts (pure: text in, the URL or a ValueError out).

`swarmot run --vehicles udpin://0.0.0.0:99999,...` once started every companion, whose MAVSDK
refused the URL (`CONNECTION_URL_INVALID`) on its own stderr, and the run exited 1 after 8 s
with nothing on its own (issue #23). This is the one parser `swarmot run --vehicles` and
`swarmot companion --connect` share, so both refuse such a URL at once with one line.

Accepted, as MAVSDK's `CliArg` reads them (its cli_arg_test.cpp):

- `udpin://[HOST]:PORT`, `tcpin://[HOST]:PORT` and the older `udp://[HOST]:PORT`,
  `tcp://[HOST]:PORT` (no host: every interface);
- `udpout://HOST:PORT`, `tcpout://HOST:PORT` (a host to send to: not 0.0.0.0);
- `serial://DEVICE:BAUD`, `serial_flowcontrol://DEVICE:BAUD` (DEVICE a path such as /dev/ttyS0
  or COMn; the baud rate is required).

HOST is an IPv4 address or a host name, PORT 1-65535.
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
        device, colon, baud = rest.rpartition(":")
        if not device or not (device.startswith("/") or re.fullmatch(r"COM[0-9]+", device)):
            raise ValueError(f"{shown}: expected {scheme}://DEVICE:BAUD with DEVICE a path or COMn "
                             "(serial:///dev/ttyUSB0:57600)")
        if not (baud.isdigit() and len(baud) <= 9 and 0 < int(baud) <= MAX_BAUD):
            raise ValueError(f"{shown}: the baud rate must be a positive integer, got {baud[:20]!r}")
        return url
    host, colon, port = rest.rpartition(":")
    if not colon:
        raise ValueError(f"{shown}: expected {scheme}://HOST:PORT")
    if host and not _HOST.match(host):
        raise ValueError(f"{shown}: {host[:60]!r} is not an IPv4 address or host name")
    if scheme.endswith("out") and host in ("", "0.0.0.0"):
        raise ValueError(f"{shown}: {scheme} needs the address to send to (e.g. {scheme}://127.0.0.1:5760)")
    if not (port.isdigit() and len(port) <= 5 and 1 <= int(port) <= 65535):
        raise ValueError(f"{shown}: port must be between 1 and 65535, got {port[:20]!r}")
    return url


__all__ = ["SCHEMES", "parse_connection_url"]
