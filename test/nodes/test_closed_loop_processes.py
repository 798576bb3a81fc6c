"""The lockstep closed loop with each node in its own process, over DDS (loopback).

The installed executables are started as ``ros2 run`` would; the test only listens on
/hev/plant_state (and on /hev/drive_demand, so the plant waits for it too before step 0).
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node
from ros_fixtures import ros_params

from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.nodes import topics
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy
from hev_em_msgs.msg import DriveDemand, PlantState

REL_TOL = 1e-9


def test_nedc_over_dds_equals_offline(
    rclpy_context: Any,
    executor: Any,
    processes: Any,
    model: ParallelHybrid,
    nedc_demand: Any,
    spin_until: Any,
) -> None:
    listener = Node("test_listener", context=rclpy_context)
    states: dict[int, PlantState] = {}
    listener.create_subscription(
        PlantState, topics.PLANT_STATE, lambda m: states.__setitem__(m.step, m), topics.HEV_QOS
    )
    listener.create_subscription(DriveDemand, topics.DRIVE_DEMAND, lambda m: None, topics.HEV_QOS)
    executor.add_node(listener)

    em = processes("em_node", "-p", "strategy:=ecms-pi", "-p", "stale_timeout_s:=30.0")
    plant = processes(
        "plant_sim_node",
        # start_delay_s: the listener's PlantState reader may match after its DriveDemand
        # reader, which is what min_subscribers counts (README, "Limits measured")
        *ros_params(cycle="nedc", min_subscribers=2, start_timeout_s=30.0, start_delay_s=1.0),
    )
    n = nedc_demand.n_steps
    assert spin_until(executor, lambda: plant.poll() is not None and (n - 1) in states, 120.0), (
        f"plant rc {plant.poll()}, {len(states)} states"
    )
    _, plant_err = plant.communicate(timeout=10)
    assert plant.returncode == 0, plant_err
    assert "Traceback" not in plant_err

    final = states[n - 1]
    offline = simulate(model, nedc_demand, make_strategy(model, "ecms-pi"))
    assert abs(final.fuel_total_g - offline.fuel_g) / offline.fuel_g <= REL_TOL
    soe_offline = offline.e_s_end_j / offline.e_cap_j
    assert abs(final.soe - soe_offline) / soe_offline <= REL_TOL
    assert final.fuel_total_g == offline.fuel_g and final.e_s_j == offline.e_s_end_j
    assert not any(s.fallback_used for s in states.values()), "a command was late or lost"
    assert len(states) == n

    em.send_signal(2)  # SIGINT: a clean exit, no traceback
    t0 = time.monotonic()
    _, em_err = em.communicate(timeout=15)
    assert em.returncode == 0, em_err
    assert "Traceback" not in em_err
    assert time.monotonic() - t0 < 15.0
