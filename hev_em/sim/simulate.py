"""The offline runner: plant step and strategy step in a loop over a cycle.

The ROS closed loop calls the very same two step functions, one per node. The strategy may
carry a model of another car than the plant's (``--controller-vehicle``); it reads the
battery through the BMS sensor (sim/sensor.py) as em_node reads StorageState.
"""

from __future__ import annotations

from operator import attrgetter
from typing import Any

import numpy as np
import numpy.typing as npt

from hev_em.model.demand import Demand, DemandSeries
from hev_em.model.topology import Topology
from hev_em.sim.plant import Plant, PlantStep
from hev_em.sim.run import COLUMNS, Run, speed_deficit_mps
from hev_em.sim.sensor import SoeSensor
from hev_em.strategy.controller import Strategy
from hev_em.strategy.soe_reading import controller_e_s_j

FloatArray = npt.NDArray[np.float64]


def simulate(
    model: Topology,
    demand: DemandSeries,
    strategy: Strategy,
    soe0: float | None = None,
    extra: dict[str, Any] | None = None,
    sensor: SoeSensor | None = None,
    controller_e_cap_j: float | None = None,
) -> Run:
    """Run `strategy` over the whole demand series; returns every signal.

    ``controller_e_cap_j`` is the capacity of the strategy's model (default: the car's).
    """
    plant = Plant(model, soe0)
    strategy.reset()
    sensor = sensor or SoeSensor()
    e_cap = model.battery.e_cap_j
    e_cap_ctrl = e_cap if controller_e_cap_j is None else controller_e_cap_j
    soe_of, read, decide, apply = model.battery.soe, sensor.read_e_s_j, strategy.step, plant.step
    demands = demand.steps()
    steps: list[PlantStep] = []
    lambdas: list[float] = []
    for d in demands:
        e_s_rx = read(d.step, plant.e_s_j, e_cap)
        e_s = controller_e_s_j(e_s_rx, soe_of(e_s_rx), e_cap, e_cap_ctrl)
        cmd = decide(d, e_s, plant.engine)
        steps.append(apply(d, cmd.engine_on, cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w))
        lambdas.append(cmd.lambda_gpj)
    signals = _signals(demands, steps, lambdas)
    v = model.vehicle
    signals["v_short_mps"] = speed_deficit_mps(
        signals["p_short_w"],
        signals["v_mps"],
        np.diff(signals["t_s"], prepend=0.0),
        v.chassis.mass_kg,
    )
    return Run(
        demand.cycle_name,
        strategy.name,
        v.name,
        model.battery.e_cap_j,
        plant.e_s0_j,
        v.engine.fuel_density_gpl,
        signals,
        {"engine_min_time_breaks": plant.broken_steps, **(extra or {})},
    )


#: Where each column of COLUMNS comes from: the step's Demand, its PlantStep or its PowerFlow.
_FROM_DEMAND = {
    "step": "step", "v_mps": "speed_mps", "a_mps2": "accel_mps2", "gear": "gear", "p_d_w": "p_d_w"
}  # fmt: skip
_FROM_STEP = ("t_s", "soe", "e_s_j", "mode", "fuel_total_g", "clamped", "fallback")


def _signals(
    demands: list[Demand], steps: list[PlantStep], lambdas: list[float]
) -> dict[str, FloatArray]:
    """The run's columns, built column by column (float64; flags and enums as numbers)."""
    n = len(steps)
    flows = list(map(attrgetter("flow"), steps))

    def column(objs: list[Any], name: str) -> FloatArray:
        return np.fromiter(map(attrgetter(name), objs), dtype=np.float64, count=n)

    out: dict[str, FloatArray] = {}
    for name in COLUMNS:
        if name in _FROM_DEMAND:
            out[name] = column(demands, _FROM_DEMAND[name])
        elif name in _FROM_STEP:
            out[name] = column(steps, name)
        elif name == "lambda_gpj":
            out[name] = np.array(lambdas, dtype=np.float64).reshape(n)
        else:  # the PowerFlow's field of that name
            out[name] = column(flows, name)
    out["p_short_w"] = column(steps, "shortfall_w")
    out["p_moved_w"] = column(steps, "moved_w")
    out["engine_held"] = column(steps, "engine_held")
    return out
