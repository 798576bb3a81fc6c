"""The S/P-HEV engine-on fuel phi(P_s) of one tick: the inner minimisation (66)-(67).

With S = 1 the battery fixes P_s, and phi(P_s) is the least fuel over the
engine points that give it. Along one engine speed everything is piecewise
linear in tau_c: P_em1, P_em2 linear (Table II, power_split_kinematics), the
MGs (7) kink at P_em = 0, the battery (24) at P_b = 0, the bilinear map (62) at
its torque nodes. So each speed gives an exact polyline in the (P_s, fuel)
plane through those breakpoints (and where P_b crosses its bounds). Speeds
are taken on a grid of `speed_step_radps` (plus the map's speed nodes, the
tick's speed limits and the mechanical point omega_s = 0); phi is the lower
convex hull of all polyline vertices, cut to the part right of its least-fuel
point (points to its left burn more and store less, so no lambda >= 0 wants
them). The law (51)-(53) is then exact for this convex PWL phi: its
candidates are the hull vertices, which are physical points, so the realised
fuel equals phi there. Between vertices (DP landings, window bounds) the
command realises the best polyline point at that P_s, whose fuel is >= phi;
docs/topologies.md states the measured gaps.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from hev_em.model.battery import Battery
from hev_em.model.motor_generator import MotorGenerator
from hev_em.model.power_split_kinematics import SplitKinematics
from hev_em.model.power_split_polylines import best_point, hull_of, polylines, tick_rows
from hev_em.model.topology import BOUND_TOL_W

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Engine-speed grid of the inner minimisation (rad/s); torque is exact along each speed.
DEFAULT_SPEED_STEP_RADPS = 5.0

#: Hull breakpoints closer than this (W) are one: no ill-conditioned slopes.
MERGE_W = 1e-6


@dataclass(frozen=True, slots=True)
class IdleBand:
    """Braking, engine on at zero torque: MG2 takes any share up to r_b P_d (P_split = -P_em2)."""

    p_s_lo_w: float
    p_s_hi_w: float
    omega_c_radps: float
    fuel_gps: float


@dataclass(frozen=True)
class SplitEnvelope:
    """Per-tick engine-on data: the polylines per speed, their convex hull phi, the idle band."""

    p_split_w: float
    omega_r_radps: float
    rows_radps: FloatArray  # engine speed of each polyline
    tau_nm: FloatArray  # [row, point], ascending along a row
    p_s_w: FloatArray
    fuel_gps: FloatArray
    ok: BoolArray  # the point meets every bound
    idle: IdleBand | None
    hull_p_s_w: FloatArray | None  # phi's breakpoints (None: S = 1 infeasible)
    hull_fuel_gps: FloatArray | None

    @cached_property
    def hull_lists(self) -> tuple[list[float], list[float]]:
        """phi's breakpoints and fuel as lists (the law reads them per candidate)."""
        if self.hull_p_s_w is None or self.hull_fuel_gps is None:
            return [], []
        return self.hull_p_s_w.tolist(), self.hull_fuel_gps.tolist()

    def point(self, p_s_w: float) -> tuple[float, float, float, bool] | None:
        """(omega_c, tau_c, fuel, idle) of the least-fuel polyline point at P_s, or None.

        `idle` marks the braking idle band (tau_c = 0, MG2 takes a partial share).
        """
        band = self.idle
        tol = BOUND_TOL_W
        if band is not None and band.p_s_lo_w - tol <= p_s_w <= band.p_s_hi_w + tol:
            return band.omega_c_radps, 0.0, band.fuel_gps, True
        row, tau, fuel = best_point(self.tau_nm, self.p_s_w, self.fuel_gps, self.ok, p_s_w, tol)
        if row < 0:
            return None
        return float(self.rows_radps[row]), tau, fuel, False


def _consts(mg: MotorGenerator) -> tuple[float, float, float, float]:
    """An MG's (7)-(8) constants as the compiled polylines take them."""
    return (float(mg.p_em_min_w), float(mg.p_em_max_w), float(mg.eta_mm), float(mg.eta_gm))


class SplitEnvelopes:
    """Builds the tick's polylines and phi (module doc) for one drive train."""

    def __init__(
        self,
        kin: SplitKinematics,
        mg1: MotorGenerator,
        mg2: MotorGenerator,
        battery: Battery,
        speed_step_radps: float = DEFAULT_SPEED_STEP_RADPS,
    ) -> None:
        if not speed_step_radps > 0.0:
            raise ValueError("speed_step_radps must be positive")
        self.kin = kin
        self.engine = kin.engine
        self.mg1, self.mg2, self.battery = mg1, mg2, battery
        self.speed_step_radps = speed_step_radps
        lo, hi = self.engine.speed_range_radps
        nodes = self.engine.speed_radps
        grid = np.arange(lo, hi, speed_step_radps)
        self._speed_grid = np.unique(
            np.concatenate([grid, [hi], nodes[(nodes > lo) & (nodes < hi)]])
        )
        self._mg1 = _consts(mg1)
        self._mg2 = _consts(mg2)
        self._bat = (float(battery.eta_minus), float(battery.eta_plus))

    def _rows(self, omega_r: float, rng: tuple[float, float]) -> FloatArray:
        """Engine speeds of the tick: the grid, the limits and the mechanical point
        omega_s = 0 (17), where MG1's loss (7) kinks and the optimum often sits."""
        z = self.kin.z
        return tick_rows(self._speed_grid, rng[0], rng[1], z * omega_r / (z + 1.0))

    def polylines(
        self,
        omega_r: float,
        p_split_w: float,
        p_l_w: float,
        rows: FloatArray,
        p_b_lo_w: float,
        p_b_hi_w: float,
    ) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """(tau, P_s, fuel, ok) per engine speed at all breakpoints in tau (module doc).

        tau is confined to [0, full load] and to both MG power limits (64)-(67); the
        points where P_b crosses 0 or its bounds are added, so every bound holds on a
        segment whose two ends are ok. Compiled: power_split_polylines.polylines.
        """
        e = self.engine
        return polylines(
            np.ascontiguousarray(rows, dtype=np.float64),
            float(omega_r),
            float(p_split_w),
            float(p_l_w),
            float(p_b_lo_w),
            float(p_b_hi_w),
            self.kin.z,
            self._mg1,
            self._mg2,
            self._bat,
            e.speed_radps,
            e.torque_nm,
            e.fuel_table_gps,
            e.torque_max_table_nm,
            BOUND_TOL_W,
        )

    def idle_band(
        self, omega_r: float, p_d_w: float, p_l_w: float, p_b_lo_w: float, p_b_hi_w: float
    ) -> IdleBand | None:
        """Braking with the engine at zero torque: MG2 recovers 0 .. min(r_b |P_d|, limit)."""
        if p_d_w >= 0.0:
            return None
        mg2 = self.mg2
        hi2 = min(-self.kin.r_b * p_d_w, mg2.p_em_max_w)
        lo_b = max(-p_l_w, p_b_lo_w)
        hi_b = min(mg2.elec_from_mech(hi2) - p_l_w, p_b_hi_w)
        if lo_b > hi_b:
            return None
        w, fuel = self.kin.zero_torque_point(omega_r)
        bat = self.battery
        return IdleBand(bat.internal_from_terminal(lo_b), bat.internal_from_terminal(hi_b), w, fuel)

    def build(self, omega_r: float, p_d_w: float, p_l_w: float) -> SplitEnvelope | None:
        """The tick's polylines and phi; None at standstill (S = 0, paper V.B), beyond
        MG2's speed or without an engine speed within MG1's limit."""
        kin = self.kin
        if omega_r <= 0.0 or omega_r > kin.omega_mg2_max_radps:
            return None
        rng = kin.engine_speed_range(omega_r)
        if rng is None:
            return None
        p_split = kin.p_split_w(p_d_w)
        rows = self._rows(omega_r, rng)
        p_b_lo, p_b_hi = self.battery.p_b_min_w, self.battery.p_b_max_w
        tau, p_s, fuel, ok = self.polylines(omega_r, p_split, p_l_w, rows, p_b_lo, p_b_hi)
        idle = self.idle_band(omega_r, p_d_w, p_l_w, p_b_lo, p_b_hi)
        hull_p, hull_f = hull_of(
            p_s,
            fuel,
            ok,
            0.0 if idle is None else idle.p_s_hi_w,
            0.0 if idle is None else idle.fuel_gps,
            idle is not None,
            MERGE_W,
        )
        if not hull_p.size:
            return SplitEnvelope(p_split, omega_r, rows, tau, p_s, fuel, ok, idle, None, None)
        if idle is not None and idle.fuel_gps <= hull_f[0] and idle.p_s_lo_w < hull_p[0]:
            # The idle band is the least fuel: phi is flat down to its low end.
            hull_p = np.concatenate([[idle.p_s_lo_w], hull_p])
            hull_f = np.concatenate([[hull_f[0]], hull_f])
        return SplitEnvelope(p_split, omega_r, rows, tau, p_s, fuel, ok, idle, hull_p, hull_f)
