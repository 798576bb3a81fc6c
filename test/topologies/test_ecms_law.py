"""The exact law (51)-(61) on every car: a dense grid of phi - lambda * P_s never beats it,
phi is convex between its kinks, and every decision applies within all bounds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from topologies import probe
from topologies.bounds import beyond_the_drive_train, within_bounds
from topologies.cases import Profile, demands, lambdas, soes

from hev_em.model.topology import Topology
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import Mode

GRID_POINTS = 20_001


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_engine_on_branch_is_the_grid_minimum(
    data: st.DataObject, topology: Topology, law: EcmsLaw, profile: Profile
) -> None:
    d = data.draw(demands(topology.vehicle, profile))
    e_s = data.draw(soes(topology.vehicle)) * topology.battery.e_cap_j
    lam = data.draw(lambdas)
    dec = law.solve_engine_on(d, e_s, lam)
    interval = law.engine_on_interval_w(d, e_s)
    if interval is None:
        assert dec is None
        return
    assert dec is not None
    lo, hi = interval
    assert lo - 1e-9 <= dec.p_s_w <= hi + 1e-9
    grid = np.linspace(lo, hi, GRID_POINTS)
    phi = probe.engine_on_fuel_array(topology, d, grid)
    costs = phi - lam * grid
    tol = 1e-9 * max(1.0, abs(dec.cost_gps))
    h = (hi - lo) / (GRID_POINTS - 1)  # 0 also when the width is a few subnormals
    if h > 0.0:  # phi is convex and nondecreasing: what the exact law and the DP rely on
        slope = np.diff(phi) / h
        # phi's rounding (a few ulps) divided by the spacing: large on a near-point interval
        noise = 8.0 * np.finfo(np.float64).eps * float(np.max(np.abs(phi))) / h
        assert np.all(slope >= -1e-9 - noise)
        assert np.all(np.diff(slope) >= -1e-6 * max(1.0, float(slope.max())) - 2.0 * noise)
    # The exact optimum is never worse than any grid point ...
    assert dec.cost_gps <= costs.min() + tol
    # ... and the grid misses it by no more than one spacing times the steepest slope.
    steep = float(np.max(np.abs(np.diff(costs)))) / h if h > 0.0 else 0.0
    assert costs.min() - dec.cost_gps <= steep * h + tol
    # Refining the grid at its best cell converges onto the exact value.
    k = int(np.argmin(costs))
    fine = np.linspace(grid[max(k - 1, 0)], grid[min(k + 1, GRID_POINTS - 1)], 20_001)
    fine_min = float(np.min(probe.engine_on_fuel_array(topology, d, fine) - lam * fine))
    assert fine_min - dec.cost_gps <= steep * (fine[1] - fine[0]) + tol


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_engine_on_fuel_is_convex_and_affine_between_kinks(
    data: st.DataObject, topology: Topology, law: EcmsLaw, profile: Profile
) -> None:
    """phi is convex and nondecreasing in P_s, and affine between the kinks the law
    takes as its candidates (so the candidates contain the optimum)."""
    d = data.draw(demands(topology.vehicle, profile))
    interval = law.engine_on_interval_w(
        d, data.draw(soes(topology.vehicle)) * topology.battery.e_cap_j
    )
    if interval is None or interval[1] - interval[0] < 1.0:
        return
    grid = np.linspace(*interval, 2001)
    f = probe.engine_on_fuel_array(topology, d, grid)
    scale = 1e-9 * max(1.0, float(np.max(f)))
    assert np.all(np.diff(f) >= -scale)
    assert np.all(np.diff(f, 2) >= -scale)
    lo, hi = interval
    pts = sorted({lo, hi, *(k for k in probe.kinks(topology, d) if lo < k < hi)})
    for a, b in zip(pts, pts[1:], strict=False):
        if b - a < 1e-3:
            continue
        fa, fb, fm = probe.engine_on_fuel_array(topology, d, (a, b, 0.5 * (a + b)))
        assert fm == pytest.approx(0.5 * (fa + fb), rel=1e-9, abs=1e-12)


@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_every_decision_is_applied_within_all_bounds(
    data: st.DataObject, car: str, topology: Topology, law: EcmsLaw, profile: Profile
) -> None:
    d = data.draw(demands(topology.vehicle, profile))
    e_s = data.draw(soes(topology.vehicle)) * topology.battery.e_cap_j
    lam = data.draw(lambdas)
    dec = law.decide(d, e_s, lam)
    assert dec.actuators is not None
    if dec.mode == Mode.FALLBACK:  # only when no command is feasible at all
        assert not dec.feasible
        assert probe.engine_on_interval(topology, d, e_s) is None
        assert probe.engine_off_interval(topology, d, e_s) is None
        return
    assert dec.p_em_w == dec.actuators.p_em_w
    out = topology.apply(d, e_s, dec.engine_on, dec.actuators)
    assert out is not None
    flow, clamped, reason = out
    # The law's own command is never clamped, unless the demand is beyond the drive train.
    assert clamped == beyond_the_drive_train(car, topology, d), reason
    assert flow.engine_on == dec.engine_on
    assert flow.p_s_w == pytest.approx(dec.p_s_w, abs=1e-6)
    within_bounds(car, topology, d, e_s, dec.engine_on, flow)
    # The plant books at least the fuel the law expected; on phi's vertices exactly that.
    assert flow.fuel_rate_gps >= dec.fuel_rate_gps - 1e-9
    if car != "sp_hev":  # phi is the plant's own fuel (the S/P-HEV: between vertices >=)
        assert flow.fuel_rate_gps == pytest.approx(dec.fuel_rate_gps, rel=1e-9, abs=1e-12)
    # (61): the branch taken is the cheaper one.
    on = law.solve_engine_on(d, e_s, lam)
    off = law.solve_engine_off(d, e_s, lam)
    if not dec.engine_on:
        assert on is None or off is not None and off.cost_gps < on.cost_gps
    elif off is not None and on is not None:
        assert on.cost_gps <= off.cost_gps
