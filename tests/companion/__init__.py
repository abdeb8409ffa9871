"""Companion tests; helpers: companion_harness (missions, processes, ports for real-time flights)."""
