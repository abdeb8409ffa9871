"""A Python MAVLink multicopter simulator that MAVSDK flies like a PX4 vehicle."""
