"""S/P-HEV constraints (64)-(67) on a command, and the nearest feasible command.

Engine speed in [idle, top] (the idle speed of the `engine` section is the
engine-on minimum), torque in [0, full load(omega_c)], MG1 speed |omega_s| and
MG2 speed omega_r within their limits, both MG power limits (8), and the
battery (29): P_e1 + P_e2 = P_b + P_L, P_b in its bounds (40) and the SOE window.
Within 1e-6 (W, rad/s, N m) a command is on its bounds (rounding); outside, the
engine speed is clamped into its range and the torque moved, at that speed, to
the nearest feasible one (docs/topologies.md, Protocol).
"""

from __future__ import annotations

import math

import numpy as np

from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.motor_generator import MotorGenerator
from hev_em.model.power_split_envelope import SplitEnvelopes
from hev_em.model.power_split_kinematics import ZERO_RING_W, powers_from_engine_point
from hev_em.model.topology import BOUND_TOL_W, Actuators

#: Slack on speeds (rad/s) and torques (N m) before a command counts as outside.
SPEED_TOL_RADPS = 1e-6
TORQUE_TOL_NM = 1e-6


def clamp_into(name: str, p_w: float, lo: float, hi: float, where: str = "") -> tuple[float, str]:
    """p clamped into [lo, hi], and why if it lay outside beyond rounding ('' if not)."""
    why = ""
    if p_w < lo - BOUND_TOL_W or p_w > hi + BOUND_TOL_W:
        why = f"{name} {p_w:.1f} W outside [{lo:.1f}, {hi:.1f}]{where}"
    return min(max(p_w, lo), hi), why


def nonzero(name: str, p_w: float, where: str) -> str:
    """Why a set-point that must be 0 is not ('' if it is, up to rounding)."""
    return f"{name} {p_w:.1f} W {where}: 0" if abs(p_w) > BOUND_TOL_W else ""


class SplitFeasibility:
    """The bounds of engine-off, engine-on and standstill commands (module doc)."""

    def __init__(self, envelopes: SplitEnvelopes) -> None:
        self.envelopes = envelopes
        self.kin = envelopes.kin
        self.engine = envelopes.engine
        self.mg1: MotorGenerator = envelopes.mg1
        self.mg2: MotorGenerator = envelopes.mg2
        self.battery: Battery = envelopes.battery

    def p_b_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float]:
        """Battery terminal bounds (40) with the SOE window of this step."""
        lo, hi = self.battery.p_s_limits_w(e_s_j, d.dt_s)
        bat = self.battery
        return bat.terminal_from_internal(lo), bat.terminal_from_internal(hi)

    def engine_off_p_em2_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        """MG2 interval with the engine off (54)-(58); None when MO is infeasible."""
        w_r, kin = d.omega_d_radps, self.kin
        if kin.z * w_r > kin.omega_mg1_max_radps + SPEED_TOL_RADPS:
            return None  # MG1 would overspeed at omega_s = -Z omega_d (17)
        if w_r > kin.omega_mg2_max_radps + SPEED_TOL_RADPS:
            return None
        if d.p_d_w >= 0.0:
            lo = hi = -d.p_d_w
        else:
            lo, hi = 0.0, -kin.r_b * d.p_d_w
        lo, hi = max(lo, self.mg2.p_em_min_w), min(hi, self.mg2.p_em_max_w)
        b_lo, b_hi = self.p_b_limits_w(d, e_s_j)
        lo = max(lo, self.mg2.mech_from_elec(b_lo + d.p_l_w))
        hi = min(hi, self.mg2.mech_from_elec(b_hi + d.p_l_w))
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, max(lo, hi)

    def standstill_p_em1_w(
        self, d: Demand, p_b_lo: float, p_b_hi: float
    ) -> tuple[float, float] | None:
        """MG1 interval at standstill, engine at idle with the ring held (P_em1 = tau_c
        omega_c by (17)): torque, MG1 and battery bounds; None if empty."""
        w = self.engine.speed_range_radps[0]
        mg1 = self.mg1
        lo = max(0.0, mg1.p_em_min_w, mg1.mech_from_elec(p_b_lo + d.p_l_w))
        hi = min(mg1.p_em_max_w, float(self.engine.torque_max_nm(w)) * w)
        hi = min(hi, mg1.mech_from_elec(p_b_hi + d.p_l_w))
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, max(lo, hi)

    def violation(
        self, d: Demand, omega_c: float, tau_c: float, act: Actuators, p_b_lo: float, p_b_hi: float
    ) -> str:
        """'' if an engine-on point meets (64)-(67), else what it breaks."""
        rng = self.kin.engine_speed_range(d.omega_d_radps)
        if rng is None:
            return "no engine speed within MG1's limit"
        if not (math.isfinite(omega_c) and math.isfinite(tau_c)):
            return "engine point not finite"
        if not rng[0] - SPEED_TOL_RADPS <= omega_c <= rng[1] + SPEED_TOL_RADPS:
            return f"engine speed {omega_c:.2f} rad/s outside [{rng[0]:.2f}, {rng[1]:.2f}]"
        t_max = float(self.engine.torque_max_nm(omega_c))
        if not -TORQUE_TOL_NM <= tau_c <= t_max + TORQUE_TOL_NM:
            return f"engine torque {tau_c:.3f} N m outside [0, {t_max:.3f}]"
        if tau_c == 0.0 and abs(act.p_em1_w) > BOUND_TOL_W + self.zero_ring_em1_w(d, omega_c):
            return f"P_em1 {act.p_em1_w:.1f} W with no torque on the set (P_r = 0)"
        for name, mg, p in (("MG1", self.mg1, act.p_em1_w), ("MG2", self.mg2, act.p_em2_w)):
            if not mg.p_em_min_w - BOUND_TOL_W <= p <= mg.p_em_max_w + BOUND_TOL_W:
                return f"{name} {p:.1f} W outside [{mg.p_em_min_w:.1f}, {mg.p_em_max_w:.1f}]"
        p_b = self.mg1.elec_from_mech(act.p_em1_w) + self.mg2.elec_from_mech(act.p_em2_w)
        p_b -= d.p_l_w
        if not p_b_lo - BOUND_TOL_W <= p_b <= p_b_hi + BOUND_TOL_W:
            return f"P_b {p_b:.1f} W outside [{p_b_lo:.1f}, {p_b_hi:.1f}]"
        return ""

    def zero_ring_em1_w(self, d: Demand, omega_c: float) -> float:
        """The MG1 power a ring power within ZERO_RING_W implies (|P_r| omega_s / (Z omega_r),
        from (17), (22)-(23)): what rounds to 'no torque' must not count as MG1 power."""
        w_r, z = d.omega_d_radps, self.kin.z
        if w_r <= 0.0 or not math.isfinite(omega_c):
            return 0.0
        return ZERO_RING_W * abs((z + 1.0) * omega_c - z * w_r) / (z * w_r)

    def project(
        self, d: Demand, omega_c: float, tau_c: float, p_em2_w: float, p_b_lo: float, p_b_hi: float
    ) -> Actuators | None:
        """The feasible engine-on command nearest a bad one: its speed clamped, then the
        torque at that speed nearest its own (or the braking idle band), all bounds held."""
        w_r = d.omega_d_radps
        kin = self.kin
        rng = kin.engine_speed_range(w_r)
        if rng is None:
            return None
        env = self.envelopes
        band = env.idle_band(w_r, d.p_d_w, d.p_l_w, p_b_lo, p_b_hi)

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
        p_split = kin.p_split_w(d.p_d_w)
        tau, _, _, ok = env.polylines(w_r, p_split, d.p_l_w, np.array([w]), p_b_lo, p_b_hi)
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
        p_em1, p_em2 = powers_from_engine_point(kin.z, w_r, p_split, w, best)
        return Actuators(p_em1 + p_em2, p_em1, p_em2)
