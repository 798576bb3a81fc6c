"""The law (66)-(70) on the S/P-HEV: it lands on phi's physical vertices, phi against a
brute-force inner minimum, S = 0 at standstill, MO with MG2, clamps and the fallback.

Exactness, convexity and the bounds of every decision on every car:
test/topologies/test_ecms_law.py.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from topologies import cases, probe
from topologies.bounds import within_bounds

from hev_em.model.demand import Demand
from hev_em.model.params import load_vehicle
from hev_em.model.power_split import PowerSplitHybrid
from hev_em.model.power_split_kinematics import powers_from_engine_point
from hev_em.model.topology import Actuators
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import Mode

VEHICLE = load_vehicle(Path(__file__).resolve().parents[2] / "config" / "sp_hev.yaml")
MODEL = PowerSplitHybrid(VEHICLE)
LAW = EcmsLaw(MODEL)

#: Stated resolution (docs/topologies.md): on its 5 rad/s speed grid phi lies at most this
#: far above the true inner minimum (measured 0.0146 g/s over NEDC, WLTC 3b, FTP-75).
SPEED_GRID_GAP_GPS = 0.015
#: ... and the true inner minimum at most this far above phi between hull vertices
#: (non-convexity; measured 0.085 g/s at most, median 0.007 g/s, over the same cycles).
HULL_GAP_GPS = 0.085


def demand(v_mps: float, force_n: float, p_l_w: float = 300.0) -> Demand:
    return cases.make_demand(VEHICLE, v_mps, force_n, p_l_w)


demands = functools.partial(cases.demands, VEHICLE, cases.PROFILES["sp_hev"])
socs = cases.soes(VEHICLE)
lambdas = cases.lambdas


def assert_within_bounds(d: Demand, e_s: float, engine_on: bool, act: Actuators) -> None:
    """What the plant applies is unclamped and within (64)-(67), (38)-(40)."""
    out = MODEL.apply(d, e_s, engine_on, act)
    assert out is not None
    f, clamped, why = out
    assert not clamped, why
    within_bounds("sp_hev", MODEL, d, e_s, engine_on, f)


@settings(max_examples=250, deadline=None)
@given(d=demands(), soe=socs, lam=lambdas)
def test_the_law_lands_on_physical_points(d: Demand, soe: float, lam: float) -> None:
    """The chosen P_s is a hull vertex or a bound: a physical point whose fuel is phi."""
    dec = LAW.solve_engine_on(d, soe * MODEL.battery.e_cap_j, lam)
    if dec is None:
        return
    ctx = MODEL.envelope(d)
    assert ctx is not None and ctx.hull_p_s_w is not None
    realised = MODEL.envelope_fuel_gps(d, dec.p_s_w)
    if np.min(np.abs(ctx.hull_p_s_w - dec.p_s_w)) <= 1e-6:
        assert realised == pytest.approx(dec.fuel_rate_gps, rel=1e-9, abs=1e-12)
    else:
        assert realised >= dec.fuel_rate_gps - 1e-12  # a window bound inside a segment


@settings(max_examples=200, deadline=None)
@given(soe=socs, lam=lambdas, p_l=st.floats(0.0, 1500.0))
def test_standstill_means_engine_off(soe: float, lam: float, p_l: float) -> None:
    """omega_d = 0 implies S = 0 (paper, V.B), unless the battery cannot feed P_L."""
    d = demand(0.0, 0.0, p_l)
    e_s = soe * MODEL.battery.e_cap_j
    assert MODEL.envelope(d) is None
    assert LAW.engine_on_interval_w(d, e_s) is None
    dec = LAW.decide(d, e_s, lam)
    off = probe.engine_off_interval(MODEL, d, e_s)
    if off is not None:
        assert not dec.engine_on and dec.mode == Mode.MO
        assert dec.actuators == Actuators(0.0, 0.0, 0.0)
    else:  # SOE at its floor: the fallback idles the engine, MG1 feeds P_L
        assert dec.mode == Mode.FALLBACK and dec.actuators is not None
        assert dec.actuators.p_em2_w == 0.0


def test_motor_only_is_mg2_alone() -> None:
    """(54)-(60), (69)-(70): MO/R with MG2 as the motor, MG1 idle."""
    e_s = 0.6 * MODEL.battery.e_cap_j
    d = demand(8.0, 600.0)
    dec = LAW.decide(d, e_s, 3e-5)  # cheap stored energy: drive electrically
    assert not dec.engine_on and dec.mode == Mode.MO
    assert dec.actuators == Actuators(-d.p_d_w, 0.0, -d.p_d_w)
    d = demand(10.0, -1500.0)  # braking: MG2 recovers the front share
    dec = LAW.decide(d, e_s, 6e-5)
    assert not dec.engine_on and dec.mode == Mode.R
    assert dec.actuators is not None and dec.actuators.p_em1_w == 0.0
    assert dec.actuators.p_em2_w == pytest.approx(-MODEL.r_b * d.p_d_w)


def _brute_force(d: Demand) -> tuple[np.ndarray, np.ndarray]:
    """Every feasible engine-on point on a dense (omega_c, P_m) grid: (P_s, fuel).

    Written from (15)-(29) alone, independent of the model's polylines.
    """
    z = MODEL.z
    w_r = d.omega_d_radps
    w_lo, w_hi = MODEL.engine.speed_range_radps
    w = np.arange(w_lo, w_hi + 1e-9, 0.5)[:, None]
    p_m = np.arange(0.0, 60e3, 25.0)[None, :]
    tau = p_m / w
    w_s = (z + 1.0) * w - z * w_r
    p_split = d.p_d_w if d.p_d_w >= 0.0 else MODEL.r_b * d.p_d_w
    p_em1 = tau * w_s / (z + 1.0)
    p_em2 = z * tau * w_r / (z + 1.0) - p_split
    m1, m2, bat = MODEL.mg1, MODEL.mg2, MODEL.battery
    p_b = np.minimum(p_em1 / m1.eta_mm, m1.eta_gm * p_em1)
    p_b = p_b + np.minimum(p_em2 / m2.eta_mm, m2.eta_gm * p_em2) - d.p_l_w
    ok = (tau <= MODEL.engine.torque_max_nm(w)) & (np.abs(w_s) <= MODEL.omega_mg1_max_radps)
    ok &= (p_em1 >= m1.p_em_min_w) & (p_em1 <= m1.p_em_max_w)
    ok &= (p_em2 >= m2.p_em_min_w) & (p_em2 <= m2.p_em_max_w)
    ok &= (p_b >= bat.p_b_min_w) & (p_b <= bat.p_b_max_w)
    fuel = MODEL.engine.fuel_rate_gps(tau, w)
    p_s = np.minimum(p_b / bat.eta_minus, bat.eta_plus * p_b)
    ps, fu = p_s[ok], fuel[ok]
    if d.p_d_w < 0.0:  # zero torque, MG2 takes a partial share (the brakes the rest)
        share = np.linspace(0.0, min(-p_split, m2.p_em_max_w), 2001)
        pb = m2.eta_gm * share - d.p_l_w
        pb = pb[(pb >= bat.p_b_min_w) & (pb <= bat.p_b_max_w)]
        rng = MODEL.engine_speed_range(w_r)
        assert rng is not None
        ws = np.arange(rng[0], rng[1] + 1e-9, 0.5)
        f0 = float(MODEL.engine.fuel_rate_gps(0.0, ws).min())
        ps = np.concatenate([ps, np.minimum(pb / bat.eta_minus, bat.eta_plus * pb)])
        fu = np.concatenate([fu, np.full(pb.size, f0)])
    return ps, fu


@pytest.mark.parametrize(
    ("v_mps", "force_n"),
    [(4.0, 1500.0), (9.0, 400.0), (15.0, 700.0), (25.0, 450.0), (33.0, 650.0), (31.0, -500.0)],
    ids=["launch", "urban", "suburban", "rural", "motorway", "braking-fast"],
)
def test_phi_against_a_brute_force_inner_minimum(v_mps: float, force_n: float) -> None:
    """phi is a lower bound of every physical point up to the speed grid's resolution, and
    the inner minimum lies at most HULL_GAP above phi (the stated gap bound)."""
    d = demand(v_mps, force_n)
    ctx = MODEL.envelope(d)
    assert ctx is not None
    assert ctx.hull_p_s_w is not None and ctx.hull_fuel_gps is not None
    hp, hf = ctx.hull_p_s_w, ctx.hull_fuel_gps
    ps, fu = _brute_force(d)
    inside = (ps >= hp[0]) & (ps <= hp[-1])
    ps, fu = ps[inside], fu[inside]
    phi = np.interp(ps, hp, hf)
    assert np.min(fu - phi) >= -SPEED_GRID_GAP_GPS
    # Least brute-force fuel in 200 W bins, against phi at the bin's low end (phi rises).
    edges = np.arange(hp[0], hp[-1] + 200.0, 200.0)
    k = np.digitize(ps, edges) - 1
    best = np.full(edges.size, np.inf)
    np.minimum.at(best, k, fu)
    filled = np.isfinite(best)
    assert filled.mean() > 0.9  # the brute force covers the engine-on range
    gap = best[filled] - np.interp(edges[filled], hp, hf)
    assert np.max(gap) <= HULL_GAP_GPS + 0.01  # + the brute-force grid's own coarseness
    # phi's vertices are physical points of the polylines (the law realises them exactly).
    for p, f in zip(hp, hf, strict=True):
        assert MODEL.envelope_fuel_gps(d, float(p)) == pytest.approx(f, rel=1e-9, abs=1e-12)


def test_phi_grows_coarser_with_the_speed_step_only_a_little() -> None:
    d = demand(20.0, 500.0)
    fine = PowerSplitHybrid(VEHICLE, speed_step_radps=0.5)
    c, cf = MODEL.envelope(d), fine.envelope(d)
    assert c is not None and cf is not None
    assert c.hull_p_s_w is not None and c.hull_fuel_gps is not None
    assert cf.hull_p_s_w is not None and cf.hull_fuel_gps is not None
    p = np.linspace(c.hull_p_s_w[0], c.hull_p_s_w[-1], 2001)
    diff = np.interp(p, c.hull_p_s_w, c.hull_fuel_gps) - np.interp(
        p, cf.hull_p_s_w, cf.hull_fuel_gps
    )
    assert np.min(diff) >= -1e-12  # the finer grid contains the coarse one's speeds
    assert np.max(diff) <= SPEED_GRID_GAP_GPS


@settings(max_examples=300, deadline=None)
@given(
    d=demands(),
    soe=socs,
    on=st.booleans(),
    p_em1=st.floats(-60e3, 60e3),
    p_em2=st.floats(-70e3, 70e3),
)
def test_any_command_is_applied_within_bounds_or_refused(
    d: Demand, soe: float, on: bool, p_em1: float, p_em2: float
) -> None:
    """apply() never lets a bound go: a clamped command is feasible, else None."""
    e_s = soe * MODEL.battery.e_cap_j
    act = Actuators(p_em1 + p_em2, p_em1, p_em2)
    out = MODEL.apply(d, e_s, on, act)
    if out is None:
        return
    f, _, _ = out
    assert_within_bounds(d, e_s, on, Actuators(f.p_em_w, f.p_em1_w, f.p_em2_w))


def test_a_command_past_the_soe_window_is_clamped_onto_it() -> None:
    d = demand(15.0, 600.0)
    bat = MODEL.battery
    e_s = bat.e_max_j - 2000.0  # 2 kJ below the top: P_s <= 2 kW this step
    assert MODEL.envelope(d) is not None
    act = MODEL.actuators(d, True, 15e3)  # charge 15 kW
    out = MODEL.apply(d, e_s, True, act)
    assert out is not None
    f, clamped, why = out
    assert clamped and "P_b" in why
    assert f.p_s_w <= 2000.0 + 1e-6
    assert_within_bounds(d, e_s, True, Actuators(f.p_em_w, f.p_em1_w, f.p_em2_w))


def test_safe_actuators_hold_the_battery_idle() -> None:
    e_s = 0.6 * MODEL.battery.e_cap_j
    for v, force in ((5.0, 800.0), (20.0, 300.0), (30.0, -400.0), (12.0, -2500.0)):
        d = demand(v, force)
        act, clamped = MODEL.safe_actuators(d, e_s)
        assert not clamped
        out = MODEL.apply(d, e_s, True, act)
        assert out is not None and not out[1]
        assert out[0].p_b_w == pytest.approx(0.0, abs=1e-6)
    d = demand(20.0, 3000.0)  # 60 kW: beyond engine + nothing from the battery
    act, clamped = MODEL.safe_actuators(d, e_s)
    assert clamped


def test_powers_from_engine_point_realise_the_envelope_point() -> None:
    d = demand(18.0, 500.0)
    ctx = MODEL.envelope(d)
    assert ctx is not None and ctx.hull_p_s_w is not None
    for p in np.linspace(ctx.hull_p_s_w[0], ctx.hull_p_s_w[-1], 37):
        pt = ctx.point(float(p))
        assert pt is not None
        w, tau, fuel, _ = pt
        p_em1, p_em2 = powers_from_engine_point(MODEL.z, d.omega_d_radps, ctx.p_split_w, w, tau)
        f = MODEL.flow_of(d, True, Actuators(p_em1 + p_em2, p_em1, p_em2))
        assert f.p_s_w == pytest.approx(p, rel=1e-9, abs=1e-6)
        assert f.fuel_rate_gps == pytest.approx(fuel, rel=1e-9)


def test_a_ring_power_that_rounds_to_zero_is_applied_not_refused() -> None:
    """Creeping at 0.25 m/s with P_d ~ 2e-6 W: the law's idle point has a ring power below
    ZERO_RING_W, so the set carries no torque and the ~2e-6 W it asks of MG1 is rounding.
    The plant applies the command as it is (so its P_s is the law's) instead of refusing it
    into the fallback."""
    d = Demand(
        0, 0.0, 1.0, 0.25, 0.0, 0.0, 1, 3.4275000000000007, 5.646090228096027e-07,
        1.9351974256799138e-06, 0.0, 104.7, False,
    )  # fmt: skip
    e_s = 0.4 * MODEL.battery.e_cap_j
    dec = LAW.decide(d, e_s, 0.0)
    assert dec.engine_on and abs(dec.actuators.p_em1_w) > 1e-6
    applied = MODEL.apply(d, e_s, dec.engine_on, dec.actuators)
    assert applied is not None
    flow, clamped, _ = applied
    assert not clamped and flow.engine_on and flow.p_em1_w == dec.actuators.p_em1_w
    assert flow.p_s_w == pytest.approx(dec.p_s_w, abs=1e-9)
    assert flow.fuel_rate_gps == pytest.approx(dec.fuel_rate_gps, abs=1e-9)
