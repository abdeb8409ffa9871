"""What a simulated vehicle is asked to be: its autopilot personality and physical settings.

The physical settings (cruise speed, climb rate, ...) are personality-neutral, in SI units;
``None`` means "the autopilot's stock default". Each personality maps them onto its own
parameter names and units (PX4 ``MPC_XY_CRUISE`` m/s, ArduCopter 4.7 ``WP_SPD`` m/s, ...), and
``extra_params`` are set last, by that personality's own names, so they win.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from sitl.battery import BatteryConfig

AUTOPILOTS = ("px4", "ardupilot")
BATTERY_MODELS = ("physics", "px4-sih")
PX4_COMMAND_INT_FRAMES = ("any", "global-int")
PX4_UNUSED_PARAMS = ("deny", "accept")
# ArduCopter parameter naming: "4.7" the SI names of ArduCopter 4.7 (RTL_ALT_M, WP_SPD, ...);
# "4.7-dev-2025-05" the names a 4.7.0-dev build of May 2025 still has (RTL_ALT cm, WPNAV_SPEED
# cm/s, ...; before ArduPilot PRs #31970 and #32147), see sitl/ardupilot/params.py.
ARDUPILOT_PARAMS = ("4.7", "4.7-dev-2025-05")


@dataclass
class VehicleConfig:
    autopilot: str = "px4"
    cruise_speed: float | None = None  # m/s
    climb_rate: float | None = None  # m/s
    descent_rate: float | None = None  # m/s
    land_speed: float | None = None  # m/s, final descent
    accel: float | None = None  # m/s^2 horizontal
    takeoff_alt: float | None = None  # m above home (PX4 MIS_TAKEOFF_ALT; ArduPilot takes it per command)
    rtl_return_alt: float | None = None  # m above home
    disarm_after_land_s: float | None = None  # PX4 COM_DISARM_LAND (ArduCopter disarms at touchdown)
    battery_start_pct: float = 100.0
    drain_multiplier: float = 1.0
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    battery_model: str = "physics"  # PX4 only: "px4-sih" is PX4's SITL battery simulator
    # "any": PX4 releases and main since PR #26626 ignore COMMAND_INT's frame. "global-int":
    # PX4 main between PR #26408 and that revert (2026-02/03) accepted MAV_FRAME_GLOBAL_INT only.
    px4_command_int_frames: str = "any"
    # "deny": PX4 main since PR #27541 (2026-06; v1.18 betas) denies a command that sets a param
    # it does not use (not NaN or 0); "accept": PX4 before it (sitl/px4/command_params.py).
    px4_unused_params: str = "deny"
    ardupilot_params: str = "4.7"
    # mAh of the pack; None: the autopilot's stock value (ArduCopter's BATT_CAPACITY default 3300,
    # else BatteryConfig's 5000), unless ``battery.capacity_mah`` was changed
    capacity_mah: float | None = None
    gps_fix_s: float = 10.0  # ArduPilot: seconds from boot to a 3D GPS fix
    ekf_ready_s: float = 40.0  # ArduPilot: seconds from boot until EKF3 uses GPS (home set)
    extra_params: dict[str, float] = field(default_factory=dict)

    def to_params(self, names: dict[str, str]) -> dict[str, float]:
        """Map the physical settings that are set onto parameter names ({field: parameter});
        an autopilot's extras come after, and ``extra_params`` always last (they win)."""
        return {param: getattr(self, field) for field, param in names.items() if getattr(self, field) is not None}

    def battery_for(self, stock_capacity_mah: float) -> BatteryConfig:
        """The battery, its capacity resolved: ``capacity_mah``, else a ``battery.capacity_mah``
        set by hand, else the autopilot's stock capacity."""
        if self.capacity_mah is not None:
            return replace(self.battery, capacity_mah=self.capacity_mah)
        if self.battery.capacity_mah != BatteryConfig.capacity_mah:
            return self.battery
        return replace(self.battery, capacity_mah=stock_capacity_mah)

    def validate(self) -> None:
        if self.autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, got {self.autopilot!r}")
        if self.battery_model not in BATTERY_MODELS:
            raise ValueError(f"battery model must be one of {', '.join(BATTERY_MODELS)}, got {self.battery_model!r}")
        if self.battery_model == "px4-sih" and self.autopilot != "px4":
            raise ValueError("battery model px4-sih is PX4's simulator; use it with --autopilot px4")
        if self.px4_command_int_frames not in PX4_COMMAND_INT_FRAMES:
            raise ValueError(f"PX4 COMMAND_INT frames must be one of {', '.join(PX4_COMMAND_INT_FRAMES)}")
        if self.px4_unused_params not in PX4_UNUSED_PARAMS:
            raise ValueError(f"PX4 unused params must be one of {', '.join(PX4_UNUSED_PARAMS)}")
        if self.ardupilot_params not in ARDUPILOT_PARAMS:
            raise ValueError(f"ArduPilot params must be one of {', '.join(ARDUPILOT_PARAMS)}")
        if not 0.0 <= self.gps_fix_s <= self.ekf_ready_s:
            raise ValueError("GPS fix time must be >= 0 and no later than the EKF-ready time")
