"""What a tick computes once is what it would compute afresh: on every car, the answers of
the drive train (the law's and the plant's calls) do not depend on what was asked before,
the law's decision is the rule (61) (and (E4)-(E6)) over its two branches, and the S-HEV's
e-line speed is ELine.speed_at's. Compared by repr, so bit for bit (the sign of a zero
included)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from topologies.cases import Profile, car_model, demands, lambdas, make_demand, soes

from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState
from hev_em.model.factory import make_topology
from hev_em.model.topology import Topology
from hev_em.strategy.ecms import Decision, EcmsLaw, safe_decision
from hev_em.strategy.starts import StartAwareLaw

P_S_PROBES_W = (-30_000.0, -4_000.0, -0.0, 0.0, 2_500.0, 25_000.0)


def _fresh(d: Demand) -> Demand:
    """An equal Demand that is not the same object: nothing kept for `d` can serve it."""
    return dataclasses.replace(d)


def _answers(m: Topology, d: Demand, e_s: float, fresh: bool) -> str:
    """Every per-tick answer of the drive train about d; with `fresh`, each question on a
    new copy of d (so that it builds its tick anew)."""
    q = _fresh if fresh else (lambda x: x)
    out: list[object] = []
    tick = m.engine_on_context(q(d))
    out += [tick.limits_w(e_s), tick.kinks_w(), tick.zero_fuel_limit_w()]
    out += [m.engine_on_context(q(d)).fuel_gps(p) for p in P_S_PROBES_W]
    out.append(m.engine_off_limits_w(q(d), e_s))
    for on in (True, False):
        for p in P_S_PROBES_W:
            act = m.actuators(q(d), on, p)
            applied = m.apply(q(d), e_s, on, act)
            flow = m.flow_of(q(d), on, act)
            out += [act, applied, flow, m.shortfall_w(q(d), flow)]
    out.append(m.safe_actuators(q(d), e_s))
    return repr(out)


@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_answers_do_not_depend_on_what_was_asked_before(
    data: st.DataObject, topology: Topology, profile: Profile
) -> None:
    v = topology.vehicle
    d, other = data.draw(demands(v, profile)), data.draw(demands(v, profile))
    e_s, e_other = (data.draw(soes(v)) * v.battery.e_cap_j for _ in range(2))
    _answers(topology, other, e_other, fresh=False)  # a tick of another demand first
    topology.engine_on_context(d).limits_w(e_other)  # this tick at another E_s first
    new = make_topology(v)  # nothing asked of it yet
    assert _answers(topology, d, e_s, fresh=False) == _answers(new, d, e_s, fresh=True)


def _rule_61(law: EcmsLaw, d: Demand, e_s: float, lam: float) -> Decision:
    """(61) over the two branches: engine off only if strictly cheaper."""
    on, off = law.solve_engine_on(d, e_s, lam), law.solve_engine_off(d, e_s, lam)
    if off is not None and (on is None or off.cost_gps < on.cost_gps):
        return off
    return on if on is not None else safe_decision(law.plant, d, e_s)


def _rule_e4_e6(
    law: StartAwareLaw, d: Demand, e_s: float, lam: float, eng: EngineState
) -> Decision:
    """(E4)-(E6) over the two branches of (51)-(59), docs/engine_starts.md."""
    base = law.law
    if law.rules.free:
        return _rule_61(base, d, e_s, lam)
    on, off = base.solve_engine_on(d, e_s, lam), base.solve_engine_off(d, e_s, lam)
    if not law.rules.allowed(eng, not eng.on):  # (E6)
        held, other = (on, off) if eng.on else (off, on)
        best = held if held is not None else other
    elif on is None or off is None:
        best = on if off is None else off
    else:
        pen = law.penalty_gps(eng)
        g = off.cost_gps - on.cost_gps
        stays_or_starts = g >= -pen if eng.on else g > pen  # (E5) or (E4)
        best = on if stays_or_starts else off
    return best if best is not None else safe_decision(base.plant, d, e_s)


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_the_decision_is_the_rule_over_both_branches(
    data: st.DataObject, topology: Topology, law: EcmsLaw, profile: Profile
) -> None:
    v = topology.vehicle
    d = data.draw(demands(v, profile))
    e_s = data.draw(soes(v)) * v.battery.e_cap_j
    lam = data.draw(lambdas)
    assert repr(law.decide(_fresh(d), e_s, lam)) == repr(_rule_61(law, _fresh(d), e_s, lam))
    st_ = v.strategy
    starts = StartAwareLaw(law, st_.start_horizon_s, st_.start_share)
    on = data.draw(st.booleans())
    limit = max(v.engine.min_on_s, v.engine.min_off_s, 1.0)
    eng = EngineState(on, data.draw(st.floats(0.0, 2.0 * limit)))
    got = starts.decide(_fresh(d), e_s, lam, eng)
    assert repr(got) == repr(_rule_e4_e6(starts, _fresh(d), e_s, lam, eng))


def test_series_speed_is_the_elines_nearest_sample() -> None:
    m = car_model("s_hev")
    p = [float(x) for x in m.eline.p_m_w]
    mids = [0.5 * (a + b) for a, b in zip(p, p[1:], strict=False)]
    ends = [-1.0, -0.0, 0.0, p[-1] + 1.0, math.inf, math.nan]
    for x in p + mids + ends + [a + 1e-9 for a in p]:
        assert repr(m.speed_at(x)) == repr(m.eline.speed_at(x)), x


@pytest.mark.parametrize("car", ["p_hev", "s_hev"])
def test_a_tick_is_built_once_per_demand(car: str) -> None:
    """The law and the plant share the tick of a Demand; an equal copy gets its own."""
    m = car_model(car)
    d = make_demand(m.vehicle, 12.0, 800.0, 400.0)
    assert m.engine_on_context(d) is m.engine_on_context(d)
    assert m.engine_on_context(_fresh(d)) is not m.engine_on_context(d)
