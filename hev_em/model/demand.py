"""The drive-train request of each step, from a cycle and a vehicle.

Backward-facing model (paper, sec. II): the cycle prescribes the speed, so
the demand P_d of each step follows from eq. (10)-(13) alone. A step k runs
from sample k to k+1 with the mean speed and the constant acceleration of
that interval, so that sum(P_d * dt) is exactly the road-load work.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from hev_em.cycles import Cycle, CycleError, shift_schedule
from hev_em.model import gearbox, road_load
from hev_em.model.engine import FuelMap
from hev_em.model.params import VehicleParams

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Demand:
    """What the plant asks of the power split in one step (DriveDemand message)."""

    step: int
    t_s: float  # start of the step
    dt_s: float
    speed_mps: float  # mean over the step
    accel_mps2: float
    grade: float  # rise/run
    gear: int  # 0 = neutral, clutch open
    omega_d_radps: float  # drive-train speed at the clutch, eq. (12)
    tau_d_nm: float  # drive-train torque at the clutch, eq. (12)
    p_d_w: float  # P_d, eq. (13); + = propulsion
    p_l_w: float  # auxiliary load P_L
    omega_ice_radps: float  # ICE speed if it runs: max(idle, omega_d)
    clutch_slipping: bool  # closed but slipping: omega_d below idle at launch


@dataclass(frozen=True)
class DemandSeries:
    """The demand of a whole cycle as arrays (one entry per step)."""

    cycle_name: str
    t_s: FloatArray
    dt_s: FloatArray
    speed_mps: FloatArray
    accel_mps2: FloatArray
    grade: FloatArray
    gear: npt.NDArray[np.int64]
    omega_d_radps: FloatArray
    tau_d_nm: FloatArray
    p_d_w: FloatArray
    p_l_w: FloatArray
    omega_ice_radps: FloatArray
    clutch_slipping: npt.NDArray[np.bool_]
    distance_m: float

    @property
    def n_steps(self) -> int:
        return int(self.t_s.size)

    @cached_property
    def _float_rows(self) -> FloatArray:
        """The float fields of Demand, one row per step (at() reads a row at once)."""
        return np.column_stack(
            [self.t_s, self.dt_s, self.speed_mps, self.accel_mps2, self.grade]
            + [self.omega_d_radps, self.tau_d_nm, self.p_d_w, self.p_l_w, self.omega_ice_radps]
        )

    def at(self, k: int) -> Demand:
        """The demand of step k as plain floats (the hot loop works on these)."""
        t, dt, v, acc, grade, w_d, tau_d, p_d, p_l, w_ice = self._float_rows[k].tolist()
        gear, slip = int(self.gear[k]), bool(self.clutch_slipping[k])
        return Demand(k, t, dt, v, acc, grade, gear, w_d, tau_d, p_d, p_l, w_ice, slip)

    @cached_property
    def _steps(self) -> tuple[Demand, ...]:
        """Every step's Demand, built once: a Demand is frozen, so runs share them."""
        return tuple(self.at(k) for k in range(self.n_steps))

    def steps(self) -> list[Demand]:
        return list(self._steps)


def kickdown(
    vehicle: VehicleParams, gear: npt.NDArray[np.int64], v: FloatArray, p_d: FloatArray
) -> npt.NDArray[np.int64]:
    """Shift down where the rule's gear cannot deliver P_d (engine full load plus full MG
    assist, bounds (38)-(39)) and a lower gear can, below the engine's top speed."""
    tr, ch = vehicle.transmission, vehicle.chassis
    fuel_map = FuelMap(vehicle.engine)
    w_top = fuel_map.speed_range_radps[1]
    assist = vehicle.motor_generator.eta_mm * vehicle.motor_generator.p_e_max_w
    out = gear.copy()
    for k in np.flatnonzero((gear > 1) & (p_d > 0.0)):
        best = int(gear[k])
        for g in range(int(gear[k]), 0, -1):
            w = tr.final_drive / ch.wheel_radius_m * tr.gear_ratios[g - 1] * v[k]
            if w > w_top:
                break
            best = g
            if fuel_map.line_at(w).p_max_w + assist >= p_d[k]:
                break
        out[k] = best
    return out


def demand_series(vehicle: VehicleParams, cycle: Cycle) -> DemandSeries:
    """Evaluate eq. (10)-(13) over a cycle, with its gear schedule or the speed rule."""
    t = np.asarray(cycle.time_s, dtype=np.float64)
    v_samples = np.asarray(cycle.speed_mps, dtype=np.float64)
    dt = np.diff(t)
    v = 0.5 * (v_samples[:-1] + v_samples[1:])
    a = np.diff(v_samples) / dt
    grade = np.asarray(cycle.grade, dtype=np.float64)[:-1]
    ch, tr = vehicle.chassis, vehicle.transmission
    if len(tr.gear_ratios) == 1:  # one fixed reduction (11): no shifts, schedule or not
        gear = np.ones(v.size, dtype=np.int64)
    elif cycle.gear is not None:
        gear = np.asarray(cycle.gear, dtype=np.int64)[:-1].copy()
        above = np.flatnonzero(gear > len(tr.gear_ratios))
        if above.size:  # the cycle file cannot know the vehicle: checked here, not in gearbox
            k = int(above[0])
            raise CycleError(
                f"{cycle.name}: gear {int(gear[k])} at t = {float(cycle.time_s[k]):g} s, but "
                f"{vehicle.name} has {len(tr.gear_ratios)} gears"
            )
    else:
        up = tr.upshift_kmh or [15.0, 35.0, 50.0, 70.0][: len(tr.gear_ratios) - 1]
        down = [u - tr.downshift_gap_kmh for u in up]
        gear = shift_schedule(cycle.speed_mps, upshift_kmh=up, downshift_kmh=down)[:-1]
    force = road_load.tractive_force_n(ch, v, a, grade)
    p_wheel = road_load.drive_power_w(force, v)
    moving = v > 0.0
    if cycle.gear is None:
        gear = kickdown(vehicle, gear, v, gearbox.clutch_side_w(tr, p_wheel))
    # Propulsion in neutral is impossible: a schedule that says so means first gear.
    gear = np.where((gear == 0) & moving & (p_wheel > 0.0), 1, gear)
    gear = np.where(moving, gear, 0)
    ratio = gearbox.gear_ratio(tr, gear)
    omega_d = gearbox.drivetrain_speed_radps(tr, ch.wheel_radius_m, ratio, v)
    tau_d = gearbox.drivetrain_torque_nm(tr, ch.wheel_radius_m, ratio, force)
    # Through the gearbox (in gear) the clutch sees the wheel power with its losses (I5);
    # in neutral the wheels' power goes to the brakes alone.
    p_d = np.where(ratio > 0.0, gearbox.clutch_side_w(tr, p_wheel), p_wheel)
    idle = vehicle.engine.idle_speed_radps
    omega_ice = np.maximum(omega_d, idle)
    slipping = (gear > 0) & (omega_d < idle)
    return DemandSeries(
        cycle.name,
        t[:-1],
        dt,
        v,
        a,
        grade,
        gear,
        omega_d,
        tau_d,
        p_d,
        np.full(v.size, vehicle.p_aux_w),
        omega_ice,
        slipping,
        float(np.sum(v * dt)),
    )
