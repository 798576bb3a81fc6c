"""The planetary set (17)-(23) and the derived Table II against power conservation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hev_em.model.demand import Demand
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.model.power_split import PowerSplitHybrid
from hev_em.model.power_split_kinematics import engine_point_from_powers, powers_from_engine_point
from hev_em.model.topology import Actuators

VEHICLE = load_vehicle(Path(__file__).resolve().parents[2] / "config" / "sp_hev.yaml")
MODEL = PowerSplitHybrid(VEHICLE)
Z = MODEL.z
F_R, W_R = VEHICLE.transmission.final_drive, VEHICLE.chassis.wheel_radius_m


def demand(v_mps: float, force_n: float, p_l_w: float = 300.0) -> Demand:
    """A one-second step at speed v with tractive force F, eq. (11), (13)."""
    w = F_R / W_R * v_mps
    return Demand(
        0, 0.0, 1.0, v_mps, 0.0, 0.0, int(v_mps > 0), w, W_R / F_R * force_n, force_n * v_mps,
        p_l_w, max(w, VEHICLE.engine.idle_speed_radps), False,
    )  # fmt: skip


def conservation_residual_w(m: PowerSplitHybrid, d: Demand, on: bool, act: Actuators) -> float:
    """sum tau*omega over sun, carrier and ring (19)-(20), from the gear state alone."""
    g = m.gear_state(d, on, act)
    return (
        g.tau_s_nm * g.omega_s_radps + g.tau_c_nm * g.omega_c_radps + g.tau_r_nm * g.omega_r_radps
    )


def test_the_vehicle_is_a_prius_class_power_split() -> None:
    assert VEHICLE.topology == "series_parallel"
    assert isinstance(make_topology(VEHICLE), PowerSplitHybrid)
    assert pytest.approx(78 / 30) == Z
    assert VEHICLE.transmission.gear_ratios == [1.0]
    # ~57 kW engine, best BSFC in the 225-235 g/kWh band of Atkinson engines.
    e = MODEL.engine
    assert 55e3 <= e.power_max_w() <= 75e3
    w_lo, w_hi = e.speed_range_radps
    w = np.linspace(w_lo, w_hi, 301)[:, None]
    tau = np.linspace(0.05, 1.0, 300)[None, :] * e.torque_max_nm(w)
    bsfc = e.fuel_rate_gps(tau, w) / (tau * w) * 3.6e6
    assert 220.0 <= bsfc.min() <= 235.0
    # The map covers full load (bilinear cells are complete there).
    assert np.all(e.torque_max_table_nm <= e.torque_nm[-1])


@settings(max_examples=400, deadline=None)
@given(
    w_r=st.floats(1.0, 600.0),
    p_split=st.floats(-30e3, 60e3),
    w_c=st.floats(100.0, 530.0),
    tau_c=st.floats(0.5, 120.0),
)
def test_table2_inverts_the_engine_point_and_conserves_power(
    w_r: float, p_split: float, w_c: float, tau_c: float
) -> None:
    p_em1, p_em2 = powers_from_engine_point(Z, w_r, p_split, w_c, tau_c)
    # (15): P_m = P_split + P_em1 + P_em2 (P_split = P_d when nothing is braked).
    assert tau_c * w_c == pytest.approx(p_split + p_em1 + p_em2, rel=1e-9, abs=1e-6)
    # Table II recovers the engine point from the set-points.
    w_back, tau_back = engine_point_from_powers(Z, w_r, p_split, p_em1, p_em2)
    assert tau_back == pytest.approx(tau_c, rel=1e-9)
    assert w_back == pytest.approx(w_c, rel=1e-7)
    # (17)-(23) from scratch: torques on the set, speeds, and sum tau*omega = 0.
    w_s = (Z + 1.0) * w_c - Z * w_r
    tau_s = -tau_c / (Z + 1.0)
    tau_r = Z * tau_s
    assert tau_s + tau_c + tau_r == pytest.approx(0.0, abs=1e-12)  # (21)
    scale = max(1.0, abs(tau_c * w_c), abs(p_em1), abs(p_em2))
    assert abs(tau_s * w_s + tau_c * w_c + tau_r * w_r) <= 1e-12 * scale  # (20)
    assert -tau_s * w_s == pytest.approx(p_em1, rel=1e-9, abs=1e-6)  # MG1 takes the sun's power
    assert -tau_r * w_r == pytest.approx(p_split + p_em2, rel=1e-9, abs=1e-6)  # (16)


speeds = st.floats(0.5, 40.0)
forces = st.floats(-6000.0, 4000.0)


@settings(max_examples=300, deadline=None)
@given(v=speeds, force=forces, p_em1=st.floats(-40e3, 50e3), p_em2=st.floats(-50e3, 60e3))
def test_any_engine_on_command_conserves_power_in_the_set(
    v: float, force: float, p_em1: float, p_em2: float
) -> None:
    """The model's own Table II (with the braking rule) on arbitrary set-points."""
    d = demand(v, force)
    act = Actuators(p_em1 + p_em2, p_em1, p_em2)
    g = MODEL.gear_state(d, True, act)
    if not (math.isfinite(g.omega_c_radps) and math.isfinite(g.tau_c_nm)):
        return
    if g.tau_c_nm == 0.0 and abs(p_em1) > 1e-6:  # MG1 power, no torque: apply() refuses
        out = MODEL.apply(d, 0.6 * MODEL.battery.e_cap_j, True, act)
        assert out is None or out[1]
        return
    scale = max(1.0, abs(p_em1), abs(p_em2), abs(d.p_d_w))
    assert abs(conservation_residual_w(MODEL, d, True, act)) <= 1e-9 * scale
    assert g.omega_s_radps + Z * g.omega_r_radps == pytest.approx(
        (Z + 1.0) * g.omega_c_radps, rel=1e-12, abs=1e-9
    )  # (17)
    assert g.tau_r_nm == pytest.approx(Z * g.tau_s_nm, rel=1e-12)  # (22)
    assert g.tau_c_nm == pytest.approx(-(Z + 1.0) * g.tau_s_nm, rel=1e-12)  # (23)
    f = MODEL.flow_of(d, True, act)
    # Book: P_m = P_d + P_em + P_brake, and the brakes only ever take P_split - P_d.
    assert f.p_m_w == pytest.approx(d.p_d_w + f.p_em_w + f.p_brake_w, rel=1e-12, abs=1e-6)
    assert f.p_brake_w == pytest.approx(g.p_split_w - d.p_d_w, rel=1e-9, abs=1e-6)
    if d.p_d_w >= 0.0:
        assert g.p_split_w == d.p_d_w  # no brakes while propelling
    else:  # braking: at most the front share reaches the ring, the brakes only dissipate
        assert g.p_split_w >= MODEL.r_b * d.p_d_w - 1e-9 and f.p_brake_w >= -1e-9
        assert g.tau_c_nm == 0.0 or g.p_split_w == MODEL.r_b * d.p_d_w


def test_braking_below_the_regen_share_idles_the_engine() -> None:
    d = demand(15.0, -2000.0)  # P_d = -30 kW, r_b share 18 kW
    act = Actuators(5000.0, 0.0, 5000.0)  # MG2 takes 5 kW only
    g = MODEL.gear_state(d, True, act)
    assert g.tau_c_nm == 0.0 and g.p_split_w == -5000.0
    assert g.omega_c_radps == MODEL.kinematics.zero_torque_speed(d.omega_d_radps)
    f = MODEL.flow_of(d, True, act)
    assert f.p_brake_w == pytest.approx(25e3) and f.p_m_w == 0.0


def test_engine_off_mg1_spins_backwards_without_torque() -> None:
    d = demand(12.0, 500.0)
    act = MODEL.actuators(d, False, -1.0)
    assert act.p_em1_w == 0.0 and act.p_em2_w == -d.p_d_w  # (69)-(70)
    g = MODEL.gear_state(d, False, act)
    assert g.omega_c_radps == 0.0 and g.omega_s_radps == pytest.approx(-Z * d.omega_d_radps)
    assert g.tau_c_nm == g.tau_s_nm == g.tau_r_nm == 0.0
    assert conservation_residual_w(MODEL, d, False, act) == 0.0


def test_mg1_speed_limit_bounds_electric_driving_and_engine_speed() -> None:
    w1 = MODEL.omega_mg1_max_radps
    v_max_mo = w1 / Z / (F_R / W_R)  # (17) with omega_c = 0
    e_s = 0.6 * MODEL.battery.e_cap_j
    assert MODEL.engine_off_limits_w(demand(0.99 * v_max_mo, 300.0), e_s) is not None
    assert MODEL.engine_off_limits_w(demand(1.01 * v_max_mo, 300.0), e_s) is None
    d = demand(40.0, 500.0)
    rng = MODEL.engine_speed_range(d.omega_d_radps)
    assert rng is not None and rng[0] == pytest.approx(max(MODEL.engine.speed_range_radps[0],
        (Z * d.omega_d_radps - w1) / (Z + 1.0)))  # fmt: skip


def test_standstill_engine_on_is_the_idle_point() -> None:
    """Sim1 and the fallback: ring held, MG1 takes the engine's power at idle."""
    d = demand(0.0, 0.0)
    e_s = 0.6 * MODEL.battery.e_cap_j
    act, clamped = MODEL.safe_actuators(d, e_s)
    assert not clamped and act.p_em2_w == 0.0
    out = MODEL.apply(d, e_s, True, act)
    assert out is not None
    f, clamped, _ = out
    assert not clamped and f.p_b_w == pytest.approx(0.0, abs=1e-9)
    assert f.omega_ice_radps == MODEL.engine.speed_range_radps[0]
    assert f.p_m_w == pytest.approx(f.p_em1_w) and f.fuel_rate_gps > 0.0
    assert abs(conservation_residual_w(MODEL, d, True, act)) < 1e-9
