"""The demand (10)-(13) of whole cycles: gears, clutch slip, the single reduction.

Balances and energy books of whole runs on every car: test/topologies/test_energy_books.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from topologies.cases import car_demand, car_model

from hev_em.cycles import load_cycle
from hev_em.model.demand import DemandSeries, demand_series
from hev_em.model.params import VehicleParams


def test_demand_of_nedc(nedc_demand: DemandSeries, vehicle: VehicleParams) -> None:
    d = nedc_demand
    assert d.n_steps == 1180
    assert d.distance_m == pytest.approx(11013.2, rel=1e-4)
    still = d.speed_mps == 0.0
    assert np.all(d.gear[still] == 0) and np.all(d.p_d_w[still] == 0.0)
    # Launch in first gear slips below idle; the engine speed never falls below idle.
    assert np.any(d.clutch_slipping)
    assert np.all(d.omega_d_radps[d.clutch_slipping] < vehicle.engine.idle_speed_radps)
    assert np.all(d.omega_ice_radps >= vehicle.engine.idle_speed_radps)
    assert np.all((d.gear > 0) | (d.p_d_w <= 0.0))  # no propulsion in neutral


def test_speed_rule_gears_for_cycles_without_schedule(vehicle: VehicleParams) -> None:
    d = demand_series(vehicle, load_cycle("hwfet"))
    moving = d.speed_mps > 0.5
    assert set(np.unique(d.gear[moving]).tolist()) <= {1, 2, 3, 4, 5}
    assert np.max(d.gear) == 5
    top = d.omega_d_radps[moving]
    assert np.max(top) < 630.0  # never beyond 6000 rpm


@pytest.mark.parametrize("car", ["s_hev", "sp_hev"])
def test_single_reduction_ignores_the_gear_schedule(car: str) -> None:
    """NEDC brings its own gear schedule; eq. (11) with one fixed reduction has no gears."""
    d, vehicle = car_demand(car, "nedc"), car_model(car).vehicle
    moving = d.speed_mps > 0.0
    assert np.all(d.gear[moving] == 1) and np.all(d.gear[~moving] == 0)
    ch, tr = vehicle.chassis, vehicle.transmission
    np.testing.assert_allclose(d.omega_d_radps, tr.final_drive / ch.wheel_radius_m * d.speed_mps)
    np.testing.assert_allclose(d.tau_d_nm * d.omega_d_radps, d.p_d_w, rtol=1e-12, atol=1e-9)
