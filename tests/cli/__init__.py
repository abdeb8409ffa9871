"""CLI robustness tests; helpers: hostile_inputs (malformed invocations)."""
