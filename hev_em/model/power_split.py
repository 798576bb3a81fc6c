"""The S/P-HEV (power split, Prius-like) drive train as a Topology: two MGs, net (29).

The parts: the planetary set and Table II (power_split_kinematics), the
engine-on fuel phi(P_s) of a tick, the inner minimisation (66)
(power_split_envelope), the constraints (64)-(67) and the nearest feasible
command (power_split_feasibility). This module puts them behind the protocol
of hev_em.model.topology and books the powers of a command. Engine off (MO, R;
(54)-(60), (69)-(70)): MG1 idle, MG2 alone delivers P_d or recovers a share up
to r_b of braking. docs/topologies.md derives Table II and states phi's gaps.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from functools import lru_cache

import numpy as np

from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.engine_map import EngineMap
from hev_em.model.interp import interp_segment
from hev_em.model.motor_generator import MotorGenerator
from hev_em.model.params import ConfigError, VehicleParams
from hev_em.model.power_split_envelope import (
    DEFAULT_SPEED_STEP_RADPS,
    SplitEnvelope,
    SplitEnvelopes,
)
from hev_em.model.power_split_feasibility import SplitFeasibility, clamp_into, nonzero
from hev_em.model.power_split_kinematics import GearState, SplitKinematics, powers_from_engine_point
from hev_em.model.topology import (
    BOUND_TOL_W,
    Actuators,
    PowerFlow,
    battery_excess_w,
    shortfall_of,
)

#: Envelopes kept (the law, the plant and the DP revisit the last few ticks).
CONTEXT_CACHE = 64


class SplitEngineOn:
    """phi(P_s) of one tick (EngineOnTick): the envelope's hull within the battery's
    P_s bounds and the SOE window; no fuel cut-off with the engine on."""

    __slots__ = ("envelope", "_battery", "_dt_s")

    def __init__(self, envelope: SplitEnvelope | None, battery: Battery, dt_s: float) -> None:
        self.envelope = envelope
        self._battery = battery
        self._dt_s = dt_s

    def limits_w(self, e_s_j: float) -> tuple[float, float] | None:
        env = self.envelope
        if env is None or env.hull_p_s_w is None:
            return None
        hull_p = env.hull_lists[0]
        lo_s, hi_s = self._battery.p_s_limits_w(e_s_j, self._dt_s)
        lo = max(lo_s, hull_p[0])
        hi = min(hi_s, hull_p[-1])
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, max(lo, hi)

    def kinks_w(self) -> tuple[float, ...]:
        env = self.envelope
        if env is None or env.hull_p_s_w is None:
            return ()
        return tuple(env.hull_lists[0][1:-1])

    def fuel_gps(self, p_s_w: float) -> float:
        env = self.envelope
        if env is None or env.hull_p_s_w is None:
            return math.inf
        return interp_list(p_s_w, *env.hull_lists)

    def zero_fuel_limit_w(self) -> float:
        env = self.envelope
        if env is None or env.hull_p_s_w is None:
            return -math.inf
        zero = [p for p, f in zip(*env.hull_lists, strict=True) if f <= 0.0]
        return max(zero) if zero else -math.inf


def interp_list(x: float, xp: list[float], fp: list[float]) -> float:
    """np.interp(x, xp, fp) for one x over short lists, by its formula (the same float)."""
    if x < xp[0]:
        return fp[0]
    if x > xp[-1]:
        return fp[-1]
    j = bisect_right(xp, x) - 1
    if j >= len(xp) - 1 or xp[j] == x:
        return fp[j]
    return interp_segment(x, xp[j], xp[j + 1], fp[j], fp[j + 1])


class PowerSplitHybrid:
    """S/P-HEV topology (module doc); the law, plant and DP call into it via the protocol."""

    def __init__(
        self,
        vehicle: VehicleParams,
        r_b: float | None = None,
        speed_step_radps: float = DEFAULT_SPEED_STEP_RADPS,
    ) -> None:
        em, mg2, gear = vehicle.engine_map, vehicle.mg2, vehicle.planetary
        if em is None or mg2 is None or gear is None:
            raise ConfigError(
                f"{vehicle.name}: topology 'series_parallel' needs engine_map, mg2 and planetary"
            )
        self.vehicle = vehicle
        self.engine = EngineMap(em, vehicle.engine.idle_speed_radps)
        self.mg1 = MotorGenerator.from_params(vehicle.motor_generator)
        self.mg2 = MotorGenerator.from_params(mg2)
        self.battery = Battery.from_params(vehicle.battery)
        self.z = gear.z_ratio
        self.r_b = vehicle.chassis.r_b if r_b is None else r_b
        w1, w2 = vehicle.motor_generator.speed_max_radps, mg2.speed_max_radps
        self.omega_mg1_max_radps = math.inf if w1 is None else w1
        self.omega_mg2_max_radps = math.inf if w2 is None else w2
        self.kinematics = SplitKinematics(
            self.engine, self.z, self.r_b, self.omega_mg1_max_radps, self.omega_mg2_max_radps
        )
        self.envelopes = SplitEnvelopes(
            self.kinematics, self.mg1, self.mg2, self.battery, speed_step_radps
        )
        self.speed_step_radps = speed_step_radps
        self.feasibility = SplitFeasibility(self.envelopes)
        self._envelope = lru_cache(maxsize=CONTEXT_CACHE)(self.envelopes.build)

    # -- the tick's engine-on fuel ------------------------------------------------------
    def envelope(self, d: Demand) -> SplitEnvelope | None:
        """The tick's polylines and phi (cached: the law, plant and DP ask several times)."""
        return self._envelope(d.omega_d_radps, d.p_d_w, d.p_l_w)

    def envelope_fuel_gps(self, d: Demand, p_s_w: float) -> float:
        """Least fuel of a physical engine point at P_s on the speed grid (>= phi); inf if none."""
        env = self.envelope(d)
        pt = None if env is None else env.point(p_s_w)
        return math.inf if pt is None else pt[2]

    def engine_speed_range(self, omega_r_radps: float) -> tuple[float, float] | None:
        """Engine-on speeds (64) within MG1's speed limit (power_split_kinematics)."""
        return self.kinematics.engine_speed_range(omega_r_radps)

    def gear_state(self, d: Demand, engine_on: bool, act: Actuators) -> GearState:
        """The planetary's speeds and torques under a command (Table II)."""
        return self.kinematics.gear_state(d, engine_on, act)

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

    def _apply_standstill(
        self, d: Demand, act: Actuators, p_b_lo: float, p_b_hi: float
    ) -> tuple[PowerFlow, bool, str] | None:
        """Engine on at standstill (Sim1, the fallback; the law never asks: S = 0 there).

        The ring is held, so MG2 gives nothing and MG1 takes the engine's whole power
        at the idle speed, P_em1 = tau_c omega_c by (17); only that speed is modelled.
        """
        interval = self.feasibility.standstill_p_em1_w(d, p_b_lo, p_b_hi)
        if interval is None:
            return None
        p_em1, why1 = clamp_into("P_em1", act.p_em1_w, *interval, " at standstill")
        why2 = nonzero("P_em2", act.p_em2_w, "at standstill")
        reasons = [r for r in (why1, why2) if r]
        w = self.engine.speed_range_radps[0]
        flow = self._flow(d, True, w, p_em1 / w, p_em1, 0.0)
        return flow, bool(reasons), "; ".join(reasons)

    # -- the Topology protocol (hev_em.model.topology) ------------------------------
    def engine_on_context(self, d: Demand) -> SplitEngineOn:
        return SplitEngineOn(self.envelope(d), self.battery, d.dt_s)

    def engine_off_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        em = self.feasibility.engine_off_p_em2_w(d, e_s_j)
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
        env = self.envelope(d)
        pt = None if env is None else env.point(p_s_w)
        if env is not None and pt is None:  # outside the physical range: nearest end
            p_ok = env.p_s_w[env.ok]
            if env.idle is not None:
                p_ok = np.concatenate([p_ok, [env.idle.p_s_lo_w, env.idle.p_s_hi_w]])
            if p_ok.size:
                pt = env.point(float(p_ok[int(np.argmin(np.abs(p_ok - p_s_w)))]))
        if env is None or pt is None:  # no engine-on point at all: idle, MG2 meets the ring
            p_split = self.kinematics.p_split_w(d.p_d_w)
            p_em2 = min(max(-p_split, self.mg2.p_em_min_w), self.mg2.p_em_max_w)
            return Actuators(p_em2, 0.0, p_em2)
        omega_c, tau_c, _, idle = pt
        if idle:
            band = env.idle
            assert band is not None
            p = min(max(p_s_w, band.p_s_lo_w), band.p_s_hi_w)
            p_em2 = self.mg2.mech_from_elec(bat.terminal_from_internal(p) + d.p_l_w)
            return Actuators(p_em2, 0.0, p_em2)
        p_em1, p_em2 = powers_from_engine_point(
            self.z, d.omega_d_radps, env.p_split_w, omega_c, tau_c
        )
        return Actuators(p_em1 + p_em2, p_em1, p_em2)

    def apply(
        self, d: Demand, e_s_j: float, engine_on: bool, act: Actuators
    ) -> tuple[PowerFlow, bool, str] | None:
        """Table II on (S, P_em1, P_em2), then (64)-(67) and the SOE window: within
        rounding as it is, else clamped onto the nearest feasible command (flagged);
        None if nothing is feasible."""
        feas = self.feasibility
        p_b_lo, p_b_hi = feas.p_b_limits_w(d, e_s_j)
        if not engine_on:
            interval = feas.engine_off_p_em2_w(d, e_s_j)
            if interval is None:
                return None
            p_em2, why2 = clamp_into("P_em2", act.p_em2_w, *interval)
            why1 = nonzero("P_em1", act.p_em1_w, "with the engine off (69)")
            reasons = [r for r in (why2, why1) if r]
            return self._flow(d, False, 0.0, 0.0, 0.0, p_em2), bool(reasons), "; ".join(reasons)
        if d.omega_d_radps <= 0.0:
            return self._apply_standstill(d, act, p_b_lo, p_b_hi)
        if self.envelope(d) is None:
            return None  # no engine speed within the limits at all
        kin = self.kinematics
        omega_c, tau_c, _ = kin.engine_point(d, act)
        why = feas.violation(d, omega_c, tau_c, act, p_b_lo, p_b_hi)
        if not why:
            rng = kin.engine_speed_range(d.omega_d_radps)
            assert rng is not None
            w = min(max(omega_c, rng[0]), rng[1])  # rounding only
            t = min(max(tau_c, 0.0), float(self.engine.torque_max_nm(w)))
            # within rounding the command is applied as it is (a P_em1 within the zero-ring
            # rounding of violation() included), so the law's P_s is the plant's
            return self._flow(d, True, w, t, act.p_em1_w, act.p_em2_w), False, ""
        fixed = feas.project(d, omega_c, tau_c, act.p_em2_w, p_b_lo, p_b_hi)
        if fixed is None:
            return None
        omega_c, tau_c, _ = kin.engine_point(d, fixed)
        if feas.violation(d, omega_c, tau_c, fixed, p_b_lo, p_b_hi):
            return None
        return self._flow(d, True, omega_c, tau_c, fixed.p_em1_w, fixed.p_em2_w), True, why

    def flow_of(self, d: Demand, engine_on: bool, act: Actuators) -> PowerFlow:
        if not engine_on:
            return self._flow(d, False, 0.0, 0.0, act.p_em1_w, act.p_em2_w)
        omega_c, tau_c, _ = self.kinematics.engine_point(d, act)
        return self._flow(d, True, omega_c, tau_c, act.p_em1_w, act.p_em2_w)

    def safe_actuators(self, d: Demand, e_s_j: float) -> tuple[Actuators, bool]:
        """Engine on, P_b = 0 at the least-fuel point giving it; at standstill the engine
        idles with the ring held and MG1 feeds P_L (the only engine-on point there)."""
        if d.omega_d_radps <= 0.0:
            return self.actuators(d, True, 0.0), False
        interval = self.engine_on_context(d).limits_w(e_s_j)
        if interval is None:
            return self.actuators(d, True, 0.0), True
        lo, hi = interval
        p = min(max(0.0, lo), hi)
        return self.actuators(d, True, p), not (lo <= 0.0 <= hi)

    def shortfall_w(self, d: Demand, flow: PowerFlow) -> float:
        # The fallback books the engine point (17)-(23) of its set-points even beyond the
        # torque limit (65), and the battery beyond (40).
        beyond = 0.0
        if flow.engine_on and flow.omega_ice_radps > 0.0:
            w = flow.omega_ice_radps
            tau_max = float(self.engine.torque_max_nm(w))
            beyond = max(0.0, flow.p_m_w - tau_max * w)
        unmet = max(0.0, -flow.p_brake_w) + beyond + battery_excess_w(self.battery, flow)
        return shortfall_of(d, unmet)
