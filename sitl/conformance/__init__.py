"""Conformance: the simulator's answers checked against answers recorded from real PX4 and ArduCopter SITL.

``scripts`` (what is sent in each phase) and ``normalize`` (what of an answer counts) are pure;
``runner`` drives a MAVLink link through the scripts; ``record`` writes a fixture from a real
autopilot, ``replay`` runs the same scripts against swarmot-sitl and lists the differences,
minus the few in ``exceptions``. ``python3 -m sitl.conformance record|replay``.
"""
