"""A controller whose model is not the car (docs/model_mismatch.md), on the three cars.

The nominal controller drives a heavier car with worn battery and MGs. The plant projects
what the car cannot follow onto what it can (clamps, with the MG power moved); it falls back
only where the controller that knows the car falls back too (a demand beyond the car), so
mismatch alone causes no fallback.
"""

from __future__ import annotations

import numpy as np
import pytest

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.overrides import get_value, with_overrides
from hev_em.model.params import VehicleParams
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

MG_SECTIONS = ("motor_generator", "generator", "mg2")


def worn(v: VehicleParams) -> VehicleParams:
    """The issue's car: +17 % mass, the battery 5 points and every MG 4 points worse."""
    overrides = {"chassis.mass_kg": 1.17 * v.chassis.mass_kg}
    overrides["battery.eta_bat"] = v.battery.eta_bat - 0.05
    for section in MG_SECTIONS:
        if getattr(v, section) is not None:
            for key in (f"{section}.eta_mm", f"{section}.eta_gm"):
                overrides[key] = get_value(v, key) - 0.04
    return with_overrides(v, overrides, f"{v.name} (worn)")


def _run(car: VehicleParams, controller: Topology, cycle: str) -> Run:
    model = make_topology(car)
    law = make_strategy(controller, "ecms-pi")
    demand = demand_series(car, load_cycle(cycle))
    return simulate(model, demand, law, controller_e_cap_j=controller.battery.e_cap_j)


@pytest.mark.parametrize("cycle", ["nedc", "wltc3b"])
def test_mismatch_alone_causes_clamps_not_fallbacks(topology: Topology, cycle: str) -> None:
    car = worn(topology.vehicle)
    mismatched = _run(car, topology, cycle)
    known = _run(car, make_topology(car), cycle)
    fell = mismatched["fallback"] > 0
    assert not np.any(fell & ~(known["fallback"] > 0)), np.flatnonzero(fell)
    moved = mismatched["p_moved_w"]
    clamped = mismatched["clamped"] > 0
    assert np.all(moved >= 0.0) and np.all(moved[~clamped] == 0.0)
    lo, hi = car.battery.soe_min, car.battery.soe_max
    assert np.all((mismatched["soe"] >= lo - 1e-9) & (mismatched["soe"] <= hi + 1e-9))
    s = mismatched.summary()
    assert s["clamp_moved_energy_j"] == pytest.approx(float(np.sum(moved * mismatched.dt_s())))


def test_matched_controller_moves_nothing(topology: Topology) -> None:
    run = _run(topology.vehicle, topology, "nedc")
    assert run.summary()["clamp_moved_energy_j"] == 0.0
