"""The S/P-HEV (power split, Prius-like) drive train: planetary set (15)-(23), two MGs, net (29).

Layout (paper, Fig. 2): engine on the carrier c, MG1 on the sun s, MG2 and the
drive train on the ring r. Kinematics (17)-(18): omega_s + Z omega_r =
(Z + 1) omega_c with Z = R_r / R_s; the ring turns at the drive-train speed
omega_d of (11). Lossless and inertia-free (19)-(21), the torques the engine,
MG1 and the ring side exert on the set obey (22)-(23): tau_r = Z tau_s,
tau_c = -(Z + 1) tau_s, so tau_s omega_s + tau_c omega_c + tau_r omega_r =
tau_s (omega_s + Z omega_r - (Z + 1) omega_c) = 0 by (17).

Table II (lost in the extraction), derived. Powers are + out of the set for
MG1 and the ring (MG + = generator), + into it for the engine: P_em1 =
-tau_s omega_s, P_r = -tau_r omega_r = P_split + P_em2 (16), P_m = tau_c omega_c.
Given omega_d > 0, the drive train's ring power P_split and (P_em1, P_em2):

    1. omega_r = omega_d                                    (11)
    2. P_r = P_split + P_em2                                (16)
    3. tau_c = (Z + 1) / Z * P_r / omega_r                  (22)-(23), tau_r = -P_r / omega_r
    4. P_m = P_r + P_em1 = P_split + P_em1 + P_em2          (15), (19)
    5. omega_c = P_m / tau_c = Z omega_r (P_r + P_em1) / ((Z + 1) P_r)
    6. omega_s = (Z + 1) omega_c - Z omega_r                (17)

and back, from an engine point: P_em1 = tau_c omega_s / (Z + 1), P_em2 =
Z tau_c omega_r / (Z + 1) - P_split. At P_r = 0 the engine gives no torque and
step 5 leaves its speed free: the engine then idles at the least-fuel
feasible speed (`zero_torque_speed`). Step 3 needs omega_d != 0 (the paper
notes Table II holds only then); omega_d = 0 implies S = 0 in the law.

Drive-train power at the ring: P_split = P_d when propelling. Braking with the
engine on, the front-axle share r_b P_d reaches the ring and the friction
brakes take the rest; when MG2 takes less than that share the engine cannot
absorb it (its least torque is 0: no fuel cut-off in the 2-D map), so the
engine idles (tau_c = 0) and the brakes take the surplus: P_split = -P_em2.
With the engine off (MO, R; (54)-(60), (69)-(70)) tau_c = 0, so MG1 carries
no torque (P_em1 = 0) and spins at -Z omega_d, within its speed limit; MG2
alone delivers P_d, or recovers a share up to r_b of braking.

Constraints (64)-(67): engine speed in [idle, top] (the idle speed of the
`engine` section is the engine-on minimum), torque in [0, full load(omega_c)],
MG1 speed |omega_s| and MG2 speed omega_r within their limits, both MG power
limits (8), and the battery (29): P_e1 + P_e2 = P_b + P_L, P_b in its bounds.

The inner minimisation (66): with S = 1 the battery fixes P_s, and phi(P_s) is
the least fuel over the engine points that give it. Along one engine speed
everything is piecewise linear in tau_c: P_em1, P_em2 linear, the MGs (7) kink
at P_em = 0, the battery (24) at P_b = 0, the bilinear map at its torque nodes.
So each speed gives an exact polyline in the (P_s, fuel) plane through those
breakpoints (and where P_b crosses its bounds). Speeds are taken on a grid of
`speed_step_radps` (plus the map's speed nodes, the tick's speed limits and
the mechanical point omega_s = 0);
phi is the lower convex hull of all polyline vertices, cut to the part right
of its least-fuel point (points to its left burn more and store less, so no
lambda >= 0 wants them). The law (51)-(53) is then exact for this convex PWL
phi: its candidates are the hull vertices, which are physical points, so the
realised fuel equals phi there. Between vertices (DP landings, window bounds)
the command realises the best polyline point at that P_s, whose fuel is >= phi;
docs/topologies.md states the measured gaps.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.engine_map import EngineMap
from hev_em.model.motor_generator import MotorGenerator
from hev_em.model.params import ConfigError, VehicleParams
from hev_em.model.topology import BOUND_TOL_W, Actuators, PowerFlow

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Engine-speed grid of the inner minimisation (rad/s); torque is exact along each speed.
DEFAULT_SPEED_STEP_RADPS = 5.0

#: |P_r| below this (W) is zero engine torque: its speed is then the idle choice.
ZERO_RING_W = 1e-7

#: Slack on speeds (rad/s) and torques (N m) before a command counts as outside.
SPEED_TOL_RADPS = 1e-6
TORQUE_TOL_NM = 1e-6

#: Hull breakpoints closer than this (W) are one: no ill-conditioned slopes.
MERGE_W = 1e-6

#: Engine-on contexts kept (the law, the plant and the DP revisit the last few ticks).
CONTEXT_CACHE = 64


@dataclass(frozen=True, slots=True)
class GearState:
    """Speeds and the torques the engine, MG1 and the ring side exert on the set (Fig. 2)."""

    omega_c_radps: float
    tau_c_nm: float
    omega_s_radps: float
    tau_s_nm: float
    omega_r_radps: float
    tau_r_nm: float
    p_split_w: float  # drive-train power at the ring (+ = drawn by the wheels)


@dataclass(frozen=True, slots=True)
class IdleBand:
    """Braking, engine on at zero torque: MG2 takes any share up to r_b P_d (P_split = -P_em2)."""

    p_s_lo_w: float
    p_s_hi_w: float
    omega_c_radps: float
    fuel_gps: float


@dataclass(frozen=True)
class SplitContext:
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


def engine_point_from_powers(
    z: float, omega_r_radps: float, p_split_w: float, p_em1_w: float, p_em2_w: float
) -> tuple[float, float]:
    """Table II (module doc, steps 2-5): (omega_c, tau_c) of MG set-points, omega_r != 0.

    Returns omega_c = nan when P_r = 0 (zero torque: the speed is not fixed by powers).
    """
    p_r = p_split_w + p_em2_w
    if abs(p_r) <= ZERO_RING_W:
        return math.nan, 0.0
    tau_c = (z + 1.0) / z * p_r / omega_r_radps
    return (p_r + p_em1_w) / tau_c, tau_c


def powers_from_engine_point(
    z: float, omega_r_radps: float, p_split_w: float, omega_c_radps: float, tau_c_nm: float
) -> tuple[float, float]:
    """Table II backwards: (P_em1, P_em2) that hold the engine at (omega_c, tau_c)."""
    omega_s = (z + 1.0) * omega_c_radps - z * omega_r_radps  # (17)
    p_em1 = tau_c_nm * omega_s / (z + 1.0)
    p_em2 = z * tau_c_nm * omega_r_radps / (z + 1.0) - p_split_w
    return p_em1, p_em2


def _elec(mg: MotorGenerator, p_em_w: FloatArray) -> FloatArray:
    """Vectorised inverse of (7)."""
    return np.minimum(p_em_w / mg.eta_mm, mg.eta_gm * p_em_w)


def _internal(bat: Battery, p_b_w: FloatArray) -> FloatArray:
    """Vectorised inverse of (24)."""
    return np.minimum(p_b_w / bat.eta_minus, bat.eta_plus * p_b_w)


def _lower_hull(x: FloatArray, y: FloatArray) -> list[int]:
    """Indices of the lower convex hull of points sorted by increasing x and y.

    A point less than MERGE_W to the right of the last one kept is dropped (it burns
    more for a rounding-error gain), so the breakpoints increase strictly.
    """
    hull: list[int] = []
    for k in range(x.size):
        if hull and x[k] - x[hull[-1]] <= MERGE_W:
            continue
        while len(hull) >= 2:
            i, j = hull[-2], hull[-1]
            if (y[j] - y[i]) * (x[k] - x[i]) >= (y[k] - y[i]) * (x[j] - x[i]):
                hull.pop()  # j on or above the chord i -> k
            else:
                break
        hull.append(k)
    return hull


def convex_phi(p_s_w: FloatArray, fuel_gps: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Lower convex hull of points right of their least-fuel point (nondecreasing, convex).

    Only points no other point beats in both P_s (more) and fuel (less) can lie on
    that part of the hull, so the Pareto front is taken first (numpy), then the hull.
    """
    order = np.lexsort((fuel_gps, -p_s_w))  # P_s descending, fuel ascending
    p, f = p_s_w[order], fuel_gps[order]
    best_right = np.minimum.accumulate(f)
    keep = np.empty(p.size, dtype=np.bool_)
    keep[0] = True
    keep[1:] = f[1:] < best_right[:-1]
    p, f = p[keep][::-1], f[keep][::-1]
    idx = _lower_hull(p, f)
    return p[idx].copy(), f[idx].copy()


class PowerSplitHybrid:
    """S/P-HEV topology (module doc); the law, plant and DP call into it via the protocol."""

    def __init__(
        self,
        vehicle: VehicleParams,
        r_b: float | None = None,
        speed_step_radps: float = DEFAULT_SPEED_STEP_RADPS,
    ) -> None:
        if vehicle.engine_map is None or vehicle.mg2 is None or vehicle.planetary is None:
            raise ConfigError(
                f"{vehicle.name}: topology 'series_parallel' needs engine_map, mg2 and planetary"
            )
        if not speed_step_radps > 0.0:
            raise ValueError("speed_step_radps must be positive")
        self.vehicle = vehicle
        self.engine = EngineMap(vehicle.engine_map, vehicle.engine.idle_speed_radps)
        self.mg1 = MotorGenerator.from_params(vehicle.motor_generator)
        self.mg2 = MotorGenerator.from_params(vehicle.mg2)
        self.battery = Battery.from_params(vehicle.battery)
        self.z = vehicle.planetary.z_ratio
        self.r_b = vehicle.chassis.r_b if r_b is None else r_b
        self.speed_step_radps = speed_step_radps
        w1 = vehicle.motor_generator.speed_max_radps
        w2 = vehicle.mg2.speed_max_radps
        self.omega_mg1_max_radps = math.inf if w1 is None else w1
        self.omega_mg2_max_radps = math.inf if w2 is None else w2
        lo, hi = self.engine.speed_range_radps
        nodes = self.engine.speed_radps
        grid = np.arange(lo, hi, speed_step_radps)
        self._speed_grid = np.unique(
            np.concatenate([grid, [hi], nodes[(nodes > lo) & (nodes < hi)]])
        )
        self._torque_nodes = self.engine.torque_nm
        p_b_lo, p_b_hi = self.battery.p_b_min_w, self.battery.p_b_max_w
        self._p_b_static = (p_b_lo, p_b_hi)
        self._cache: OrderedDict[tuple[float, float, float], SplitContext | None] = OrderedDict()

    # -- kinematics and the drive train ------------------------------------------------
    def p_split_w(self, d: Demand) -> float:
        """Ring power the drive train draws with the engine on and torque > 0 (module doc)."""
        return d.p_d_w if d.p_d_w >= 0.0 else self.r_b * d.p_d_w

    def engine_speed_range(self, omega_r_radps: float) -> tuple[float, float] | None:
        """Engine-on speeds (64) allowed by the engine and by MG1's speed limit via (17)."""
        lo, hi = self.engine.speed_range_radps
        z, w1 = self.z, self.omega_mg1_max_radps
        lo = max(lo, (z * omega_r_radps - w1) / (z + 1.0))
        hi = min(hi, (z * omega_r_radps + w1) / (z + 1.0))
        return (lo, hi) if lo <= hi else None

    def zero_torque_speed(self, omega_r_radps: float) -> float:
        """Least-fuel engine speed at zero torque: f(0, omega) is linear between map nodes."""
        rng = self.engine_speed_range(omega_r_radps)
        if rng is None:
            return self.engine.speed_range_radps[0]
        nodes = self.engine.speed_radps
        cand = np.concatenate([[rng[0], rng[1]], nodes[(nodes > rng[0]) & (nodes < rng[1])]])
        cand.sort()
        return float(cand[int(np.argmin(self.engine.fuel_rate_gps(0.0, cand)))])

    def gear_state(self, d: Demand, engine_on: bool, act: Actuators) -> GearState:
        """The planetary's speeds and torques under a command (Table II, module doc)."""
        z, w_r = self.z, d.omega_d_radps
        if not engine_on:
            return GearState(0.0, 0.0, -z * w_r, 0.0, w_r, 0.0, -act.p_em2_w)
        omega_c, tau_c, p_split = self._engine_point(d, act)
        tau_s = -tau_c / (z + 1.0)
        return GearState(
            omega_c, tau_c, (z + 1.0) * omega_c - z * w_r, tau_s, w_r, z * tau_s, p_split
        )

    def _engine_point(self, d: Demand, act: Actuators) -> tuple[float, float, float]:
        """(omega_c, tau_c, P_split) of an engine-on command: Table II with the braking rule."""
        if d.omega_d_radps <= 0.0:  # standstill, ring held: P_em1 = tau_c omega_c at idle (17)
            w = self.engine.speed_range_radps[0]
            return w, act.p_em1_w / w, 0.0
        p_split = self.p_split_w(d)
        if d.p_d_w < 0.0 and p_split + act.p_em2_w < 0.0:  # MG2 below the share: brakes
            p_split = -act.p_em2_w
        omega_c, tau_c = engine_point_from_powers(
            self.z, d.omega_d_radps, p_split, act.p_em1_w, act.p_em2_w
        )
        if math.isnan(omega_c):
            omega_c = self.zero_torque_speed(d.omega_d_radps)
        return omega_c, tau_c, p_split

    # -- the engine-on polylines and phi ------------------------------------------------
    def _rows(self, omega_r: float, rng: tuple[float, float]) -> FloatArray:
        """Engine speeds of the tick: the grid, the limits and the mechanical point
        omega_s = 0 (17), where MG1's loss (7) kinks and the optimum often sits."""
        g = self._speed_grid
        mech = self.z * omega_r / (self.z + 1.0)
        extra = [rng[0], rng[1]] + ([mech] if rng[0] < mech < rng[1] else [])
        return np.unique(np.concatenate([extra, g[(g > rng[0]) & (g < rng[1])]]))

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

        tau is confined to [0, full load] and to both MG power limits; the points
        where P_b crosses 0 or its bounds are added, so every bound holds on a
        segment whose two ends are ok.
        """
        z = self.z
        w = rows[:, None]
        k1 = ((z + 1.0) * w - z * omega_r) / (z + 1.0)  # P_em1 = k1 tau
        k2 = z * omega_r / (z + 1.0)  # P_em2 = k2 tau - P_split
        t_max = self.engine.torque_max_nm(w)
        with np.errstate(all="ignore"):
            a = np.where(k1 != 0.0, self.mg1.p_em_min_w / k1, -np.inf)
            b = np.where(k1 != 0.0, self.mg1.p_em_max_w / k1, np.inf)
        t1_lo, t1_hi = np.minimum(a, b), np.maximum(a, b)
        t2_lo = (self.mg2.p_em_min_w + p_split_w) / k2
        t2_hi = (self.mg2.p_em_max_w + p_split_w) / k2
        t_lo = np.maximum(np.maximum(0.0, t1_lo), t2_lo)
        t_hi = np.minimum(np.minimum(t_max, t1_hi), t2_hi)
        row_ok = t_lo <= t_hi
        t_hi = np.where(row_ok, t_hi, t_lo)
        n = rows.size
        extra = np.hstack([np.zeros((n, 1)), t_max, np.full((n, 1), p_split_w / k2), t_lo, t_hi])
        cand = np.hstack([np.broadcast_to(self._torque_nodes, (n, self._torque_nodes.size)), extra])
        tau = np.sort(np.clip(cand, t_lo, t_hi), axis=1)

        def p_b(t: FloatArray) -> FloatArray:
            e1 = _elec(self.mg1, k1 * t)
            e2 = _elec(self.mg2, k2 * t - p_split_w)
            return e1 + e2 - p_l_w  # (29)

        pb = p_b(tau)
        b0, b1 = pb[:, :-1], pb[:, 1:]
        t0, t1 = tau[:, :-1], tau[:, 1:]
        cross = []
        for level in (p_b_lo_w, 0.0, p_b_hi_w):
            hit = (b0 - level) * (b1 - level) < 0.0
            with np.errstate(all="ignore"):
                s = np.where(hit, (level - b0) / (b1 - b0), 0.0)
            cross.append(t0 + s * (t1 - t0))
        tau = np.sort(np.hstack([tau, *cross]), axis=1)
        pb = p_b(tau)
        fuel = self.engine.fuel_rate_gps(tau, w)
        p_s = _internal(self.battery, pb)
        ok = row_ok & (pb >= p_b_lo_w - BOUND_TOL_W) & (pb <= p_b_hi_w + BOUND_TOL_W)
        return tau, p_s, fuel, ok

    def _idle_band(self, d: Demand, p_b_lo_w: float, p_b_hi_w: float) -> IdleBand | None:
        """Braking with the engine at zero torque: MG2 recovers 0 .. min(r_b |P_d|, limit)."""
        if d.p_d_w >= 0.0:
            return None
        hi2 = min(-self.r_b * d.p_d_w, self.mg2.p_em_max_w)
        mg2 = self.mg2
        lo_b = max(-d.p_l_w, p_b_lo_w)
        hi_b = min(mg2.elec_from_mech(hi2) - d.p_l_w, p_b_hi_w)
        if lo_b > hi_b:
            return None
        w = self.zero_torque_speed(d.omega_d_radps)
        fuel = float(self.engine.fuel_rate_gps(0.0, w))
        bat = self.battery
        return IdleBand(bat.internal_from_terminal(lo_b), bat.internal_from_terminal(hi_b), w, fuel)

    def _build_context(self, d: Demand) -> SplitContext | None:
        w_r = d.omega_d_radps
        if w_r <= 0.0 or w_r > self.omega_mg2_max_radps:
            return None  # standstill: S = 0 (paper, V.B); beyond MG2's speed: no drive at all
        rng = self.engine_speed_range(w_r)
        if rng is None:
            return None
        p_split = self.p_split_w(d)
        rows = self._rows(w_r, rng)
        p_b_lo, p_b_hi = self._p_b_static
        tau, p_s, fuel, ok = self.polylines(w_r, p_split, d.p_l_w, rows, p_b_lo, p_b_hi)
        idle = self._idle_band(d, p_b_lo, p_b_hi)
        pts_p, pts_f = p_s[ok], fuel[ok]
        if idle is not None:
            pts_p = np.concatenate([pts_p, [idle.p_s_hi_w]])
            pts_f = np.concatenate([pts_f, [idle.fuel_gps]])
        hull_p: FloatArray | None = None
        hull_f: FloatArray | None = None
        if pts_p.size:
            hull_p, hull_f = convex_phi(pts_p, pts_f)
            if idle is not None and idle.fuel_gps <= hull_f[0] and idle.p_s_lo_w < hull_p[0]:
                # The idle band is the least fuel: phi is flat down to its low end.
                hull_p = np.concatenate([[idle.p_s_lo_w], hull_p])
                hull_f = np.concatenate([[hull_f[0]], hull_f])
        return SplitContext(p_split, w_r, rows, tau, p_s, fuel, ok, idle, hull_p, hull_f)

    def engine_on_context(self, d: Demand) -> SplitContext | None:
        """The tick's polylines and phi (cached: the law, plant and DP ask several times)."""
        key = (d.omega_d_radps, d.p_d_w, d.p_l_w)
        cache = self._cache
        if key in cache:
            cache.move_to_end(key)
            return cache[key]
        ctx = self._build_context(d)
        cache[key] = ctx
        if len(cache) > CONTEXT_CACHE:
            cache.popitem(last=False)
        return ctx

    def envelope_point(
        self, ctx: SplitContext, p_s_w: float
    ) -> tuple[float, float, float, bool] | None:
        """(omega_c, tau_c, fuel, idle) of the least-fuel polyline point at P_s, or None.

        `idle` marks the braking idle band (tau_c = 0, MG2 takes a partial share).
        """
        band = ctx.idle
        tol = BOUND_TOL_W
        if band is not None and band.p_s_lo_w - tol <= p_s_w <= band.p_s_hi_w + tol:
            return band.omega_c_radps, 0.0, band.fuel_gps, True
        p0, p1 = ctx.p_s_w[:, :-1], ctx.p_s_w[:, 1:]
        seg = ctx.ok[:, :-1] & ctx.ok[:, 1:]
        inside = seg & (np.minimum(p0, p1) <= p_s_w + tol) & (np.maximum(p0, p1) >= p_s_w - tol)
        if not np.any(inside):
            return None
        f0, f1 = ctx.fuel_gps[:, :-1], ctx.fuel_gps[:, 1:]
        dp = p1 - p0
        flat = np.abs(dp) <= tol
        with np.errstate(all="ignore"):
            s = np.where(flat, np.where(f1 < f0, 1.0, 0.0), (p_s_w - p0) / dp)
        s = np.clip(s, 0.0, 1.0)
        f = np.where(inside, f0 + s * (f1 - f0), np.inf)
        i, j = np.unravel_index(int(np.argmin(f)), f.shape)
        t0, t1 = ctx.tau_nm[i, j], ctx.tau_nm[i, j + 1]
        tau = float(t0 + s[i, j] * (t1 - t0))
        return float(ctx.rows_radps[i]), tau, float(f[i, j]), False

    def envelope_fuel_gps(self, d: Demand, p_s_w: float) -> float:
        """Least fuel of a physical engine point at P_s on the speed grid (>= phi); inf if none."""
        ctx = self.engine_on_context(d)
        pt = None if ctx is None else self.envelope_point(ctx, p_s_w)
        return math.inf if pt is None else pt[2]

    # -- bounds --------------------------------------------------------------------
    def p_b_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float]:
        """Battery terminal bounds (40) with the SOE window of this step."""
        lo, hi = self.battery.p_s_limits_w(e_s_j, d.dt_s)
        bat = self.battery
        return bat.terminal_from_internal(lo), bat.terminal_from_internal(hi)

    def engine_off_p_em2_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        """MG2 interval with the engine off (54)-(58); None when MO is infeasible."""
        w_r = d.omega_d_radps
        if self.z * w_r > self.omega_mg1_max_radps + SPEED_TOL_RADPS:
            return None  # MG1 would overspeed at omega_s = -Z omega_d (17)
        if w_r > self.omega_mg2_max_radps + SPEED_TOL_RADPS:
            return None
        if d.p_d_w >= 0.0:
            lo = hi = -d.p_d_w
        else:
            lo, hi = 0.0, -self.r_b * d.p_d_w
        lo, hi = max(lo, self.mg2.p_em_min_w), min(hi, self.mg2.p_em_max_w)
        b_lo, b_hi = self.p_b_limits_w(d, e_s_j)
        lo = max(lo, self.mg2.mech_from_elec(b_lo + d.p_l_w))
        hi = min(hi, self.mg2.mech_from_elec(b_hi + d.p_l_w))
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, max(lo, hi)

    # -- physics of a command ----------------------------------------------------------
    def _flow(
        self,
        d: Demand,
        engine_on: bool,
        omega_c: float,
        tau_c: float,
        p_em1_w: float,
        p_em2_w: float,
    ) -> PowerFlow:
        p_e = self.mg1.elec_from_mech(p_em1_w) + self.mg2.elec_from_mech(p_em2_w)
        p_b = p_e - d.p_l_w  # (29)
        p_s = self.battery.internal_from_terminal(p_b)
        if engine_on:
            p_m = tau_c * omega_c
            fuel = float(self.engine.fuel_rate_gps(max(tau_c, 0.0), omega_c))
        else:
            p_m, fuel, omega_c = 0.0, 0.0, 0.0
        p_em = p_em1_w + p_em2_w
        p_brake = p_m - d.p_d_w - p_em  # = P_split - P_d by (15)-(16)
        return PowerFlow(
            engine_on, omega_c, p_m, p_em, p_e, p_b, p_s, p_brake, 0.0, fuel, p_em1_w, p_em2_w
        )

    def flow_of(self, d: Demand, engine_on: bool, act: Actuators) -> PowerFlow:
        if not engine_on:
            return self._flow(d, False, 0.0, 0.0, act.p_em1_w, act.p_em2_w)
        omega_c, tau_c, _ = self._engine_point(d, act)
        return self._flow(d, True, omega_c, tau_c, act.p_em1_w, act.p_em2_w)

    def _on_violation(
        self, d: Demand, omega_c: float, tau_c: float, act: Actuators, p_b_lo: float, p_b_hi: float
    ) -> str:
        """'' if an engine-on point meets (64)-(67), else what it breaks."""
        rng = self.engine_speed_range(d.omega_d_radps)
        if rng is None:
            return "no engine speed within MG1's limit"
        if not (math.isfinite(omega_c) and math.isfinite(tau_c)):
            return "engine point not finite"
        if not rng[0] - SPEED_TOL_RADPS <= omega_c <= rng[1] + SPEED_TOL_RADPS:
            return f"engine speed {omega_c:.2f} rad/s outside [{rng[0]:.2f}, {rng[1]:.2f}]"
        t_max = float(self.engine.torque_max_nm(omega_c))
        if not -TORQUE_TOL_NM <= tau_c <= t_max + TORQUE_TOL_NM:
            return f"engine torque {tau_c:.3f} N m outside [0, {t_max:.3f}]"
        if tau_c == 0.0 and abs(act.p_em1_w) > BOUND_TOL_W:
            return f"P_em1 {act.p_em1_w:.1f} W with no torque on the set (P_r = 0)"
        for name, mg, p in (("MG1", self.mg1, act.p_em1_w), ("MG2", self.mg2, act.p_em2_w)):
            if not mg.p_em_min_w - BOUND_TOL_W <= p <= mg.p_em_max_w + BOUND_TOL_W:
                return f"{name} {p:.1f} W outside [{mg.p_em_min_w:.1f}, {mg.p_em_max_w:.1f}]"
        p_b = self.mg1.elec_from_mech(act.p_em1_w) + self.mg2.elec_from_mech(act.p_em2_w)
        p_b -= d.p_l_w
        if not p_b_lo - BOUND_TOL_W <= p_b <= p_b_hi + BOUND_TOL_W:
            return f"P_b {p_b:.1f} W outside [{p_b_lo:.1f}, {p_b_hi:.1f}]"
        return ""

    def _project_on(
        self, d: Demand, omega_c: float, tau_c: float, p_em2_w: float, p_b_lo: float, p_b_hi: float
    ) -> Actuators | None:
        """The feasible engine-on command nearest a bad one: its speed clamped, then the
        torque at that speed nearest its own (or the braking idle band), all bounds held."""
        w_r = d.omega_d_radps
        rng = self.engine_speed_range(w_r)
        if rng is None:
            return None
        band = self._idle_band(d, p_b_lo, p_b_hi)

        def in_band() -> Actuators | None:
            """Braking at zero torque: MG2's share clamped into the band."""
            if band is None:
                return None
            bat, mg2 = self.battery, self.mg2
            lo2 = mg2.mech_from_elec(bat.terminal_from_internal(band.p_s_lo_w) + d.p_l_w)
            hi2 = mg2.mech_from_elec(bat.terminal_from_internal(band.p_s_hi_w) + d.p_l_w)
            p = min(max(p_em2_w, lo2), hi2)
            return Actuators(p, 0.0, p)

        if band is not None and tau_c <= 0.0:  # a partial MG2 share: stay in the band
            return in_band()
        w = min(max(omega_c if math.isfinite(omega_c) else rng[0], rng[0]), rng[1])
        p_split = self.p_split_w(d)
        tau, _, _, ok = self.polylines(w_r, p_split, d.p_l_w, np.array([w]), p_b_lo, p_b_hi)
        t, okr = tau[0], ok[0]
        if not np.any(okr):
            return in_band()  # braking: no torque fits at this speed, the band may
        seg = okr[:-1] & okr[1:]
        target = tau_c if math.isfinite(tau_c) else 0.0
        cands = [float(x) for x in t[okr]]
        cands += [
            min(max(target, float(a)), float(b))
            for a, b in zip(t[:-1][seg], t[1:][seg], strict=True)
        ]
        best = min(cands, key=lambda x: abs(x - target))
        p_em1, p_em2 = powers_from_engine_point(self.z, w_r, p_split, w, best)
        return Actuators(p_em1 + p_em2, p_em1, p_em2)

    def _apply_standstill(
        self, d: Demand, act: Actuators, p_b_lo: float, p_b_hi: float
    ) -> tuple[PowerFlow, bool, str] | None:
        """Engine on at standstill (Sim1, the fallback; the law never asks: S = 0 there).

        The ring is held, so MG2 gives nothing and MG1 takes the engine's whole power
        at the idle speed, P_em1 = tau_c omega_c by (17); only that speed is modelled.
        """
        w = self.engine.speed_range_radps[0]
        mg1 = self.mg1
        lo = max(0.0, mg1.p_em_min_w, mg1.mech_from_elec(p_b_lo + d.p_l_w))
        hi = min(mg1.p_em_max_w, float(self.engine.torque_max_nm(w)) * w)
        hi = min(hi, mg1.mech_from_elec(p_b_hi + d.p_l_w))
        if lo > hi + BOUND_TOL_W:
            return None
        hi = max(lo, hi)
        p_em1 = min(max(act.p_em1_w, lo), hi)
        reasons = []
        if act.p_em1_w < lo - BOUND_TOL_W or act.p_em1_w > hi + BOUND_TOL_W:
            reasons.append(f"P_em1 {act.p_em1_w:.1f} W outside [{lo:.1f}, {hi:.1f}] at standstill")
        if abs(act.p_em2_w) > BOUND_TOL_W:
            reasons.append(f"P_em2 {act.p_em2_w:.1f} W at standstill: 0")
        flow = self._flow(d, True, w, p_em1 / w, p_em1, 0.0)
        return flow, bool(reasons), "; ".join(reasons)

    def apply(
        self, d: Demand, e_s_j: float, engine_on: bool, act: Actuators
    ) -> tuple[PowerFlow, bool, str] | None:
        p_b_lo, p_b_hi = self.p_b_limits_w(d, e_s_j)
        if not engine_on:
            interval = self.engine_off_p_em2_w(d, e_s_j)
            if interval is None:
                return None
            lo, hi = interval
            p_em2 = min(max(act.p_em2_w, lo), hi)
            reasons = []
            if act.p_em2_w < lo - BOUND_TOL_W or act.p_em2_w > hi + BOUND_TOL_W:
                reasons.append(f"P_em2 {act.p_em2_w:.1f} W outside [{lo:.1f}, {hi:.1f}]")
            if abs(act.p_em1_w) > BOUND_TOL_W:
                reasons.append(f"P_em1 {act.p_em1_w:.1f} W with the engine off (69): 0")
            return self._flow(d, False, 0.0, 0.0, 0.0, p_em2), bool(reasons), "; ".join(reasons)
        if d.omega_d_radps <= 0.0:
            return self._apply_standstill(d, act, p_b_lo, p_b_hi)
        if self.engine_on_context(d) is None:
            return None  # no engine speed within the limits at all
        omega_c, tau_c, _ = self._engine_point(d, act)
        why = self._on_violation(d, omega_c, tau_c, act, p_b_lo, p_b_hi)
        if not why:
            rng = self.engine_speed_range(d.omega_d_radps)
            assert rng is not None
            w = min(max(omega_c, rng[0]), rng[1])  # rounding only
            t = min(max(tau_c, 0.0), float(self.engine.torque_max_nm(w)))
            p_em1 = act.p_em1_w if t > 0.0 else 0.0  # no torque, no MG1 power
            return self._flow(d, True, w, t, p_em1, act.p_em2_w), False, ""
        fixed = self._project_on(d, omega_c, tau_c, act.p_em2_w, p_b_lo, p_b_hi)
        if fixed is None:
            return None
        omega_c, tau_c, _ = self._engine_point(d, fixed)
        if self._on_violation(d, omega_c, tau_c, fixed, p_b_lo, p_b_hi):
            return None
        return self._flow(d, True, omega_c, tau_c, fixed.p_em1_w, fixed.p_em2_w), True, why

    # -- the Topology protocol (hev_em.model.topology) ------------------------------
    def engine_on_limits_w(
        self, d: Demand, e_s_j: float, ctx: SplitContext | None
    ) -> tuple[float, float] | None:
        if ctx is None or ctx.hull_p_s_w is None:
            return None
        lo_s, hi_s = self.battery.p_s_limits_w(e_s_j, d.dt_s)
        lo = max(lo_s, float(ctx.hull_p_s_w[0]))
        hi = min(hi_s, float(ctx.hull_p_s_w[-1]))
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, max(lo, hi)

    def engine_on_kinks_w(self, d: Demand, ctx: SplitContext | None) -> tuple[float, ...]:
        if ctx is None or ctx.hull_p_s_w is None:
            return ()
        return tuple(float(p) for p in ctx.hull_p_s_w[1:-1])

    def engine_on_fuel_gps(self, d: Demand, p_s_w: float, ctx: SplitContext | None) -> float:
        if ctx is None or ctx.hull_p_s_w is None or ctx.hull_fuel_gps is None:
            return math.inf
        return float(np.interp(p_s_w, ctx.hull_p_s_w, ctx.hull_fuel_gps))

    def zero_fuel_limit_w(self, d: Demand, ctx: SplitContext | None) -> float:
        if ctx is None or ctx.hull_p_s_w is None or ctx.hull_fuel_gps is None:
            return -math.inf
        zero = ctx.hull_fuel_gps <= 0.0
        return float(ctx.hull_p_s_w[zero].max()) if np.any(zero) else -math.inf

    def engine_off_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        em = self.engine_off_p_em2_w(d, e_s_j)
        if em is None:
            return None
        bat, mg2 = self.battery, self.mg2
        s_lo = bat.internal_from_terminal(mg2.elec_from_mech(em[0]) - d.p_l_w)
        s_hi = (
            s_lo
            if em[1] == em[0]
            else bat.internal_from_terminal(mg2.elec_from_mech(em[1]) - d.p_l_w)
        )
        return s_lo, max(s_lo, s_hi)

    def actuators(self, d: Demand, engine_on: bool, p_s_w: float) -> Actuators:
        bat = self.battery
        if not engine_on:  # (69)-(70): MG1 idle, MG2 drives (its own point) or recovers
            if d.p_d_w >= 0.0:
                p_em2 = -d.p_d_w
            else:
                p_em2 = self.mg2.mech_from_elec(bat.terminal_from_internal(p_s_w) + d.p_l_w)
            return Actuators(p_em2, 0.0, p_em2)
        if d.omega_d_radps <= 0.0:  # standstill: engine at idle, MG1 takes P_b + P_L
            p_em1 = self.mg1.mech_from_elec(bat.terminal_from_internal(p_s_w) + d.p_l_w)
            return Actuators(p_em1, p_em1, 0.0)
        ctx = self.engine_on_context(d)
        pt = None if ctx is None else self.envelope_point(ctx, p_s_w)
        if ctx is not None and pt is None:  # outside the physical range: nearest end
            p_ok = ctx.p_s_w[ctx.ok]
            if ctx.idle is not None:
                p_ok = np.concatenate([p_ok, [ctx.idle.p_s_lo_w, ctx.idle.p_s_hi_w]])
            if p_ok.size:
                pt = self.envelope_point(ctx, float(p_ok[int(np.argmin(np.abs(p_ok - p_s_w)))]))
        if ctx is None or pt is None:  # no engine-on point at all: idle, MG2 meets the ring
            p_em2 = min(max(-self.p_split_w(d), self.mg2.p_em_min_w), self.mg2.p_em_max_w)
            return Actuators(p_em2, 0.0, p_em2)
        omega_c, tau_c, _, idle = pt
        if idle:
            band = ctx.idle
            assert band is not None
            p = min(max(p_s_w, band.p_s_lo_w), band.p_s_hi_w)
            p_em2 = self.mg2.mech_from_elec(bat.terminal_from_internal(p) + d.p_l_w)
            return Actuators(p_em2, 0.0, p_em2)
        p_em1, p_em2 = powers_from_engine_point(
            self.z, d.omega_d_radps, ctx.p_split_w, omega_c, tau_c
        )
        return Actuators(p_em1 + p_em2, p_em1, p_em2)

    def safe_actuators(self, d: Demand, e_s_j: float) -> tuple[Actuators, bool]:
        """Engine on, P_b = 0 at the least-fuel point giving it; at standstill the engine
        idles with the ring held and MG1 feeds P_L (the only engine-on point there)."""
        if d.omega_d_radps <= 0.0:
            return self.actuators(d, True, 0.0), False
        ctx = self.engine_on_context(d)
        interval = self.engine_on_limits_w(d, e_s_j, ctx)
        if interval is None:
            return self.actuators(d, True, 0.0), True
        lo, hi = interval
        p = min(max(0.0, lo), hi)
        return self.actuators(d, True, p), not (lo <= 0.0 <= hi)
