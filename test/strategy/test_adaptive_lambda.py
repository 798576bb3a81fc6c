"""The adaptive PI lambda of ecms-api, eq. (A1)-(A7) of docs/lambda_adaptation.md."""

from __future__ import annotations

from pathlib import Path

import pytest

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.sim.simulate import simulate
from hev_em.strategy.controller import AdaptiveEcmsStrategy, adaptive_lambda_from_config
from hev_em.strategy.factory import STRATEGIES, make_strategy
from hev_em.strategy.horizon import HorizonLambda, deadband_gpj
from hev_em.strategy.lambda_control import AdaptivePiLambda

CONFIG = Path(__file__).resolve().parents[2] / "config"


def loop(**kw: float) -> AdaptivePiLambda:
    """A P-HEV-like loop: 2 MJ pack, 5 kW, 1450 kg, share 0.35."""
    args: dict[str, float] = dict(
        lambda0_gpj=7e-5, soe_ref=0.75, soe_lo=0.45, soe_hi=0.85, lambda_min_gpj=0.0,
        lambda_max_gpj=2e-4, e_cap_j=2e6, k_p=2.0, t_i_s=600.0, i_max=0.05,
        share_mass_kg=0.35 * 1450, p_b_max_w=5000.0, decel_mps2=1.0, g_mps2=9.81,
        height_tau_s=900.0, pot_mass_kg=0.35 * 1450,
    )  # fmt: skip
    args.update(kw)
    return AdaptivePiLambda(**args)  # type: ignore[arg-type]


def test_kinetic_return_is_quadratic_then_capped_by_the_pack() -> None:
    """(A1): s m v^2 / 2 below u* = P_b,max / (s m a); P_b,max per second of braking above."""
    lp = loop()
    sm = 0.35 * 1450
    u_star = 5000.0 / sm
    assert lp.kinetic_return_j(0.5 * u_star) == pytest.approx(0.5 * sm * (0.5 * u_star) ** 2)
    above = lp.kinetic_return_j(u_star + 10.0) - lp.kinetic_return_j(u_star)
    assert above == pytest.approx(5000.0 * 10.0)  # 10 s more of braking at 1 m/s2, at 5 kW


def test_reference_is_soe_ref_at_rest_at_the_start_height_and_inside_the_window() -> None:
    """(A3): at rest and at the valley height the reference is SOE_ref; it never leaves
    [soe_lo, soe_hi]."""
    lp = loop()
    assert lp.reference(0.0) == 0.75
    assert lp.reference(30.0) < 0.75
    lp.height_m = 1000.0  # far up a pass: the clip holds
    assert lp.reference(0.0) == 0.45


def test_a_climb_lowers_the_reference_and_the_valley_forgets_it() -> None:
    """(A2): height from grade and speed; the valley follows up with height_tau_s."""
    lp = loop(k_p=0.0)
    for _ in range(100):  # 100 s at 10 m/s on 5 %: ~50 m up
        lp.update(0.75, 1.0, 10.0, 0.05)
    assert lp.height_m == pytest.approx(1000 * 0.05 / (1 + 0.05**2) ** 0.5)
    lowered = 0.75 - lp.reference(0.0)
    assert 0.0 < lowered < 0.35 * 1450 * 9.81 * 50 / 2e6
    for _ in range(7200):  # level road for 2 h (8 T_h): the climb is forgotten
        lp.update(0.75, 1.0, 10.0, 0.0)
    assert lp.reference(0.0) == pytest.approx(0.75, abs=1e-3)
    for _ in range(100):  # going down below the valley resets it: nothing owed
        lp.update(0.75, 1.0, 10.0, -0.08)
    assert lp.valley_m == lp.height_m and lp.reference(0.0) == 0.75


def test_pi_trims_lambda_hat_and_the_integral_is_clamped() -> None:
    """(A5), (A6): lambda = lambda_hat (1 + K_P (e + I / t_i)), |I / t_i| <= i_max."""
    lp = loop()
    assert lp.update(0.70, 1.0, lambda_hat_gpj=8e-5) == pytest.approx(8e-5 * (1 + 2.0 * 0.05))
    for _ in range(100000):
        lp.update(0.50, 1.0, lambda_hat_gpj=8e-5)
    assert lp.integral_s == pytest.approx(0.05 * 600.0)


def test_horizon_estimate_starts_at_lambda0() -> None:
    """(A7c): no window yet: lambda_hat = lambda0."""
    model = make_topology(load_vehicle(CONFIG / "s_hev.yaml"))
    st = model.vehicle.strategy
    s = make_strategy(model, "ecms-api")
    assert isinstance(s, AdaptiveEcmsStrategy) and isinstance(s.horizon, HorizonLambda)
    assert s.horizon.estimate_gpj() == st.lambda0_gpj


def test_ecms_api_is_a_strategy_name() -> None:
    assert "ecms-api" in STRATEGIES and "ecms-pi" in STRATEGIES


def test_gain_is_scaled_by_the_pack_time() -> None:
    """(A5): K_P = T_b / tau with T_b = E_cap / P_b,max: one tau for every car."""
    for f in ("p_hev_midsize.yaml", "s_hev.yaml", "sp_hev.yaml"):
        model = make_topology(load_vehicle(CONFIG / f))
        bat, st = model.vehicle.battery, model.vehicle.strategy
        lp = adaptive_lambda_from_config(model)
        assert lp.k_p == pytest.approx(bat.e_cap_j / bat.p_b_max_w / st.api_tau_s)


@pytest.mark.parametrize("cycle", ["nedc", "udds"])
def test_ecms_api_sustains_the_s_hev_charge_on_bundled_cycles(cycle: str) -> None:
    """In-sample: the S-HEV ends within 0.02 of SOE_ref, inside the window."""
    model = make_topology(load_vehicle(CONFIG / "s_hev.yaml"))
    run = simulate(model, demand_series(model.vehicle, load_cycle(cycle)),
                   make_strategy(model, "ecms-api"))  # fmt: skip
    soe = run["soe"]
    assert abs(soe[-1] - model.vehicle.strategy.soe_ref) <= 0.02
    assert model.battery.soe_min <= soe.min() and soe.max() <= model.battery.soe_max


def test_potential_term_is_off_in_the_vehicles() -> None:
    """(A2) off by default (api_pot_share 0): a climb leaves the reference at SOE_ref."""
    model = make_topology(load_vehicle(CONFIG / "p_hev_midsize.yaml"))
    lp = adaptive_lambda_from_config(model)
    assert lp.pot_mass_kg == 0.0
    for _ in range(100):
        lp.update(0.75, 1.0, 10.0, 0.05)
    assert lp.height_m > 40.0 and lp.reference(0.0) == lp.soe_ref


def test_deadband_of_a_bang_bang_map_and_of_a_smooth_one() -> None:
    """(A8): the band is where P_s stays within tol of its value at lambda; none if P_s
    moves at every grid step."""
    lams = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    bang = [-5000.0, -5000.0, 0.0, 0.0, 0.0, 4300.0]
    assert deadband_gpj(lams, bang, 3.4, 500.0) == (2.5, 5.5)
    smooth = [-3000.0, -1500.0, 0.0, 1500.0, 3000.0, 4500.0]
    assert deadband_gpj(lams, smooth, 3.0, 500.0) == (2.5, 3.5)
    flat = [0.0] * 6
    assert deadband_gpj(lams, flat, 3.0, 500.0) == (1.0, 6.0)  # the grid's ends


def test_band_term_acts_from_the_band_edge_beyond_e_b() -> None:
    """(A8): |e| <= e_b: the plain P term; beyond, lambda starts from the band's edge."""
    lp = loop(t_i_s=0.0, band_soe=0.015, share_mass_kg=0.0)
    band = (4e-5, 9e-5)
    inside = lp.update(0.74, 1.0, lambda_hat_gpj=7e-5, band_gpj=band)  # e = 0.01
    assert inside == pytest.approx(7e-5 * (1 + 2.0 * 0.01))
    low = lp.update(0.72, 1.0, lambda_hat_gpj=7e-5, band_gpj=band)  # e = 0.03: charge
    assert low == pytest.approx(9e-5 * (1 + 2.0 * 0.015))
    high = lp.update(0.78, 1.0, lambda_hat_gpj=7e-5, band_gpj=band)  # e = -0.03: discharge
    assert high == pytest.approx(4e-5 * (1 - 2.0 * 0.015))
    off = loop(t_i_s=0.0, band_soe=0.0, share_mass_kg=0.0)
    assert off.update(0.72, 1.0, lambda_hat_gpj=7e-5, band_gpj=band) == pytest.approx(
        7e-5 * (1 + 2.0 * 0.03)
    )


def test_ecms_api_sustains_the_p_hev_charge_in_sample() -> None:
    """In-sample (round 4): with (A8) the P-HEV ends NEDC and UDDS within 0.02 of SOE_ref;
    without it (e_b = 0) NEDC ends 0.028 high."""
    v = load_vehicle(CONFIG / "p_hev_midsize.yaml")
    for cycle in ("nedc", "udds"):
        model = make_topology(v)
        run = simulate(model, demand_series(v, load_cycle(cycle)), make_strategy(model, "ecms-api"))
        assert abs(run["soe"][-1] - v.strategy.soe_ref) <= 0.02, cycle
    off = v.model_copy(update={"strategy": v.strategy.model_copy(update={"api_band_soe": 0.0})})
    model = make_topology(off)
    run = simulate(model, demand_series(off, load_cycle("nedc")), make_strategy(model, "ecms-api"))
    assert run["soe"][-1] - v.strategy.soe_ref > 0.02
