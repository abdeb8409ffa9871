"""Runner tests; helpers: runner_support (missions, environment, leftover processes), fake_companion (a script)."""
