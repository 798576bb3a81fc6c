"""The offline runner: plant step and strategy step in a loop over a cycle.

The ROS closed loop calls the very same two step functions, one per node. The strategy may
carry a model of another car than the plant's (``--controller-vehicle``); it reads the
battery through the BMS sensor (sim/sensor.py) as em_node reads StorageState.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hev_em.model.demand import DemandSeries
from hev_em.model.topology import Topology
from hev_em.sim.plant import Plant
from hev_em.sim.run import COLUMNS, Run, speed_deficit_mps
from hev_em.sim.sensor import SoeSensor
from hev_em.strategy.controller import Strategy
from hev_em.strategy.soe_reading import controller_e_s_j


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
    rows = []
    short = []
    moved = []
    held = []
    for d in demand.steps():
        e_s_rx = sensor.read_e_s_j(d.step, plant.e_s_j, e_cap)
        e_s = controller_e_s_j(e_s_rx, model.battery.soe(e_s_rx), e_cap, e_cap_ctrl)
        cmd = strategy.step(d, e_s, plant.engine)
        s = plant.step(d, cmd.engine_on, cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w)
        f = s.flow
        short.append(s.shortfall_w)
        moved.append(s.moved_w)
        held.append(s.engine_held)
        rows.append(
            (
                d.step,
                s.t_s,
                d.speed_mps,
                d.accel_mps2,
                d.gear,
                d.p_d_w,
                f.p_em_w,
                f.p_m_w,
                f.p_e_w,
                f.p_b_w,
                f.p_s_w,
                f.p_brake_w,
                f.p_slip_w,
                f.omega_ice_radps,
                s.soe,
                s.e_s_j,
                f.engine_on,
                int(s.mode),
                f.fuel_rate_gps,
                s.fuel_total_g,
                cmd.lambda_gpj,
                s.clamped,
                s.fallback,
            )
        )
    table = np.array(rows, dtype=np.float64).reshape(-1, len(COLUMNS))
    signals = {c: table[:, i].copy() for i, c in enumerate(COLUMNS)}
    v = model.vehicle
    signals["p_short_w"] = np.array(short, dtype=np.float64)
    signals["p_moved_w"] = np.array(moved, dtype=np.float64)
    signals["engine_held"] = np.array(held, dtype=np.float64)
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
