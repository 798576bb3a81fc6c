"""What an applied command satisfies: the bounds every car shares, then each car's own.

``within_bounds`` holds for the PowerFlow of any command the plant accepts (the law's,
or a clamped one): battery (40) and its P_s limits, the SOE window, the nets (27)-(29),
the book P_m = P_d + P_em + P_brake + P_slip, and the machines of that car.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from hev_em.model.demand import Demand
from hev_em.model.topology import BOUND_TOL_W, Actuators, PowerFlow, Topology

TOL = 1e-6


def beyond_the_drive_train(car: str, model: Any, d: Demand) -> bool:
    """True where a demand exceeds what the car can deliver at all (the S-HEV's traction
    motor below P_d): the plant then clamps, flags and books the shortfall as brake power."""
    if car != "s_hev":
        return False
    return d.p_d_w >= 0.0 and -d.p_d_w < model.motor.p_em_min_w - BOUND_TOL_W


def within_bounds(
    car: str, model: Topology, d: Demand, e_s_j: float, engine_on: bool, f: PowerFlow
) -> None:
    """The shared bounds and nets, then the car's machine limits (CAR_BOUNDS)."""
    bat = model.battery
    lo, hi = bat.p_s_limits_w(e_s_j, d.dt_s)
    assert bat.p_b_min_w - TOL <= f.p_b_w <= bat.p_b_max_w + TOL  # (40)
    assert lo - TOL <= f.p_s_w <= hi + TOL
    e_next = e_s_j + f.p_s_w * d.dt_s
    assert bat.e_min_j - TOL <= e_next <= bat.e_max_j + TOL  # SOE window
    assert f.p_e_w == pytest.approx(f.p_b_w + d.p_l_w, abs=1e-9)  # (27)-(29)
    assert f.p_m_w == pytest.approx(d.p_d_w + f.p_em_w + f.p_brake_w + f.p_slip_w, abs=1e-6)
    assert f.p_slip_w >= 0.0
    if not beyond_the_drive_train(car, model, d):
        assert f.p_brake_w >= -TOL - _rounded_to_zero_torque_w(car, model, d, f)  # dissipate only
    if not engine_on:  # no fuel; the crank only absorbs (a P1 engine's drag, (I1))
        assert f.fuel_rate_gps == 0.0 and f.p_m_w <= 0.0 and f.p_em1_w == 0.0
    CAR_BOUNDS[car](model, d, engine_on, f)


def _rounded_to_zero_torque_w(car: str, model: Any, d: Demand, f: PowerFlow) -> float:
    """The S/P-HEV takes a ring power within ZERO_RING_W as no torque (the engine gives no
    power); the MG1 power that rounding implies at this ring speed is booked against the
    brakes (a few uW at walking pace), so the brake bound allows it."""
    if car != "sp_hev" or not f.engine_on:
        return 0.0
    return float(model.feasibility.zero_ring_em1_w(d, f.omega_ice_radps))


def _p_hev(m: Any, d: Demand, engine_on: bool, f: PowerFlow) -> None:
    """P1 and P2 (hev_em.model.p2_layout)."""
    mg, bat = m.mg, m.battery
    p2 = m.vehicle.layout == "p2"
    assert mg.p_em_min_w - TOL <= f.p_em_w <= mg.p_em_max_w + TOL  # (39)
    if p2 and d.gear == 0:  # (P5): the MG stands with the gearbox input
        assert abs(f.p_em_w) <= BOUND_TOL_W
    if engine_on:
        assert f.p_m_w <= m.engine_line(d).p_max_w + TOL  # (38)
        if p2 and d.clutch_slipping:  # (P3)-(P4): K0 passes torque only to the slower side
            assert f.p_m_w >= -TOL
        return
    drag = m.drag_off_w(d)  # (I1): the engine turns with the crank, 0 on P2 (P2)
    assert f.p_m_w == pytest.approx(-drag, abs=1e-9)
    if p2 or d.gear == 0 or not m.vehicle.engine.drag_when_off:
        assert drag == 0.0
    else:
        assert drag > 0.0
    if d.p_d_w > 0.0:
        # (54), (I2): the motor delivers P_d and the drag; the battery feeds it and P_L.
        assert d.p_d_w + drag <= -mg.p_em_min_w + TOL
        assert -(d.p_d_w + drag) / mg.eta_mm - d.p_l_w >= bat.p_b_min_w - TOL


def _s_hev(m: Any, d: Demand, engine_on: bool, f: PowerFlow) -> None:
    mot, gen = m.motor, m.generator
    assert f.p_em_w == pytest.approx(f.p_em1_w + f.p_em2_w, abs=1e-9)
    assert mot.p_em_min_w - TOL <= f.p_em2_w <= mot.p_em_max_w + TOL  # (8), traction
    assert -TOL <= f.p_em1_w <= m.p_gm_max_w + TOL  # no motoring
    # p_e_w is the electric power of both machines.
    p_e = mot.elec_from_mech(f.p_em2_w) + gen.elec_from_mech(f.p_em1_w)
    assert f.p_e_w == pytest.approx(p_e, abs=1e-6)
    if engine_on:
        assert f.p_m_w == f.p_em1_w
        assert f.fuel_rate_gps == pytest.approx(m.fuel_rate_gps(f.p_m_w), rel=1e-12)


def _sp_hev(m: Any, d: Demand, engine_on: bool, f: PowerFlow) -> None:
    assert f.p_em_w == pytest.approx(f.p_em1_w + f.p_em2_w, abs=1e-9)
    for mg, p in ((m.mg1, f.p_em1_w), (m.mg2, f.p_em2_w)):
        assert mg.p_em_min_w - TOL <= p <= mg.p_em_max_w + TOL  # (8)
    g = m.gear_state(d, engine_on, Actuators(f.p_em_w, f.p_em1_w, f.p_em2_w))
    assert abs(g.omega_s_radps) <= m.omega_mg1_max_radps + 1e-6
    assert g.omega_r_radps <= m.omega_mg2_max_radps + 1e-6
    if engine_on:  # (64)-(65)
        w_lo, w_hi = m.engine.speed_range_radps
        assert w_lo - 1e-6 <= f.omega_ice_radps <= w_hi + 1e-6
        t_max = float(m.engine.torque_max_nm(f.omega_ice_radps))
        assert -1e-9 <= g.tau_c_nm <= t_max + 1e-6


CAR_BOUNDS: dict[str, Callable[[Any, Demand, bool, PowerFlow], None]] = {
    "p_hev": _p_hev,
    "p1_losses": _p_hev,
    "p2_hev": _p_hev,
    "s_hev": _s_hev,
    "sp_hev": _sp_hev,
}
