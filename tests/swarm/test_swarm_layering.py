"""Pure cores stay pure: only the transport module touches sockets or an event loop."""

from __future__ import annotations

from pathlib import Path

import swarmot.swarm

from ..import_graph import DECISION_IO_MODULES as IO_MODULES
from ..import_graph import imported_roots

PACKAGE = Path(swarmot.swarm.__file__).parent




def test_only_transport_does_io():
    for path in sorted(PACKAGE.glob("*.py")):
        io = imported_roots(path) & IO_MODULES
        if path.name == "transport.py":
            assert "socket" in io
        elif path.name == "virtual_radio.py":  # the radio's in-memory twin: timers, no sockets
            assert io == {"asyncio"}, io
        elif path.name == "flight.py":  # `new_flight_id` stamps a new id with the clock (once per flight,
            assert io == {"time"}, io     # called by shells); everything else there is passed the time
        else:
            assert not io, f"{path.name} imports {io}"


def test_package_uses_the_standard_library_only():
    """But for Ed25519 (`cryptography`: the standard library has no public-key signatures),
    and only where signatures are made and checked."""
    import sys

    for path in sorted(PACKAGE.glob("*.py")):
        allowed_third_party = {"cryptography"} if path.name == "signatures.py" else set()
        for root in imported_roots(path):
            allowed = root in sys.stdlib_module_names or root in allowed_third_party or root == "swarmot"
            assert allowed, (path.name, root)
