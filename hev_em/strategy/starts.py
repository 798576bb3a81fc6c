"""The law (61) with engine starts: start fuel and minimum run/stop times, online.

docs/engine_starts.md derives it beside (51)-(61), eq. (E1)-(E6). In short: the engine
state S carries a value of its own, mu = V(off) - V(on) in [0, m_st] (a running engine saves
the start it would otherwise need). With no knowledge of the cycle the law assumes the
decision it takes is kept for a horizon T_a (at least the minimum time the switch starts)
and splits the start between the two switches by a share a:

    start (S: 0 -> 1)  iff  H_1 + a m_st / max(T_a, min_on_s)  <  H_0           (E4)
    stop  (S: 1 -> 0)  iff  H_0 + (1 - a) m_st / max(T_a, min_off_s)  <  H_1     (E5)

with H_1, H_0 the minimised costs of the two branches, (51)-(59). Inside a minimum time
the engine holds its state (E6); it switches only when the held branch is infeasible.
PI lambda (71) acts on lambda as before: this only decides S. With free starts
(StartRules.free) it is the law (61) itself, bit for bit.
"""

from __future__ import annotations

from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState, StartRules
from hev_em.strategy.ecms import Decision, EcmsLaw, safe_decision


class StartAwareLaw:
    """(61) with (E4)-(E6) over any Topology."""

    def __init__(self, law: EcmsLaw, horizon_s: float, start_share: float) -> None:
        self.law = law
        self.rules = StartRules.of(law.plant.vehicle.engine)
        self.horizon_s = horizon_s  # T_a
        self.start_share = start_share  # a

    def reset(self) -> None:
        """Stateless: the engine state comes with each call (plant state)."""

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
        if not self.rules.allowed(engine, not engine.on):  # (E6): hold while a minimum runs
            held_feasible = (on if engine.on else off) is not None
            choose_on = engine.on if held_feasible else on is not None
        elif on is None or off is None:
            choose_on = off is None
        else:
            pen = self.penalty_gps(engine)
            off_cost = -lam * off  # (59)
            # (E5): a running engine stops only if off is cheaper by the stop's share; (E4)
            on_cost = on[0]
            choose_on = not off_cost + pen < on_cost if engine.on else on_cost + pen < off_cost
        if choose_on or off is None:
            if on is None:
                return safe_decision(law.plant, d, e_s_j)
            return law.engine_on_decision(d, on)
        return law.engine_off_decision(d, off, lam)
