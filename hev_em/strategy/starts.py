"""The law (61) with engine starts: start fuel and minimum run/stop times, online.

docs/engine_starts.md derives it beside (51)-(61), eq. (E1)-(E6), (E10)-(E13). In short: the
engine state S carries a value of its own, mu = V(off) - V(on) in [0, m_st] (a running engine
saves the start it would otherwise need). With no knowledge of the cycle the law assumes the
decision it takes is kept for a horizon T_a (at least the minimum time the switch starts)
and splits the start between the two switches by a share a. It compares the advantage of
running, g = H_0 - H_1 (the minimised costs of the two branches, (51)-(59)), averaged over
T_g (E10; T_g = 0: the tick's own g), with the switch's share per second:

    start (S: 0 -> 1)  iff  g_bar  >  a m_st / max(T_a, min_on_s)              (E4), (E11)
    stop  (S: 1 -> 0)  iff  g_bar  <  -(1 - a) m_st / max(T_a, min_off_s)      (E5), (E11)

and a running engine does not stop while the car drives (P_d >= 0) at a speed the engine-off
branch could not hold, its cruise demand (the demand without the inertial force) beyond what
the MG alone delivers (E12): such a stop ends within min_off_s. The engine so kept runs
with the battery power the stop would have had (E13), clipped to the engine-on interval,
so the guard does not charge a battery the law meant to spend (the PI lambda (71) would
otherwise see a rising SOE it did not ask for). Inside a minimum time the
engine holds its state (E6); it switches only when the held branch is infeasible. PI lambda
(71) acts on lambda as before: this only decides S. With free starts (StartRules.free) it is
the law (61) itself, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math

from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState, StartRules
from hev_em.strategy.ecms import Decision, EcmsLaw, OnChoice, safe_decision


def cruise_demand(law: EcmsLaw, d: Demand) -> Demand:
    """The step's demand without its inertial force m a: what holding the step's speed on
    its grade asks, (10)-(13) with a = 0, at the same gear and shaft speed (E12). Scalar
    math (the batch path asks it of many steps); (10) and (I5) as road_load and gearbox
    write them."""
    v = law.plant.vehicle
    ch, speed = v.chassis, d.speed_mps
    alpha = math.atan(d.grade)
    aero = 0.5 * ch.rho_air_kgpm3 * ch.cd_a_m2 * speed**2
    rolling = ch.c_r * math.cos(alpha) if speed > 0.0 else 0.0
    p_wheel_w = (aero + ch.mass_kg * ch.g_mps2 * (math.sin(alpha) + rolling)) * speed
    p_d_w = p_wheel_w
    if d.gear > 0:  # through the gearbox, with its losses (I5)
        eta = v.transmission.efficiency
        p_d_w = p_wheel_w / eta if p_wheel_w > 0.0 else p_wheel_w * eta
    tau_nm = p_d_w / d.omega_d_radps if d.omega_d_radps > 0.0 else 0.0
    return dataclasses.replace(d, accel_mps2=0.0, p_d_w=p_d_w, tau_d_nm=tau_nm)


class StartAwareLaw:
    """(61) with (E4)-(E6), (E10)-(E13) over any Topology."""

    def __init__(
        self, law: EcmsLaw, horizon_s: float, start_share: float, average_s: float = 0.0
    ) -> None:
        self.law = law
        self.rules = StartRules.of(law.plant.vehicle.engine)
        self.horizon_s = horizon_s  # T_a
        self.start_share = start_share  # a
        self.average_s = average_s  # T_g of (E10); 0: the tick's own advantage
        self.g_bar_gps: float | None = None  # (E10); None: no tick seen (or lost on restart)

    def reset(self) -> None:
        """Forget the averaged advantage (E10); the engine state comes with each call."""
        self.g_bar_gps = None

    def penalty_gps(self, engine: EngineState) -> float:
        """The switch's share of a start per second of the horizon, (E4) or (E5)."""
        r = self.rules
        if engine.on:
            return (1.0 - self.start_share) * r.start_fuel_g / max(self.horizon_s, r.min_off_s)
        return self.start_share * r.start_fuel_g / max(self.horizon_s, r.min_on_s)

    def average(self, g_gps: float, dt_s: float) -> float:
        """(E10): g_bar += min(dt / T_g, 1) (g - g_bar); the first tick, or a step as long
        as T_g (T_g = 0), takes g itself (not g_bar + (g - g_bar), which may round), so a
        law with T_g <= dt keeps nothing across ticks. A restarted em_node starts again from
        its first tick's g: safe to lose."""
        if self.g_bar_gps is None or dt_s >= self.average_s:
            self.g_bar_gps = g_gps
        else:
            self.g_bar_gps += min(dt_s / self.average_s, 1.0) * (g_gps - self.g_bar_gps)
        return self.g_bar_gps

    def stop_blocked(self, d: Demand, e_s_j: float) -> bool:
        """(E12): while driving, no stop at a speed whose cruise demand the engine-off branch
        cannot serve (the stop would end within min_off_s, when the car stops accelerating
        or decelerating)."""
        if d.p_d_w < 0.0:  # braking: the MG takes what it can, the stop is not at risk
            return False
        return self.law.engine_off_interval_w(cruise_demand(self.law, d), e_s_j) is None

    def decide(
        self, d: Demand, e_s_j: float, lam: float, engine: EngineState | None = None
    ) -> Decision:
        """The branch (E4)-(E6), (E10)-(E13) choose; without an engine state (or with free
        starts), (61)."""
        law = self.law
        if engine is None or self.rules.free:
            return law.decide(d, e_s_j, lam)
        on = law.engine_on_choice(d, e_s_j, lam)
        off = law.engine_off_choice(d, e_s_j, lam)
        g_bar = None if on is None or off is None else self.average(-lam * off - on[0], d.dt_s)
        choose_on, held = self._choose_on(d, e_s_j, engine, on, off, g_bar)
        if held and off is not None:  # (E13): the guard keeps it on at the stop's P_s
            return law.engine_on_decision(d, self.held_choice(d, e_s_j, lam, off))
        if choose_on or off is None:
            if on is None:
                return safe_decision(law.plant, d, e_s_j)
            return law.engine_on_decision(d, on)
        return law.engine_off_decision(d, off, lam)

    def _choose_on(
        self,
        d: Demand,
        e_s_j: float,
        engine: EngineState,
        on: OnChoice | None,
        off: float | None,
        g_bar: float | None,
    ) -> tuple[bool, bool]:
        """(S of the tick, whether the guard (E12) kept a stop the costs chose): hold inside
        a minimum time (E6), else the feasible branch, else (E11) on the averaged advantage
        (E10) with the stop guard (E12)."""
        if not self.rules.allowed(engine, not engine.on):  # (E6): hold while a minimum runs
            held_feasible = (on if engine.on else off) is not None
            return (engine.on if held_feasible else on is not None), False
        if g_bar is None:
            return off is None, False
        pen = self.penalty_gps(engine)
        if engine.on:  # (E5), (E11): stop only if off is cheaper by the stop's share
            if g_bar >= -pen:
                return True, False
            held = self.stop_blocked(d, e_s_j)  # (E12): the stop is not taken
            return held, held
        return g_bar > pen, False  # (E4), (E11)

    def held_choice(self, d: Demand, e_s_j: float, lam: float, p_off_w: float) -> OnChoice:
        """(E13): the engine the guard (E12) keeps runs with the battery power the stop would
        have had, P_s = P_s,0 (59) clipped to the engine-on interval (52), so holding it does
        not charge the battery the law meant to spend: the engine covers the rest."""
        lo, hi = self.law.engine_on_interval_w(d, e_s_j) or (p_off_w, p_off_w)  # on is feasible
        p_s = min(max(p_off_w, lo), hi)
        cost, fuel = self.law.engine_on_cost(d, p_s, lam)
        return cost, fuel, p_s
