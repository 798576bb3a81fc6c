"""plant_sim_node never stops: no em_node, stale or non-finite commands all get the fallback."""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.nodes import topics
from hev_em.sim.plant import Plant
from hev_em_msgs.msg import DriveDemand, EmCommand, PlantState


def _plant(context: Any, cycle: str, **extra: Any) -> Any:
    from hev_em_sim.plant_sim_node import PlantSimNode

    values = {"cycle": cycle, "command_timeout_s": 0.01, "start_timeout_s": 0.2, **extra}
    return PlantSimNode(
        context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()]
    )


def _listener(context: Any) -> tuple[Node, list[PlantState], list[DiagnosticStatus]]:
    node = Node("test_plant_listener", context=context)
    states: list[PlantState] = []
    diags: list[DiagnosticStatus] = []
    node.create_subscription(PlantState, topics.PLANT_STATE, states.append, topics.HEV_QOS)
    node.create_subscription(
        DiagnosticArray,
        topics.DIAGNOSTICS,
        lambda m: diags.extend(s for s in m.status if s.name == "/plant_sim_node"),
        topics.DIAGNOSTICS_QOS,
    )
    return node, states, diags


def test_without_em_node_every_step_falls_back(
    rclpy_context: Any,
    executor: Any,
    spin_until: Any,
    model: ParallelHybrid,
    short_cycle_csv: Any,
) -> None:
    listener, states, diags = _listener(rclpy_context)
    executor.add_node(listener)
    plant = _plant(rclpy_context, str(short_cycle_csv))
    executor.add_node(plant)
    executor.spin_until_future_complete(plant.finished, timeout_sec=30.0)
    assert plant.finished.done()

    demand = demand_series(model.vehicle, load_cycle(str(short_cycle_csv)))
    n = demand.n_steps
    assert spin_until(executor, lambda: len(states) == n and bool(diags), 10.0)
    assert all(s.fallback_used and "timeout" in s.fallback_reason for s in states)
    assert all(s.mode == EmCommand.MODE_FALLBACK and s.engine_on for s in states)
    assert [s.step for s in states] == list(range(n))
    # The fallback is Plant.step(d, None, None), exactly.
    ref = Plant(model)
    for d in demand.steps():
        ref.step(d, None, None)
    assert states[-1].fuel_total_g == ref.fuel_total_g
    assert states[-1].e_s_j == ref.e_s_j
    last = diags[-1]
    assert last.level == DiagnosticStatus.ERROR  # every step fell back: a storm
    assert "storm" in last.message
    values = {kv.key: kv.value for kv in last.values}
    assert values["fallbacks"] == str(n) and values["timeouts"] == str(n)
    assert str(n) in last.message


def test_stale_and_non_finite_commands_fall_back(
    rclpy_context: Any, executor: Any, model: ParallelHybrid, short_cycle_csv: Any
) -> None:
    """A fake controller: step k % 3 == 0 a NaN P_em, 1 the wrong step, 2 a valid command.
    The valid one must arrive inside command_timeout_s, so the timeout is a quarter second
    (the other tests' 10 ms is missed by a loaded machine's executor)."""
    fake = Node("fake_em", context=rclpy_context)
    pub = fake.create_publisher(EmCommand, topics.EM_COMMAND, topics.HEV_QOS)

    def answer(d: DriveDemand) -> None:
        cmd = EmCommand(step=d.step, engine_on=True, p_em_w=model.mg.mech_from_elec(d.p_l_w))
        cmd.header.stamp = d.header.stamp
        if d.step % 3 == 0:
            cmd.p_em_w = math.nan
        elif d.step % 3 == 1:
            cmd.step = d.step + 1
        pub.publish(cmd)

    fake.create_subscription(DriveDemand, topics.DRIVE_DEMAND, answer, topics.HEV_QOS)
    executor.add_node(fake)
    plant = _plant(
        rclpy_context, str(short_cycle_csv), start_timeout_s=10.0, command_timeout_s=0.25
    )
    executor.add_node(plant)
    executor.spin_until_future_complete(plant.finished, timeout_sec=60.0)
    assert plant.finished.done()

    for s in plant.states:
        kind = s.step % 3
        assert s.fallback == (kind != 2), (s.step, s.reason)
        if kind == 0:
            assert s.reason == "non-finite command"
        elif kind == 1:
            assert "timeout" in s.reason
    n = len(plant.states)
    assert plant.stale_commands == len([k for k in range(n) if k % 3 == 1])
    assert plant.timeouts == plant.stale_commands
