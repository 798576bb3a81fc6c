"""The law (61) with engine starts: start fuel and minimum run/stop times, online.

docs/engine_starts.md derives it beside (51)-(61), eq. (E1)-(E6). In short: the
engine state S carries a value of its own, mu = V(off) - V(on) in [0, m_st] (a running engine
saves the start it would otherwise need). With no knowledge of the cycle the law assumes the
decision it takes is kept for a horizon T_a (at least the minimum time the switch starts)
and splits the start between the two switches by a share a. It compares the advantage of
running, g = H_0 - H_1 (the minimised costs of the two branches, (51)-(59)) of the tick,
with the switch's share per second:

    start (S: 0 -> 1)  iff  g  >  a m_st / max(T_a, min_on_s)                  (E4)
    stop  (S: 1 -> 0)  iff  g  <  -(1 - a) m_st / max(T_a, min_off_s)          (E5)

Inside a minimum time the engine holds its state (E6); it switches only when the held
branch is infeasible. PI lambda (71) acts on lambda as before: this only decides S. The law
keeps no state across ticks: the engine state comes from the plant with every call. With
free starts (StartRules.free) it is the law (61) itself, bit for bit.
"""

from __future__ import annotations

from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState, StartRules
from hev_em.strategy.ecms import Decision, EcmsLaw, OnChoice, safe_decision


class StartAwareLaw:
    """(61) with (E4)-(E6) over any Topology."""

    def __init__(self, law: EcmsLaw, horizon_s: float, start_share: float) -> None:
        self.law = law
        self.rules = StartRules.of(law.plant.vehicle.engine)
        self.horizon_s = horizon_s  # T_a
        self.start_share = start_share  # a

    def penalty_gps(self, engine: EngineState) -> float:
        """The switch's share of a start per second of the horizon, (E4) or (E5)."""
        r = self.rules
        if engine.on:
            return (1.0 - self.start_share) * r.start_fuel_g / max(self.horizon_s, r.min_off_s)
        return self.start_share * r.start_fuel_g / max(self.horizon_s, r.min_on_s)

    def decide(
        self, d: Demand, e_s_j: float, lam: float, engine: EngineState | None = None
    ) -> Decision:
        """The branch (E4)-(E6) choose; without an engine state (or with free starts), (61)."""
        law = self.law
        if engine is None or self.rules.free:
            return law.decide(d, e_s_j, lam)
        on = law.engine_on_choice(d, e_s_j, lam)
        off = law.engine_off_choice(d, e_s_j, lam)
        g = None if on is None or off is None else -lam * off - on[0]  # H_0 - H_1
        if self._choose_on(engine, on, off, g) or off is None:
            if on is None:
                return safe_decision(law.plant, d, e_s_j)
            return law.engine_on_decision(d, on)
        return law.engine_off_decision(d, off, lam)

    def _choose_on(
        self, engine: EngineState, on: OnChoice | None, off: float | None, g: float | None
    ) -> bool:
        """S of the tick: hold inside a minimum time (E6), else the feasible branch, else
        (E4) or (E5) on the tick's advantage g."""
        if not self.rules.allowed(engine, not engine.on):  # (E6): hold while a minimum runs
            held_feasible = (on if engine.on else off) is not None
            return engine.on if held_feasible else on is not None
        if g is None:
            return off is None
        pen = self.penalty_gps(engine)
        if engine.on:  # (E5): stop only if off is cheaper by the stop's share
            return g >= -pen
        return g > pen  # (E4)
