"""How PX4's C++ turns a command's float params into integers, on the x86-64 SITL (pure).

A float -> integer conversion of NaN, an infinity or a value out of range is undefined in C++;
on x86-64 gcc emits ``cvttss2si``, which gives the "integer indefinite" value INT32_MIN
(0x80000000), and ``lroundf`` gives LONG_MIN. A conversion to a narrower type (uint8_t,
int8_t, uint16_t) goes through a 32-bit int and keeps the low bits, so NaN becomes 0 there.
That is why PX4 SITL answers some NaN params as if they were 0 (recorded from real SITL:
COMPONENT_ARM_DISARM param1 NaN is a disarm, REQUEST_MESSAGE NaN asks for HEARTBEAT).
"""

from __future__ import annotations

import math

INT32_MIN = -(2**31)


def c_int(value: float) -> int:
    """``(int)value``: truncation toward zero; INT32_MIN for NaN, infinities and overflow."""
    if not math.isfinite(value) or not -(2.0**31) < value < 2.0**31:
        return INT32_MIN
    return math.trunc(value)


def c_narrow(value: int, bits: int, signed: bool) -> int:
    """Keep the low ``bits`` of a 32-bit int, as a cast to a narrower C type does."""
    value &= (1 << bits) - 1
    if signed and value >= 1 << (bits - 1):
        value -= 1 << bits
    return value


def c_roundf(value: float) -> float:
    """``roundf``: halves away from zero (Python's round() rounds halves to even)."""
    if not math.isfinite(value):
        return value
    return math.copysign(math.floor(abs(value) + 0.5), value)


def uint8(value: float) -> int:
    """``(uint8_t)value`` (DO_SET_MODE's base mode and custom modes)."""
    return c_narrow(c_int(value), 8, signed=False)


def uint16_roundf(value: float) -> int:
    """``(uint16_t)roundf(value)`` (REQUEST_MESSAGE's message id)."""
    return c_narrow(c_int(c_roundf(value)), 16, signed=False)


def int8_lroundf(value: float) -> int:
    """``static_cast<int8_t>(lroundf(value))`` (COMPONENT_ARM_DISARM's arming action)."""
    if not math.isfinite(value) or abs(value) >= 2.0**63:
        return 0  # LONG_MIN: its low byte is 0
    return c_narrow(int(c_roundf(value)), 8, signed=True)


def int_plus_half(value: float) -> int:
    """``(int)(value + 0.5f)`` (SET_MESSAGE_INTERVAL's message id)."""
    return c_int(value + 0.5)
