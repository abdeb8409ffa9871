"""The model shared between the thread that feeds it (the runner's flight loop) and the thread
that serves it (the page's event loop): one lock, held only while the model is read or fed,
never while JSON is encoded or a socket written (so a slow viewer never delays the flight).

A run flies one strategy after another, each with its own model: `replace` swaps it, and a
viewer's cursor into the previous one is not honoured (its next snapshot is a full one)."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from swarmot.live.model import Cursor, LiveModel


class SharedModel:
    def __init__(self, model: LiveModel) -> None:
        self.model = model
        self.generation = 0
        self.lock = threading.Lock()

    def replace(self, model: LiveModel) -> None:
        with self.lock:
            self.model = model
            self.generation += 1

    @contextmanager
    def feeding(self) -> Iterator[LiveModel]:
        """`with shared.feeding() as model: model.on_...`: the lock for a batch of inputs."""
        with self.lock:
            yield self.model

    def snapshot(self, t: float, cursor: Cursor | None = None) -> dict[str, Any]:
        with self.lock:
            if cursor is not None and cursor.get("generation") != self.generation:
                cursor = None
            snap = self.model.snapshot(t, cursor)
            snap["cursor"]["generation"] = self.generation
            return snap


__all__ = ["SharedModel"]
