"""Shared fixtures and strategies for the swarm tests."""

from __future__ import annotations

from hypothesis import strategies as st

from swarmot.swarm import Arrived, Dropout, Heading, Heartbeat, Join
from swarmot.swarm.reports import DRONE_ID_MAX, INT32_MAX, INT32_MIN

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
MISSION = 42

drones = st.integers(0, DRONE_ID_MAX)
nonneg = st.integers(0, INT32_MAX)
int32 = st.integers(INT32_MIN, INT32_MAX)

arrived = st.builds(Arrived, drones, nonneg, int32)
heading = st.builds(Heading, drones, nonneg, nonneg)
dropout = st.builds(Dropout, drones, nonneg, nonneg)
join = st.builds(Join, drones, nonneg)
heartbeat = st.builds(Heartbeat, nonneg, int32, nonneg)
any_report = st.one_of(arrived, heading, dropout, join, heartbeat)
