"""Swarm network: authenticated three-integer reports, replicated mission state, UDP transport.

Pure cores: `reports` (what the three integers mean), `packet` (38-byte signed wire format),
`replay` (time-stamped sequence numbers and replay guard), `flight` (per-flight packet keys),
`state` (replicated mission facts), `node` (sans-IO protocol with anti-entropy by origin) and
its `events`, `faults` and
`simulation` (lossy in-memory bus).
Thin shell: `transport` (asyncio UDP broadcast / multicast), the only module that imports socket
and therefore not imported here.
"""

from .events import (
    CannotReport,
    Event,
    OperatorOrdered,
    PacketRejected,
    PeerSilent,
    PositionHeard,
    ReportApplied,
    ReservationLost,
    SilenceRefuted,
)
from .faults import FaultConfig, plan_delivery
from .flight import flight_key, format_flight_id, new_flight_id, parse_flight_id
from .keys import KeyLoadError, generate_key_file, load_key
from .node import NodeConfig, SwarmNode
from .packet import PACKET_SIZE, Packet, PacketError, Reason, decode, encode
from .replay import ReplayGuard, SequenceSource
from .reports import (
    NO_READING,
    OPERATOR_SENDER,
    READING_SCALE,
    Arrived,
    DropCause,
    Dropout,
    Heading,
    Heartbeat,
    Join,
    Kind,
    Motion,
    Operator,
    OperatorCommand,
    Position,
    Report,
    Want,
    format_report,
    parse_report,
    raw_to_reading,
    reading_to_raw,
)
from .state import MemberStatus, MissionState, StatusKind

__all__ = [
    "NO_READING",
    "OPERATOR_SENDER",
    "PACKET_SIZE",
    "READING_SCALE",
    "Arrived",
    "CannotReport",
    "DropCause",
    "Dropout",
    "Event",
    "FaultConfig",
    "Heading",
    "Heartbeat",
    "Join",
    "KeyLoadError",
    "Kind",
    "MemberStatus",
    "MissionState",
    "Motion",
    "NodeConfig",
    "Operator",
    "OperatorCommand",
    "OperatorOrdered",
    "Packet",
    "PacketError",
    "PacketRejected",
    "PeerSilent",
    "Position",
    "PositionHeard",
    "Reason",
    "ReplayGuard",
    "Report",
    "ReportApplied",
    "ReservationLost",
    "SequenceSource",
    "SilenceRefuted",
    "StatusKind",
    "SwarmNode",
    "Want",
    "decode",
    "encode",
    "flight_key",
    "format_flight_id",
    "format_report",
    "generate_key_file",
    "load_key",
    "new_flight_id",
    "parse_flight_id",
    "parse_report",
    "plan_delivery",
    "raw_to_reading",
    "reading_to_raw",
]
