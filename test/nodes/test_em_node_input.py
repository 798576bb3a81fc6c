"""em_node on bad input: a safe, in-limit command for every malformed message, counted on
/diagnostics, and never an exception; plus the stale-demand watchdog."""

from __future__ import annotations

import math
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter

from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.nodes import convert, topics
from hev_em.strategy.modes import Mode
from hev_em_msgs.msg import DriveDemand, EmCommand, StorageState


class _Peer:
    """The test's side of em_node: publishes demands and states, collects the answers."""

    def __init__(self, context: Any, executor: Any, spin_until: Any) -> None:
        self.node = Node("test_em_peer", context=context)
        self.executor, self.spin_until = executor, spin_until
        self.commands: list[EmCommand] = []
        self.diagnostics: list[DiagnosticStatus] = []
        self.demand_pub = self.node.create_publisher(
            DriveDemand, topics.DRIVE_DEMAND, topics.HEV_QOS
        )
        self.battery_pub = self.node.create_publisher(StorageState, topics.BATTERY, topics.HEV_QOS)
        self.node.create_subscription(
            EmCommand, topics.EM_COMMAND, self.commands.append, topics.HEV_QOS
        )
        self.node.create_subscription(
            DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, topics.DIAGNOSTICS_QOS
        )
        executor.add_node(self.node)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        self.diagnostics += [s for s in msg.status if s.name == "/em_node"]

    def wait_matched(self) -> None:
        assert self.spin_until(
            self.executor,
            lambda: (
                self.demand_pub.get_subscription_count() >= 1
                and self.battery_pub.get_subscription_count() >= 1
                and len(self.node.get_publishers_info_by_topic(topics.EM_COMMAND)) >= 1
            ),
            20.0,
        )

    def exchange(self, storage: StorageState | None, demand: DriveDemand) -> EmCommand:
        """Send one step and return em_node's answer to it."""
        n = len(self.commands)
        if storage is not None:
            self.battery_pub.publish(storage)
        self.demand_pub.publish(demand)
        assert self.spin_until(self.executor, lambda: len(self.commands) > n, 10.0), "no answer"
        assert len(self.commands) == n + 1
        return self.commands[-1]


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


@pytest.fixture
def peer(rclpy_context: Any, executor: Any, spin_until: Any) -> _Peer:
    from hev_em.nodes.em_node import EmNode

    em = EmNode(
        context=rclpy_context,
        parameter_overrides=[
            Parameter("strategy", value="ecms-pi"),
            Parameter("diagnostics_period_s", value=0.1),
            Parameter("stale_timeout_s", value=0.4),
        ],
    )
    executor.add_node(em)
    p = _Peer(rclpy_context, executor, spin_until)
    p.wait_matched()
    return p


def _assert_safe(cmd: EmCommand, model: ParallelHybrid, step: int) -> None:
    assert cmd.step == step
    assert cmd.mode == EmCommand.MODE_FALLBACK == int(Mode.FALLBACK)
    assert cmd.engine_on
    assert cmd.p_s_w == 0.0
    assert math.isfinite(cmd.p_em_w)
    assert model.mg.p_em_min_w <= cmd.p_em_w <= model.mg.p_em_max_w
    assert math.isfinite(cmd.lambda_gpj)


def test_malformed_input_gets_the_safe_command_and_is_counted(
    peer: _Peer, model: ParallelHybrid, nedc_demand: Any
) -> None:
    battery = model.battery
    e_s = model.vehicle.battery.soe0 * battery.e_cap_j

    def demand(k: int, **bad: float) -> DriveDemand:
        msg = convert.demand_to_msg(nedc_demand.at(k))
        for name, value in bad.items():
            setattr(msg, name, value)
        return msg

    def storage(k: int, **bad: float) -> StorageState:
        msg = convert.storage_to_msg(k, float(k), e_s, battery)
        for name, value in bad.items():
            setattr(msg, name, value)
        return msg

    cases = [
        (storage(0), demand(0, p_d_w=math.nan)),
        (storage(1), demand(1, speed_mps=math.inf)),
        (storage(2, soe=1.5), demand(2)),
        (storage(3, e_s_j=math.nan), demand(3)),
        (None, demand(5, p_l_w=-math.inf)),  # no StorageState needed to refuse it
        (storage(6, soe=-0.2), demand(6, dt_s=math.nan)),
    ]
    for st, dm in cases:
        _assert_safe(peer.exchange(st, dm), model, dm.step)

    good = peer.exchange(storage(40), demand(40))
    assert good.step == 40 and good.mode != EmCommand.MODE_FALLBACK
    late = peer.exchange(storage(20), demand(20))  # after 40: out of order
    _assert_safe(late, model, 20)
    # Counted: 6 bad cases + the out-of-order one. (Case 6 is a bad demand; its bad state
    # is counted too, so 8 rejected messages in all.)
    expected = 8
    assert peer.spin_until(
        peer.executor,
        lambda: (
            bool(peer.diagnostics)
            and _values(peer.diagnostics[-1]).get("rejected_messages") == str(expected)
        ),
        10.0,
    ), [_values(s) for s in peer.diagnostics[-1:]]
    values = _values(peer.diagnostics[-1])
    assert values["ticks"] == str(len(cases) + 2)
    assert values["mode_FALLBACK"] == str(len(cases) + 1)
    assert values["rejected_demand_invalid"] == "4"
    assert values["rejected_battery_invalid"] == "3"
    assert values["rejected_demand_out_of_order"] == "1"
    assert any(s.level == DiagnosticStatus.WARN for s in peer.diagnostics)


def test_watchdog_reports_stale_when_demands_stop(
    peer: _Peer, model: ParallelHybrid, nedc_demand
) -> None:
    e_s = model.vehicle.battery.soe0 * model.battery.e_cap_j
    peer.exchange(
        convert.storage_to_msg(0, 0.0, e_s, model.battery),
        convert.demand_to_msg(nedc_demand.at(0)),
    )
    assert peer.spin_until(
        peer.executor,
        lambda: any(
            s.level == DiagnosticStatus.STALE and "stale" in s.message for s in peer.diagnostics
        ),
        5.0,
    )
    n = len(peer.diagnostics)
    peer.exchange(
        convert.storage_to_msg(1, 1.0, e_s, model.battery),
        convert.demand_to_msg(nedc_demand.at(1)),
    )
    assert peer.spin_until(
        peer.executor,
        lambda: any(s.level == DiagnosticStatus.OK for s in peer.diagnostics[n:]),
        5.0,
    ), "the warning did not clear when demands resumed"


def test_step_zero_again_is_a_new_run(peer: _Peer, model: ParallelHybrid, nedc_demand) -> None:
    """A restarted plant begins at step 0 again: em_node resets its strategy (the PI
    integrator) and answers as the first time, not as out of order."""
    e_s = model.vehicle.battery.soe0 * model.battery.e_cap_j

    def run() -> list[EmCommand]:
        answers = []
        for k in range(4):
            demand = convert.demand_to_msg(nedc_demand.at(70 + k))  # cruising: lambda varies
            demand.step = k
            storage = convert.storage_to_msg(k, float(k), e_s, model.battery)
            answers.append(peer.exchange(storage, demand))
        return answers

    first, second = run(), run()
    assert all(c.mode != EmCommand.MODE_FALLBACK for c in first + second)
    assert len({c.lambda_gpj for c in first}) > 1  # the integrator moves within a run
    assert [(c.step, c.lambda_gpj, c.p_em_w) for c in second] == [
        (c.step, c.lambda_gpj, c.p_em_w) for c in first
    ]


def test_a_storm_of_safe_answers_is_an_error(
    peer: _Peer, model: ParallelHybrid, nedc_demand
) -> None:
    """Ten of the last twenty steps answered with the safe command: ERROR, not WARN."""
    from hev_em.nodes.diagnostics import STORM_COUNT

    e_s = model.vehicle.battery.soe0 * model.battery.e_cap_j
    for k in range(STORM_COUNT):
        demand = convert.demand_to_msg(nedc_demand.at(k))
        demand.p_d_w = math.nan
        _assert_safe(
            peer.exchange(convert.storage_to_msg(k, float(k), e_s, model.battery), demand), model, k
        )
    assert peer.spin_until(
        peer.executor,
        lambda: any(
            s.level == DiagnosticStatus.ERROR and "storm" in s.message for s in peer.diagnostics
        ),
        10.0,
    ), [(s.level, s.message) for s in peer.diagnostics[-3:]]
