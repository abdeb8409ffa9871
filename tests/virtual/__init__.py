"""In-memory fleet tests."""
