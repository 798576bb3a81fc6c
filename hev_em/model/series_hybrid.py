"""The S-HEV drive train: e-line engine (2)-(4), generator (9), traction motor (7), net (27).

The engine drives only the generator, so it runs on its e-line at whatever
power P_m = P_gm the generator takes; the traction motor alone meets the
drive train through a fixed reduction (11):

* driving (P_d >= 0): traction P_em2 = -P_d (+ = generating), bounded by the
  motor (8); a demand beyond it is clamped and flagged, the shortfall shows
  as a negative p_brake_w so the energy book still closes;
* braking: the traction motor may recover any share up to r_b of P_d (front
  axle), the friction brakes take the rest;
* generator (9): P_g = eta_gm * P_gm with 0 <= P_gm <= min(P_g,max / eta_gm,
  e-line full-load power); it cannot motor the engine, so S = 1 means P_m >= 0;
  at P_m = 0 the engine idles at the e-line's low end (idle speed, zero torque);
* power net (27): P_e + P_g = P_b + P_L, battery (24).

Decision through P_s (topology.py): with the engine on, Q = P_b + P_L =
terminal(P_s) + P_L is convex and increasing in P_s (24); the generator gives
P_g = max(0, Q - P_e2,max) (braking: regenerate first, the engine adds only
the rest), and the fuel is the convex PWL e-line fit of P_gm = P_g / eta_gm.
A convex nondecreasing map of a convex map is convex, so phi(P_s) is convex
and piecewise linear with kinks at P_s = 0, at P_g = 0 and at each fit
breakpoint. The fuel the plant books is that same fit (the model the law and
the DP optimise); ConvexFuelFit states its distance from the true e-line.

Actuators: p_em1_w = generator P_gm (+ = generating), p_em2_w = traction
motor (+ = generating), p_em_w = their sum, so that P_m = P_d + p_em +
p_brake holds as for the P-HEV.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from functools import lru_cache

import numpy as np

from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.engine_map import DEFAULT_FIT_TOL_GPS, ConvexFuelFit, ELine, EngineMap, convex_fit
from hev_em.model.motor_generator import MotorGenerator
from hev_em.model.params import ConfigError, EngineMapParams, VehicleParams
from hev_em.model.topology import (
    BOUND_TOL_W,
    Actuators,
    PowerFlow,
    battery_excess_w,
    shortfall_of,
)

#: Traction electric power the motor may take or give in one step: (lo, hi, demand beyond it).
Traction = tuple[float, float, bool]


@lru_cache(maxsize=16)
def _eline_and_fit(
    map_json: str, idle_speed_radps: float, tol_gps: float
) -> tuple[EngineMap, ELine, ConvexFuelFit]:
    """The e-line is a fixed property of the map: compute it once per map, not per model."""
    engine = EngineMap(EngineMapParams.model_validate_json(map_json), idle_speed_radps)
    eline = engine.eline()
    return engine, eline, convex_fit(eline, tol_gps)


class SeriesHybrid:
    """S-HEV topology (module doc); the law, plant and DP call into it via the protocol."""

    def __init__(
        self,
        vehicle: VehicleParams,
        r_b: float | None = None,
        fit_tol_gps: float = DEFAULT_FIT_TOL_GPS,
    ) -> None:
        if vehicle.engine_map is None or vehicle.generator is None:
            raise ConfigError(f"{vehicle.name}: topology 'series' needs engine_map and generator")
        self.vehicle = vehicle
        self.engine_map, self.eline, self.fit = _eline_and_fit(
            vehicle.engine_map.model_dump_json(), vehicle.engine.idle_speed_radps, fit_tol_gps
        )
        self.motor = MotorGenerator.from_params(vehicle.motor_generator)  # traction
        self.generator = MotorGenerator.from_params(vehicle.generator)
        self.battery = Battery.from_params(vehicle.battery)
        self.r_b = vehicle.chassis.r_b if r_b is None else r_b
        #: Generator mechanical limit: its electric limit or the engine's e-line full load.
        self.p_gm_max_w = min(self.generator.p_em_max_w, self.fit.p_max_w)
        self._fit_p = [float(x) for x in self.fit.p_m_w]
        self._fit_f = [float(x) for x in self.fit.fuel_gps]
        self._fit_s = [float(x) for x in self.fit.slopes_gpj]
        self._fit_last = len(self._fit_s) - 1
        #: Engine-on fuel at P_m = 0 (idle on the e-line).
        self.idle_fuel_gps = self._fit_f[0]
        #: Generator electric power at each fit breakpoint inside the generator range.
        self.kink_p_g_w = tuple(
            self.generator.elec_from_mech(p) for p in self._fit_p if 0.0 < p < self.p_gm_max_w
        )
        #: The generator's electric limit P_g at P_gm,max (9).
        self.p_g_max_w = self.generator.elec_from_mech(self.p_gm_max_w)
        #: The e-line's samples as floats, for speed_at.
        self._eline_p = [float(x) for x in self.eline.p_m_w]
        self._eline_w = [float(x) for x in self.eline.omega_radps]
        self._tick: SeriesEngineOn | None = None  # the last tick's, see tick()
        #: (eta_minus, eta_plus) of the battery (24), (eta_mm, eta_gm) of the generator (7).
        self.etas = (
            self.battery.eta_minus, self.battery.eta_plus, self.generator.eta_mm,
            self.generator.eta_gm,
        )  # fmt: skip

    # -- components --------------------------------------------------------------------
    def fuel_rate_gps(self, p_m_w: float) -> float:
        """Engine-on fuel (4) at P_m on the convex e-line fit; P_m < 0 is not reachable."""
        fit_p, top = self._fit_p, self._fit_p[-1]
        p = 0.0 if p_m_w < 0.0 else p_m_w  # min(max(P_m, 0), top), as the builtins pick
        p = top if top < p else p
        i = bisect_right(fit_p, p) - 1
        i = self._fit_last if self._fit_last < i else i  # min(i, last segment)
        return self._fit_f[i] + self._fit_s[i] * (p - fit_p[i])

    def speed_at(self, p_m_w: float) -> float:
        """The e-line speed at P_m: ELine.speed_at (the nearest sample), on float lists."""
        p, last = self._eline_p, len(self._eline_p) - 1
        # np.searchsorted (side 'left', NaN after every number), clipped to the last sample
        k = last if p_m_w != p_m_w else bisect_left(p, p_m_w)
        k = last if k > last else k
        if k > 0 and abs(p[k - 1] - p_m_w) < abs(p[k] - p_m_w):
            k -= 1
        return self._eline_w[k]

    def tick(self, d: Demand) -> SeriesEngineOn:
        """What this demand fixes for the tick (traction interval, the P_s ends before the
        battery's bounds), built once: the law, the plant and shortfall_w of one tick ask
        about the same Demand (a frozen record), so the last one is kept."""
        t = self._tick
        if t is None or t.demand is not d:
            t = self._tick = SeriesEngineOn(self, d)
        return t

    def traction(self, d: Demand) -> Traction:
        """Traction motor electric power P_e2 (+ = generating): the interval it may take.

        Driving: one point, P_em2 = -P_d within the motor limits (8); braking: any share
        up to r_b of P_d (the rest to the friction brakes).
        """
        m = self.motor
        if d.p_d_w >= 0.0:
            p_em2 = -d.p_d_w
            beyond = p_em2 < m.p_em_min_w - BOUND_TOL_W
            e = m.elec_from_mech(max(p_em2, m.p_em_min_w))
            return e, e, beyond
        regen = min(-self.r_b * d.p_d_w, m.p_em_max_w)
        return 0.0, m.elec_from_mech(regen), False

    def traction_mech_w(self, d: Demand) -> tuple[float, float]:
        """The traction motor's mechanical interval (P_em2), + = generating."""
        m = self.motor
        if d.p_d_w >= 0.0:
            p = max(-d.p_d_w, m.p_em_min_w)
            return p, p
        return 0.0, min(-self.r_b * d.p_d_w, m.p_em_max_w)

    def p_s_from_q(self, q_w: float, p_l_w: float) -> float:
        """P_s from the MGs' total electric power Q = P_e + P_g, via (27) and (24)."""
        return self.battery.internal_from_terminal(q_w - p_l_w)

    def q_from_p_s(self, p_s_w: float, p_l_w: float) -> float:
        """Inverse: Q = P_b + P_L with P_b from (24)."""
        return self.battery.terminal_from_internal(p_s_w) + p_l_w

    def clip_to_battery(
        self, d: Demand, e_s_j: float, lo: float, hi: float
    ) -> tuple[float, float] | None:
        """[lo, hi] within the battery's P_s bounds (40) and the SOE window; None if empty."""
        b_lo, b_hi = self.tick(d).battery_w(e_s_j)
        lo = b_lo if b_lo > lo else lo  # max(lo, b_lo)
        hi = b_hi if b_hi < hi else hi  # min(hi, b_hi)
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, (hi if hi > lo else lo)

    # -- physics of a set-point ------------------------------------------------------------
    def flow(self, d: Demand, engine_on: bool, p_gm_w: float, p_em2_w: float) -> PowerFlow:
        """The powers of generator P_gm and traction P_em2 set-points, (9), (7), (27), (24)."""
        p_e2 = self.motor.elec_from_mech(p_em2_w)
        p_g = self.generator.elec_from_mech(p_gm_w)  # eq. (9) for P_gm >= 0
        p_e = p_e2 + p_g
        p_b = p_e - d.p_l_w  # eq. (27)
        p_s = self.battery.internal_from_terminal(p_b)
        if engine_on:
            p_m, fuel = p_gm_w, self.fuel_rate_gps(p_gm_w)
            omega = self.speed_at(0.0 if p_gm_w < 0.0 else p_gm_w)  # max(P_gm, 0)
        else:
            p_m, fuel, omega = 0.0, 0.0, 0.0
        p_em = p_gm_w + p_em2_w
        p_brake = p_m - d.p_d_w - p_em  # = -P_d - P_em2: friction braking (< 0: unmet demand)
        return PowerFlow(
            engine_on, omega, p_m, p_em, p_e, p_b, p_s, p_brake, 0.0, fuel, p_gm_w, p_em2_w
        )

    def _split(self, d: Demand, engine_on: bool, p_s_w: float) -> tuple[float, float]:
        """(P_g, P_e2) realising P_s at least fuel: regenerate first, the generator the rest."""
        e_lo, e_hi, _ = self.tick(d).traction
        q = self.q_from_p_s(p_s_w, d.p_l_w)
        # Driving: the motor's own point, no round trip through the battery.
        p_e2 = e_lo if e_lo == e_hi else min(max(q, e_lo), e_hi)
        if not engine_on:
            return 0.0, p_e2
        p_g = q - p_e2
        p_g = 0.0 if p_g < 0.0 else p_g  # min(max(Q - P_e2, 0), P_g,max), as the builtins pick
        return (self.p_g_max_w if self.p_g_max_w < p_g else p_g), p_e2

    # -- the Topology protocol (hev_em.model.topology) ----------------------------------
    def engine_on_context(self, d: Demand) -> SeriesEngineOn:
        return self.tick(d)

    def engine_off_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        lo, hi = self.tick(d).off_p_s_w
        return self.clip_to_battery(d, e_s_j, lo, hi)

    def actuators(self, d: Demand, engine_on: bool, p_s_w: float) -> Actuators:
        p_g, p_e2 = self._split(d, engine_on, p_s_w)
        p_gm = self.generator.mech_from_elec(p_g)
        # Driving: exactly -P_d (or the motor's limit); braking: the regenerated share.
        if d.p_d_w >= 0.0:
            p_em2 = self.tick(d).traction_mech_w[0]
        else:
            p_em2 = self.motor.mech_from_elec(p_e2)
        return Actuators(p_gm + p_em2, p_gm, p_em2)

    def apply(
        self, d: Demand, e_s_j: float, engine_on: bool, act: Actuators
    ) -> tuple[PowerFlow, bool, str] | None:
        """Check each machine against its limits, then the battery; clamp onto them.

        p_em1_w (generator) and p_em2_w (traction) are the command; p_em_w is their sum
        and is not read. A battery bound is met by the least-fuel split of the nearest
        feasible P_s; None when no P_s is feasible for this S.
        """
        tick = self.tick(d)
        interval = tick.limits_w(e_s_j) if engine_on else self.engine_off_limits_w(d, e_s_j)
        if interval is None:
            return None
        reasons = []
        _, _, beyond = tick.traction
        if beyond:
            reasons.append(f"P_d {d.p_d_w:.1f} W beyond the traction motor")
        t_lo, t_hi = tick.traction_mech_w
        p_em2 = act.p_em2_w
        if p_em2 < t_lo - BOUND_TOL_W or p_em2 > t_hi + BOUND_TOL_W:
            reasons.append(f"traction {p_em2:.1f} W outside [{t_lo:.1f}, {t_hi:.1f}]")
        p_em2 = min(max(p_em2, t_lo), t_hi)
        g_hi = self.p_gm_max_w if engine_on else 0.0
        p_gm = act.p_em1_w
        if p_gm < -BOUND_TOL_W or p_gm > g_hi + BOUND_TOL_W:
            reasons.append(f"generator {p_gm:.1f} W outside [0.0, {g_hi:.1f}]")
        p_gm = min(max(p_gm, 0.0), g_hi)
        flow = self.flow(d, engine_on, p_gm, p_em2)
        lo, hi = interval
        if flow.p_s_w < lo - BOUND_TOL_W or flow.p_s_w > hi + BOUND_TOL_W:
            reasons.append(f"P_s {flow.p_s_w:.1f} W outside [{lo:.1f}, {hi:.1f}]")
            p_s = min(max(flow.p_s_w, lo), hi)
            a = self.actuators(d, engine_on, p_s)
            flow = self.flow(d, engine_on, a.p_em1_w, a.p_em2_w)
        return flow, bool(reasons), "; ".join(reasons)

    def flow_of(self, d: Demand, engine_on: bool, act: Actuators) -> PowerFlow:
        return self.flow(d, engine_on, act.p_em1_w, act.p_em2_w)

    def safe_actuators(self, d: Demand, e_s_j: float) -> tuple[Actuators, bool]:
        """Engine on, P_b = 0: the generator covers P_L and the traction motor (27).

        The e-line starts at P_m = 0 (idle), so P_b = 0 is reachable unless the traction
        motor and P_L need more than the generator gives; then the battery supplies the
        least discharge its limits allow. With no feasible P_s at all (demand beyond
        generator plus battery), the generator runs at its limit and the result is flagged.
        """
        tick = self.tick(d)
        interval = tick.limits_w(e_s_j)
        beyond = tick.traction[2]
        if interval is None:
            t = tick.traction_mech_w[0]
            return Actuators(self.p_gm_max_w + t, self.p_gm_max_w, t), True
        lo, hi = interval
        p_s = min(max(0.0, lo), hi)
        return self.actuators(d, True, p_s), beyond or not (lo <= 0.0 <= hi)

    def shortfall_w(self, d: Demand, flow: PowerFlow) -> float:
        # A traction clamp shows as p_brake_w < 0 (module doc); the fallback may also book
        # the generator beyond P_gm,max or the battery beyond (40).
        beyond = max(0.0, flow.p_m_w - self.p_gm_max_w) if flow.engine_on else 0.0
        unmet = max(0.0, -flow.p_brake_w) + beyond + battery_excess_w(self.battery, flow)
        return shortfall_of(d, unmet)


class SeriesEngineOn:
    """One tick of the S-HEV (EngineOnTick, and what the plant's calls share): the generator
    takes what Q = P_b + P_L asks beyond the traction motor's regeneration, the engine burns
    the e-line fit (4) of it. What the Demand alone fixes is computed once, here."""

    __slots__ = (
        "_m", "demand", "traction", "traction_mech_w", "_on_w", "off_p_s_w", "_kinks_w", "_bat",
    )  # fmt: skip

    def __init__(self, model: SeriesHybrid, d: Demand) -> None:
        self._m, self.demand = model, d
        self.traction = model.traction(d)
        self.traction_mech_w = model.traction_mech_w(d)
        e_lo, e_hi, _ = self.traction
        p_l = d.p_l_w
        lo = model.p_s_from_q(e_lo, p_l)  # generator idle, least regeneration
        hi = model.p_s_from_q(e_hi + model.p_g_max_w, p_l)  # full regeneration and generator
        self._on_w = (lo, hi)
        self.off_p_s_w = (lo, lo if e_hi == e_lo else model.p_s_from_q(e_hi, p_l))  # engine off
        self._kinks_w: tuple[float, ...] | None = None
        #: (E_s, battery_w(E_s)) of the last E_s asked (one attribute: one assignment).
        self._bat: tuple[float, tuple[float, float]] | None = None

    def battery_w(self, e_s_j: float) -> tuple[float, float]:
        """The battery's P_s bounds (40) and the SOE window at E_s (the law and the plant ask
        at the same E_s)."""
        kept = self._bat
        if kept is not None and kept[0] == e_s_j:
            return kept[1]
        out = self._m.battery.p_s_limits_w(e_s_j, self.demand.dt_s)
        self._bat = (e_s_j, out)
        return out

    def limits_w(self, e_s_j: float) -> tuple[float, float] | None:
        lo, hi = self._on_w
        return self._m.clip_to_battery(self.demand, e_s_j, lo, hi)

    def kinks_w(self) -> tuple[float, ...]:
        if self._kinks_w is None:
            m, p_l = self._m, self.demand.p_l_w
            e_hi = self.traction[1]
            eta_minus, eta_plus = m.etas[0], m.etas[1]
            kinks = [0.0, m.p_s_from_q(e_hi, p_l)]  # battery (24); generator starts, P_g = 0
            for p_g in m.kink_p_g_w:  # e-line fit: p_s_from_q(e_hi + P_g, P_L) written out
                p_b = e_hi + p_g - p_l
                a, b = p_b / eta_minus, eta_plus * p_b
                kinks.append(b if b < a else a)  # (24) inverted, min(a, b)
            self._kinks_w = tuple(kinks)
        return self._kinks_w

    def fuel_gps(self, p_s_w: float) -> float:
        # The law's most frequent call: q_from_p_s and the generator's mech_from_elec
        # written out, the same operations in the same order, (24), (27), (9), (7).
        m = self._m
        eta_minus, eta_plus, eta_mm, eta_gm = m.etas
        a, b = eta_minus * p_s_w, p_s_w / eta_plus
        p_g = (b if b > a else a) + self.demand.p_l_w - self.traction[1]
        p_g = p_g if p_g > 0.0 else 0.0  # max(0, P_g)
        a, b = eta_mm * p_g, p_g / eta_gm
        return m.fuel_rate_gps(b if b > a else a)

    def zero_fuel_limit_w(self) -> float:
        m = self._m
        if m.idle_fuel_gps > 0.0:  # a running engine always burns its idle fuel
            return -math.inf
        return m.p_s_from_q(self.traction[1], self.demand.p_l_w)


def fit_report(model: SeriesHybrid) -> dict[str, float]:
    """The e-line fit's size and error (docs/topologies.md)."""
    e, f = model.eline, model.fit
    mask = e.p_m_w <= model.p_gm_max_w
    diff = f.fuel_rate_array_gps(e.p_m_w) - e.fuel_gps
    return {
        "breakpoints": float(f.p_m_w.size),
        "max_below_gps": f.max_below_gps,
        "max_above_gps": f.max_above_gps,
        "max_abs_in_generator_range_gps": float(np.max(np.abs(diff[mask]))),
        "max_rel_in_generator_range": float(np.max(np.abs(diff[mask]) / e.fuel_gps[mask])),
    }
