"""Battery model (pure): charge in mAh, current from flight state, voltage from charge.

A 4S LiPo: draw is a small avionics load when disarmed, an idle load when armed on the
ground, and in the air a hover current that grows with the square of airspeed and with climb
(so a mission's energy depends on how far and how fast it flies, as on a real multicopter).
``drain_multiplier`` scales consumption so tests can watch a battery run down in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

CELLS = 4
CELL_FULL_V = 4.2
CELL_EMPTY_V = 3.5


@dataclass
class BatteryConfig:
    capacity_mah: float = 5000.0
    avionics_a: float = 0.3
    idle_a: float = 2.0
    hover_a: float = 14.0
    speed_coeff_a: float = 0.04  # extra amps per (m/s)^2 of horizontal speed
    climb_coeff_a: float = 2.0  # extra amps per m/s of climb


@dataclass
class Battery:
    config: BatteryConfig
    charge_mah: float
    drain_multiplier: float = 1.0
    current_a: float = 0.0
    consumed_mah: float = 0.0

    @classmethod
    def with_percent(cls, percent: float, config: BatteryConfig | None = None) -> "Battery":
        config = config or BatteryConfig()
        battery = cls(config=config, charge_mah=0.0)
        battery.set_percent(percent)
        return battery

    @property
    def fraction(self) -> float:
        return max(0.0, min(1.0, self.charge_mah / self.config.capacity_mah))

    @property
    def percent(self) -> float:
        return 100.0 * self.fraction

    @property
    def voltage_v(self) -> float:
        """Pack voltage: linear in charge between empty and full cell voltage, with sag."""
        cell = CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * self.fraction
        sag = 0.004 * self.current_a  # internal resistance ~ 4 mOhm per cell
        return CELLS * max(cell - sag, 3.0)

    @property
    def empty(self) -> bool:
        return self.charge_mah <= 0.0

    def set_percent(self, percent: float) -> None:
        self.charge_mah = self.config.capacity_mah * max(0.0, min(100.0, percent)) / 100.0

    def draw_a(self, armed: bool, in_air: bool, horizontal_speed: float, climb_rate: float) -> float:
        """Current for this flight state before the drain multiplier."""
        c = self.config
        if not armed:
            return c.avionics_a
        if not in_air:
            return c.idle_a
        return c.hover_a + c.speed_coeff_a * horizontal_speed**2 + c.climb_coeff_a * max(climb_rate, 0.0)

    def step(self, dt: float, armed: bool, in_air: bool, horizontal_speed: float, climb_rate: float) -> None:
        self.current_a = self.draw_a(armed, in_air, horizontal_speed, climb_rate)
        used = self.current_a * self.drain_multiplier * dt / 3.6  # A*s -> mAh
        self.consumed_mah += used
        self.charge_mah = max(0.0, self.charge_mah - used)
