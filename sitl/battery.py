"""Battery models (pure): what the simulated pack reports as it is used.

:class:`Battery` (``--battery-model physics``, the default): a 4S LiPo; charge in mAh, draw a
small avionics load when disarmed, an idle load when armed on the ground, and in the air a
hover current that grows with the square of airspeed and with climb (so a mission's energy
depends on how far and how fast it flies, as on a real multicopter).

:class:`Px4SihBattery` (``--battery-model px4-sih``): PX4's own SITL battery simulator
(``src/modules/simulation/battery_simulator/BatterySimulator.cpp``): while armed the charge
falls linearly, full to empty in SIM_BAT_DRAIN seconds (default 60), never below
SIM_BAT_MIN_PCT (default 50 %), and it is reset to full whenever the vehicle is disarmed; it
has no current sensor (current -1). That is what a companion meets on PX4 SIH.

``drain_multiplier`` scales consumption in both, so tests can watch a battery run down.
"""

from __future__ import annotations

from dataclasses import dataclass

from sitl.params import ParamTable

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
    def with_percent(cls, percent: float, config: BatteryConfig | None = None) -> Battery:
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

    @property
    def measures_current(self) -> bool:
        return True

    def set_percent(self, percent: float) -> None:
        self.charge_mah = self.config.capacity_mah * max(0.0, min(100.0, percent)) / 100.0

    def recharge(self) -> None:
        """A fresh pack (battery swap)."""
        self.set_percent(100.0)
        self.consumed_mah = 0.0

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


class Px4SihBattery:
    """PX4's SITL battery: linear drain while armed, floor SIM_BAT_MIN_PCT, full again when disarmed.

    Reads SIM_BAT_DRAIN and SIM_BAT_MIN_PCT from the vehicle's parameter table on every step, as
    PX4 re-reads its parameters, so a PARAM_SET applies at once.
    """

    def __init__(self, params: ParamTable, config: BatteryConfig | None = None, percent: float = 100.0) -> None:
        self.params = params
        self.config = config or BatteryConfig()
        self.drain_multiplier = 1.0
        self._fraction = 1.0
        self.set_percent(percent)

    @property
    def fraction(self) -> float:
        return self._fraction

    @property
    def percent(self) -> float:
        return 100.0 * self._fraction

    @property
    def voltage_v(self) -> float:
        """PX4 interpolates the cell voltage linearly between empty and full by the percentage."""
        return CELLS * (CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * self._fraction)

    @property
    def empty(self) -> bool:
        return self._fraction <= 0.0

    @property
    def measures_current(self) -> bool:
        return False  # BatterySimulator publishes current -1: no current sensor in simulation

    current_a = 0.0
    consumed_mah = -1.0

    @property
    def charge_mah(self) -> float:
        return self.config.capacity_mah * self._fraction

    def set_percent(self, percent: float) -> None:
        self._fraction = max(0.0, min(100.0, percent)) / 100.0

    def recharge(self) -> None:
        self.set_percent(100.0)

    def step(self, dt: float, armed: bool, in_air: bool, horizontal_speed: float, climb_rate: float) -> None:
        if armed:
            self._fraction -= dt * self.drain_multiplier / self.params["SIM_BAT_DRAIN"]
        else:
            self._fraction = 1.0
        self._fraction = min(1.0, max(self._fraction, self.params["SIM_BAT_MIN_PCT"] / 100.0))
