"""The one free-port picker (`swarmot.ports`): free blocks, avoided ports, held ports, TCP."""

from __future__ import annotations

import random
import socket

import pytest

from swarmot.ports import NoFreePorts, free_block, free_port, pick_ports, port_free


def test_pick_ports_gives_free_blocks_and_avoids():
    base = pick_ports([1, 2, 3])
    assert all(port_free(base + k) for k in (1, 2, 3))
    other = pick_ports([0], avoid={base + 1, base + 2, base + 3})
    assert other not in {base + 1, base + 2, base + 3}
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    held.bind(("127.0.0.1", 0))
    try:
        assert not port_free(held.getsockname()[1])
    finally:
        held.close()
    with pytest.raises(NoFreePorts):
        pick_ports([0], low=30000, high=30001, avoid={30000}, rng=random.Random(1), attempts=3)


def test_tcp_blocks_with_a_stride():
    base = free_block(3, stride=10, kind=socket.SOCK_STREAM)
    assert all(port_free(base + 10 * k, socket.SOCK_STREAM) for k in range(3))
    held = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    held.bind(("127.0.0.1", 0))
    try:
        assert not port_free(held.getsockname()[1], socket.SOCK_STREAM)
    finally:
        held.close()
    assert 20000 <= free_port() < 60000
    assert not port_free(0) and not port_free(70000)
