"""Plant.step: an engine-off command the car cannot meet becomes the engine-on command of
the nearest P_s (a clamp, the MG saturated, the engine taking the rest), not a fallback."""

from __future__ import annotations

from typing import Any

import pytest

from hev_em.model.demand import Demand
from hev_em.sim.plant import Plant


def _motoring_demand(model: Any, p_d_w: float) -> Demand:
    """A 50 km/h cruise step of the P-HEV (3rd gear) asking P_d at the drive train."""
    omega = 200.0  # rad/s at the clutch, above idle
    return Demand(
        0,
        0.0,
        1.0,
        50.0 / 3.6,
        0.0,
        0.0,
        3,
        omega,
        p_d_w / omega,
        p_d_w,
        model.vehicle.p_aux_w,
        omega,
        False,
    )


def test_engine_off_beyond_the_mg_is_projected_onto_engine_on(model: Any) -> None:
    e_s = Plant(model).e_s_j
    p_d = next(  # the first P_d the MG and battery cannot give with the engine off, + 100 W
        p + 100.0
        for p in range(1000, 20000, 50)
        if model.feasible_p_em_w(_motoring_demand(model, float(p)), e_s, False) is None
    )
    d = _motoring_demand(model, p_d)
    s = Plant(model).step(d, False, -p_d)  # MO: P_em = -P_split (14), the engine off
    assert not s.fallback and s.clamped and s.flow.engine_on
    assert "engine off infeasible" in s.reason
    lo, _hi = model.feasible_p_em_w(d, e_s, True)
    assert s.flow.p_em_w == pytest.approx(lo, abs=1e-6)  # the MG saturated, motoring
    assert s.moved_w == pytest.approx(p_d + lo, abs=1e-6)  # what the engine took over
    assert s.flow.p_m_w == pytest.approx(p_d + lo, abs=1e-6)


def test_a_missing_command_still_falls_back(model: Any) -> None:
    s = Plant(model).step(_motoring_demand(model, 5000.0), None, None)
    assert s.fallback and s.moved_w == 0.0 and s.reason == "no command"
