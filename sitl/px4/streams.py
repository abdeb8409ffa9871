"""PX4's stream rates (pure): what it sends from boot, whether anyone asked or not.

Close to PX4's onboard-link rates, trimmed so that a hundred vehicles fit in one process;
clients change them with SET_MESSAGE_INTERVAL (:meth:`sitl.streams.StreamSchedule.set_interval`).
"""

from __future__ import annotations

from sitl import streams

# message id -> default interval in seconds (None: only on request)
INTERVALS: dict[int, float | None] = {
    streams.HEARTBEAT: 1.0,
    streams.SYS_STATUS: 0.5,
    streams.GPS_RAW_INT: 1.0,
    streams.ATTITUDE: 0.2,
    streams.LOCAL_POSITION_NED: None,
    streams.GLOBAL_POSITION_INT: 0.1,
    streams.VFR_HUD: None,
    streams.BATTERY_STATUS: 0.5,
    streams.HOME_POSITION: 1.0,
    streams.EXTENDED_SYS_STATE: 0.5,
    streams.AUTOPILOT_VERSION: None,
}

# The GCS link (``--gcs-port``): PX4's "normal" mode, the mode of the GCS link PX4 SITL starts
# (ROMFS/px4fmu_common/init.d-posix/px4-rc.mavlink: ``mavlink start -x -u 18570+i -r 4000000 -f``,
# no ``-m``, so MAVLINK_MODE_NORMAL, remote port the default 14550), at the rates
# ``Mavlink::configure_streams_to_default`` gives that mode (src/modules/mavlink/mavlink_main.cpp)
# for the messages this simulator builds; HEARTBEAT is 1 Hz on every link. px4-rc.mavlink then
# raises a few streams to 50 Hz on the SITL GCS link (``mavlink stream -r 50 -s
# GLOBAL_POSITION_INT``, ATTITUDE, LOCAL_POSITION_NED...): left out here, so that a GCS watching
# fifty vehicles costs the simulator a tenth of what their companions' links cost.
GCS_INTERVALS: dict[int, float | None] = {
    streams.HEARTBEAT: 1.0,
    streams.SYS_STATUS: 1.0,
    streams.GPS_RAW_INT: 1.0,
    streams.ATTITUDE: 1 / 15,
    streams.LOCAL_POSITION_NED: 1.0,
    streams.GLOBAL_POSITION_INT: 0.2,
    streams.VFR_HUD: 0.25,
    streams.BATTERY_STATUS: 2.0,
    streams.HOME_POSITION: 2.0,
    streams.EXTENDED_SYS_STATE: 1.0,
    streams.NAMED_VALUE_FLOAT: 1.0,
    streams.AUTOPILOT_VERSION: None,
}

# Every message PX4 has a stream for: ``streams_list`` in src/modules/mavlink/mavlink_messages.cpp
# (PX4-Autopilot main 02e73e3b6f, 2026-03-02; the id of each stream class from its
# streams/<NAME>.hpp ``get_id_static``). ``get_stream_name`` finds only these, so
# SET_MESSAGE_INTERVAL and REQUEST_MESSAGE know these ids and no others (COLLISION's stream
# has no header in that tree, so it is compiled out).
PX4_STREAM_IDS: frozenset[int] = frozenset({
    0, 1, 2, 4, 8, 24, 25, 26, 29, 30, 31, 32, 33, 36, 49, 62, 65, 69, 74, 76, 83, 85, 87, 93, 105, 106, 111, 112,
    115, 116, 124, 129, 132, 137, 141, 143, 147, 148, 149, 192, 225, 230, 231, 233, 235, 241, 242, 245, 246, 250,
    251, 253, 254, 261, 263, 264, 265, 280, 281, 283, 284, 285, 286, 290, 291, 296, 300, 330, 331, 339, 350, 360,
    361, 371, 372, 375, 380, 395, 397, 435, 436, 441, 10001, 10002, 12900, 12901, 12904, 12918, 12920,
})
