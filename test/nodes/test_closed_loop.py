"""The ROS closed loop in one process reproduces the offline runner.

plant_sim_node and em_node share one SingleThreadedExecutor on the test's context. Both
sides call the very step functions simulate() calls, on float64s the messages carry
unchanged, so the trajectory must be bit-identical, not just close.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rclpy.parameter import Parameter

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy
from hev_em.strategy.modes import ModeSet

REL_TOL = 1e-9


def _run(
    context: Any, executor: Any, em: dict[str, Any], plant: dict[str, Any], timeout_s: float
) -> Any:
    from hev_em.nodes.em_node import EmNode
    from hev_em_sim.plant_sim_node import PlantSimNode

    em_node = EmNode(
        context=context, parameter_overrides=[Parameter(k, value=v) for k, v in em.items()]
    )
    plant_node = PlantSimNode(
        context=context, parameter_overrides=[Parameter(k, value=v) for k, v in plant.items()]
    )
    executor.add_node(em_node)
    executor.add_node(plant_node)
    executor.spin_until_future_complete(plant_node.finished, timeout_sec=timeout_s)
    assert plant_node.finished.done(), f"closed loop did not finish in {timeout_s} s"
    return plant_node


@pytest.mark.parametrize(
    ("strategy", "modes"),
    [("ecms-pi", "all"), ("ecms", "all"), ("baseline", "all"), ("ecms", "MA,C")],
)
def test_lockstep_nedc_equals_offline(
    rclpy_context: Any,
    executor: Any,
    model: ParallelHybrid,
    nedc_demand: Any,
    strategy: str,
    modes: str,
    record_property: Any,
) -> None:
    plant = _run(
        rclpy_context, executor, {"strategy": strategy, "modes": modes}, {"cycle": "nedc"}, 60.0
    )
    offline = simulate(
        model, nedc_demand, make_strategy(model, strategy, None, ModeSet.parse(modes))
    )
    ros = plant.summary()
    assert ros["steps"] == nedc_demand.n_steps == 1180
    assert ros["fallbacks"] == 0 and ros["stale_commands"] == 0
    fuel_rel = abs(ros["fuel_total_g"] - offline.fuel_g) / offline.fuel_g
    soe_rel = abs(ros["soe_end"] - offline.e_s_end_j / offline.e_cap_j) / ros["soe_end"]
    assert fuel_rel <= REL_TOL and soe_rel <= REL_TOL
    bit_identical = ros["fuel_total_g"] == offline.fuel_g and ros["e_s_end_j"] == offline.e_s_end_j
    record_property("bit_identical", bit_identical)
    print(f"{strategy}/{modes}: fuel {ros['fuel_total_g']!r} g, bit-identical: {bit_identical}")
    # Every step, not only the totals: the same floats in the same order.
    states = plant.states
    for column, values in (
        ("fuel_total_g", [s.fuel_total_g for s in states]),
        ("e_s_j", [s.e_s_j for s in states]),
        ("p_em_w", [s.flow.p_em_w for s in states]),
        ("mode", [int(s.mode) for s in states]),
    ):
        np.testing.assert_array_equal(np.array(values), offline[column], err_msg=column)


def test_realtime_short_cycle_meets_every_deadline(
    rclpy_context: Any, executor: Any, model: ParallelHybrid, short_cycle_csv: Any
) -> None:
    """Realtime at 10x: 100 ms per step is ample for an in-process answer; same result."""
    plant = _run(
        rclpy_context,
        executor,
        {"strategy": "ecms-pi"},
        {"cycle": str(short_cycle_csv), "mode": "realtime", "rate_factor": 10.0},
        30.0,
    )
    demand = demand_series(model.vehicle, load_cycle(str(short_cycle_csv)))
    offline = simulate(model, demand, make_strategy(model, "ecms-pi"))
    ros = plant.summary()
    assert ros["steps"] == demand.n_steps
    assert ros["fallbacks"] == 0, [s.reason for s in plant.states if s.fallback]
    assert ros["fuel_total_g"] == offline.fuel_g
    assert ros["e_s_end_j"] == offline.e_s_end_j
    assert plant.loop_wall_s >= 0.9 * demand.n_steps * 0.1  # it really paced itself


@pytest.mark.parametrize("car", ["s_hev", "sp_hev", "p2_hev"])
def test_lockstep_other_topologies_carry_both_mg_set_points(
    rclpy_context: Any, executor: Any, car: str, tmp_path: Any
) -> None:
    """S-HEV (generator + traction motor), S/P-HEV (MG1 + MG2) and the P2 layout with a
    lossy gearbox over the real nodes on NEDC: p_em1/p_em2 cross the messages unchanged and
    the loop equals simulate()."""
    import yaml
    from topologies.cases import PROFILES, profile_vehicle

    from hev_em.model.factory import make_topology

    vehicle = profile_vehicle(PROFILES[car])
    path = tmp_path / f"{car}.yaml"  # the vehicle file the nodes load, overrides included
    path.write_text(yaml.safe_dump(vehicle.model_dump(mode="json")), encoding="utf-8")
    plant = _run(rclpy_context, executor, {"vehicle": str(path)}, {"vehicle": str(path)}, 180.0)
    model = make_topology(vehicle)
    offline = simulate(
        model, demand_series(vehicle, load_cycle("nedc")), make_strategy(model, "ecms-pi")
    )
    ros = plant.summary()
    assert ros["fallbacks"] == 0
    assert ros["fuel_total_g"] == offline.fuel_g
    assert ros["e_s_end_j"] == offline.e_s_end_j


def test_lockstep_mismatched_car_equals_simulate_with_controller_vehicle(
    rclpy_context: Any, executor: Any, tmp_path: Any
) -> None:
    """em_node on the nominal P-HEV drives a heavier, worn car with a smaller battery and is
    told a biased, noisy SOE: the loop equals simulate(car, controller, sensor), bit for bit,
    and mismatch alone causes clamps, never a fallback (docs/model_mismatch.md)."""
    import yaml

    from hev_em.model.factory import make_topology
    from hev_em.model.overrides import with_overrides
    from hev_em.model.params import load_vehicle
    from hev_em.share import default_vehicle_path
    from hev_em.sim.sensor import SoeSensor

    nominal = load_vehicle(default_vehicle_path())
    worn = {
        "chassis.mass_kg": 1700.0,
        "battery.eta_bat": 0.80,
        "battery.e_cap_j": 1.8e6,
        "motor_generator.eta_mm": 0.76,
        "motor_generator.eta_gm": 0.76,
    }
    car = with_overrides(nominal, worn, "p_hev_worn")
    car_file = tmp_path / "worn.yaml"
    car_file.write_text(yaml.safe_dump(car.model_dump()), encoding="utf-8")
    sensor = SoeSensor(0.01, 0.003, 7)
    plant = _run(
        rclpy_context,
        executor,
        {"vehicle": str(default_vehicle_path())},
        {
            "vehicle": str(car_file),
            "soe_bias": sensor.bias,
            "soe_noise_sigma": sensor.sigma,
            "soe_noise_seed": sensor.seed,
        },
        60.0,
    )
    car_model, ctrl = make_topology(car), make_topology(nominal)
    offline = simulate(
        car_model,
        demand_series(car, load_cycle("nedc")),
        make_strategy(ctrl, "ecms-pi"),
        sensor=sensor,
        controller_e_cap_j=ctrl.battery.e_cap_j,
    )
    ros = plant.summary()
    assert ros["fallbacks"] == 0 and offline.summary()["fallback_steps"] == 0
    assert ros["clamps"] == offline.summary()["clamped_steps"] > 0
    assert ros["fuel_total_g"] == offline.fuel_g
    assert ros["e_s_end_j"] == offline.e_s_end_j
