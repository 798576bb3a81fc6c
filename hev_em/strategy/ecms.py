"""The exact online law of Kessels et al. 2008, eq. (51)-(61), (66)-(70).

Written once against the Topology protocol (hev_em.model.topology): the
kinks and bounds below are those of the P-HEV; other topologies name their
own through the same calls.

With the engine on (S = 1) the cost phi(P_s) - lambda * P_s is convex and
piecewise linear in P_s: the fuel map (33), the MG (7) and the battery (24)
are each piecewise affine and monotone, and composing them keeps convexity.
Its minimum on the feasible interval therefore lies at a kink or a bound,
so the law evaluates a handful of candidates instead of a grid (eq. (51)-(53)):
the two bounds, P_s = 0 (battery kink), P_e = 0 (MG kink), the fuel cut-off
P_m = P_m1 and the enrichment point P_m = P_m2.

With the engine off (S = 0) the MG must deliver P_d (or take a share up to
r_b of braking); the cost is -lambda * P_s (59) and MO is chosen when it is
feasible (54) and cheaper (60), eq. (61).

Tie rule: candidates whose cost is within TIE_TOL of the minimum are equal;
the one with the smallest |P_s| wins (least battery throughput), then the
smaller P_s. Between branches the engine stays on unless S = 0 is strictly
cheaper.
"""

from __future__ import annotations

from dataclasses import dataclass

from hev_em.model.demand import Demand
from hev_em.model.topology import Actuators, EngineOnTick, Topology
from hev_em.strategy.modes import Mode, ModeSet, classify

#: Absolute cost tolerance (g/s) under which two candidates count as a tie.
TIE_TOL_GPS = 1e-12


#: The best engine-on point of a tick, (51)-(53): (phi - lambda*P_s, phi, P_s).
OnChoice = tuple[float, float, float]


@dataclass(slots=True)
class Decision:
    """The law's output for one tick (a record, not changed once built; not frozen because
    a frozen construction costs several times more per tick)."""

    engine_on: bool  # S
    p_s_w: float  # internal battery power set-point
    p_em_w: float  # MG mechanical power (sum over MGs), + = generator
    cost_gps: float  # the minimised phi - lambda * P_s
    fuel_rate_gps: float  # phi at the chosen point
    mode: Mode
    feasible: bool  # False: no feasible command; the safe fallback applies
    actuators: Actuators | None = None  # all MG set-points (None: p_em_w alone)


class EcmsLaw:
    """Eq. (51)-(61) over any Topology; one instance per vehicle and mode set."""

    def __init__(self, plant: Topology, modes: ModeSet | None = None) -> None:
        self.modes = ModeSet() if modes is None else modes
        self.plant = plant

    # -- S = 1 ---------------------------------------------------------------------
    def engine_on_interval_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        """Feasible P_s with the engine on, eq. (52), mode exclusion included."""
        return self._interval(d, e_s_j, self.plant.engine_on_context(d))

    def _interval(self, d: Demand, e_s_j: float, tick: EngineOnTick) -> tuple[float, float] | None:
        interval = tick.limits_w(e_s_j)
        m = self.modes
        if interval is None or (m.ma and m.c and m.r):
            return interval
        lo, hi = interval
        m_lo = lo if m.ma else max(lo, 0.0)
        m_hi = hi
        if not m.c:  # only what braking gives at zero fuel may charge
            m_hi = min(m_hi, max(0.0, tick.zero_fuel_limit_w()))
        if not m.r and d.p_d_w < 0.0:
            m_hi = min(m_hi, 0.0)
        if m_lo > m_hi:  # exclusion infeasible here: keep the battery as idle as allowed
            p = min(max(0.0, lo), hi)
            return p, p
        return m_lo, m_hi

    def engine_on_cost(self, d: Demand, p_s_w: float, lam: float) -> tuple[float, float]:
        """(phi - lambda*P_s, phi) at P_s with the engine on, eq. (44), (51)."""
        fuel = self.plant.engine_on_context(d).fuel_gps(p_s_w)
        return fuel - lam * p_s_w, fuel

    def engine_on_candidates(self, d: Demand, lo: float, hi: float) -> list[float]:
        """The kinks of phi inside [lo, hi] and the bounds."""
        return _candidates(lo, hi, self.plant.engine_on_context(d))

    def solve_engine_on(self, d: Demand, e_s_j: float, lam: float) -> Decision | None:
        """Eq. (51)-(53), exactly: the best of the candidates, ties by the stated rule."""
        best = self.engine_on_choice(d, e_s_j, lam)
        return None if best is None else self.engine_on_decision(d, best)

    def engine_on_choice(self, d: Demand, e_s_j: float, lam: float) -> OnChoice | None:
        """(cost, fuel, P_s) of solve_engine_on, without building its Decision."""
        tick = self.plant.engine_on_context(d)
        interval = self._interval(d, e_s_j, tick)
        if interval is None:
            return None
        fuel_of = tick.fuel_gps
        cands = _candidates(interval[0], interval[1], tick)
        best_p = cands[0]
        best_fuel = fuel_of(best_p)
        best_cost = best_fuel - lam * best_p
        for p in cands[1:]:
            fuel = fuel_of(p)
            cost = fuel - lam * p
            if cost < best_cost - TIE_TOL_GPS:
                best_cost, best_fuel, best_p = cost, fuel, p
            elif cost <= best_cost + TIE_TOL_GPS:  # a tie: least |P_s|, then the smaller P_s
                a, b = abs(p), abs(best_p)
                if a < b or (a == b and p < best_p):
                    best_cost, best_fuel, best_p = cost, fuel, p
        return best_cost, best_fuel, best_p

    def engine_on_decision(self, d: Demand, best: OnChoice) -> Decision:
        """The Decision of an engine-on choice: its set-points and mode."""
        cost, fuel, p_s = best
        act = self.plant.actuators(d, True, p_s)
        mode = classify(True, d.p_d_w, p_s, fuel)
        return Decision(True, p_s, act.p_em_w, cost, fuel, mode, True, act)

    # -- S = 0 ---------------------------------------------------------------------
    def engine_off_interval_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        """Feasible P_s with the engine off, (54)-(58), mode exclusion included."""
        if not self.modes.mo:
            return None
        interval = self.plant.engine_off_limits_w(d, e_s_j)
        if interval is None:
            return None
        lo, hi = interval
        if not self.modes.r and d.p_d_w < 0.0:  # braking must not charge the battery
            hi = min(hi, 0.0)
            if lo > hi:
                return None
        return lo, hi

    def solve_engine_off(self, d: Demand, e_s_j: float, lam: float) -> Decision | None:
        """Eq. (54)-(59): MO/R with the engine off, if feasible."""
        p_s = self.engine_off_choice(d, e_s_j, lam)
        return None if p_s is None else self.engine_off_decision(d, p_s, lam)

    def engine_off_choice(self, d: Demand, e_s_j: float, lam: float) -> float | None:
        """The P_s of solve_engine_off (its cost is -lambda * P_s, (59)), or None."""
        interval = self.engine_off_interval_w(d, e_s_j)
        if interval is None:
            return None
        # Cost -lambda*P_s is linear: take the end that lambda prefers (59).
        return interval[1] if lam >= 0.0 else interval[0]

    def engine_off_decision(self, d: Demand, p_s_w: float, lam: float) -> Decision:
        """The Decision of an engine-off choice: its set-points and mode."""
        act = self.plant.actuators(d, False, p_s_w)
        mode = classify(False, d.p_d_w, p_s_w, 0.0)
        return Decision(False, p_s_w, act.p_em_w, -lam * p_s_w, 0.0, mode, True, act)

    # -- eq. (61) ------------------------------------------------------------------
    def decide(self, d: Demand, e_s_j: float, lam: float) -> Decision:
        """The law (61): the cheaper feasible branch, engine on at a tie."""
        on = self.engine_on_choice(d, e_s_j, lam)
        off = self.engine_off_choice(d, e_s_j, lam)
        if off is not None and (on is None or -lam * off < on[0]):
            return self.engine_off_decision(d, off, lam)
        if on is not None:
            return self.engine_on_decision(d, on)
        return safe_decision(self.plant, d, e_s_j)


def _candidates(lo: float, hi: float, tick: EngineOnTick) -> list[float]:
    """The bounds and the kinks of phi strictly inside them, eq. (53)."""
    out = [lo, hi]
    for k in tick.kinks_w():
        if lo < k < hi:
            out.append(k)
    return out


def safe_decision(plant: Topology, d: Demand, e_s_j: float | None = None) -> Decision:
    """The fallback: engine on, battery idle (the MG feeds P_L)."""
    e_s = 0.5 * (plant.battery.e_min_j + plant.battery.e_max_j) if e_s_j is None else e_s_j
    act, _ = plant.safe_actuators(d, e_s)
    return Decision(True, 0.0, act.p_em_w, float("nan"), float("nan"), Mode.FALLBACK, False, act)
