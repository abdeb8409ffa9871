"""Fault injection for datagrams: drop, duplicate or delay a fraction of them (pure, seeded).

The same `FaultConfig` drives the real UDP transport (`transport.py`) and the in-memory bus
used by tests and the loss sweep (`simulation.py`), so a lossy run on sockets and in memory
mean the same thing. Built from a CLI string::

    drop=0.3,dup=0.1,delay=0.05:0.2,seed=7

``drop=P``    each datagram is lost with probability P;
``dup=P``     a datagram that survives is delivered twice with probability P;
``delay=P:S`` each delivered copy is held back, with probability P, by a uniform 0..S seconds;
``seed=N``    seeds the RNG so a run can be repeated.
An empty string or ``none`` means no faults.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

# The longest delay a datagram may be held back (S of delay=P:S): far beyond any radio's
# latency and the swarm's silence timeout (5 s), short enough that a run still ends.
MAX_DELAY_S = 60.0


@dataclass(frozen=True)
class FaultConfig:
    drop: float = 0.0
    dup: float = 0.0
    delay: float = 0.0
    delay_max: float = 0.0
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("drop", "dup", "delay"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"fault {name}={value} is not a finite number (a probability in [0, 1])")
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"fault {name}={value} must be a probability in [0, 1]")
        if not math.isfinite(self.delay_max) or not 0.0 <= self.delay_max <= MAX_DELAY_S:
            raise ValueError(f"fault delay=P:SECONDS: SECONDS must be from 0 to {MAX_DELAY_S:g} (the longest "
                             f"hold-back), got {self.delay_max}; P is the probability, not the start of a range")

    @property
    def active(self) -> bool:
        return bool(self.drop or self.dup or (self.delay and self.delay_max))

    @classmethod
    def parse(cls, text: str) -> FaultConfig:
        """Parse ``drop=P,dup=P,delay=P:SECONDS,seed=N`` (any subset, any order)."""
        text = text.strip()
        if text.lower() in ("", "none", "off"):
            return cls()
        fields: dict[str, float | int] = {}
        for item in text.split(","):
            name, sep, value = item.strip().partition("=")
            name = name.strip().lower()
            if not sep or not value.strip():
                raise ValueError(f"fault {item.strip()!r} is not NAME=VALUE")
            if name in fields or (name == "delay" and "delay_max" in fields):
                raise ValueError(f"fault {name!r} given twice")
            if name in ("drop", "dup"):
                fields[name] = _number(name, value, float)
            elif name == "delay":
                fraction, colon, seconds = value.partition(":")
                if not colon:
                    raise ValueError(f"fault delay={value!r} must be P:SECONDS")
                fields["delay"] = _number(name, fraction, float)
                fields["delay_max"] = _number(name, seconds, float)
            elif name == "seed":
                fields["seed"] = _number(name, value, int)
            else:
                raise ValueError(f"unknown fault {name!r} (expected drop, dup, delay, seed)")
        return cls(**fields)  # type: ignore[arg-type]

    def __str__(self) -> str:
        parts = [f"drop={self.drop:g}", f"dup={self.dup:g}", f"delay={self.delay:g}:{self.delay_max:g}"]
        if self.seed is not None:
            parts.append(f"seed={self.seed}")
        return ",".join(parts)

    def rng(self) -> random.Random:
        return random.Random(self.seed)


def _number(name: str, text: str, cast: type[float] | type[int]) -> float | int:
    try:
        value = cast(text.strip())
    except ValueError:
        raise ValueError(f"fault {name}: {text.strip()[:40]!r} is not a number") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"fault {name}: {text.strip()!r} is not a finite number")
    return value


def plan_delivery(config: FaultConfig, rng: random.Random) -> list[float]:
    """Delays, in seconds, of the copies of one datagram to deliver ([] means dropped)."""
    if config.drop and rng.random() < config.drop:
        return []
    copies = 2 if config.dup and rng.random() < config.dup else 1
    delays = []
    for _ in range(copies):
        held = config.delay and config.delay_max and rng.random() < config.delay
        delays.append(rng.uniform(0.0, config.delay_max) if held else 0.0)
    return delays
