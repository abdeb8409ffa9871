"""Network drill tests; helpers: drill_fakes (run data for the checker)."""
