"""Allocator tests (pure: no processes, no sockets)."""
