"""Faults in the running graph, each node in its own process (as ros2 run starts them).

- em_node is SIGKILLed in the middle of a lockstep NEDC run and started again: the plant
  falls back for exactly the steps without a controller, keeps going, and is back under
  closed-loop control once em_node is; mcap_logger_node's recording shows every step. The
  engine keeps its minimum on/off times over the whole run: the restarted em_node gets the
  engine's real state in StorageState and never needs the plant to hold it.
- plant_sim_node is SIGKILLed: em_node keeps running and reports the stale input on
  /diagnostics; a new plant run (step 0 again) is answered as a new run, with no fallback.
"""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from file_makers import write_cycle_csv
from rclpy.node import Node
from reliability_helpers import load_bench
from ros_fixtures import ros_params

from hev_em.bag import BagReader
from hev_em.model.engine_state import StartRules
from hev_em.model.params import load_vehicle
from hev_em.nodes import topics
from hev_em.share import default_vehicle_path
from hev_em_msgs.msg import DriveDemand, EmCommand, PlantState

NEDC_STEPS = 1180
KILL_AT = 300  # em_node dies once the plant has passed this step
COMMAND_TIMEOUT_S = 0.5  # the plant's wait for a command before its fallback
#: The plant starts once em_node and min_subscribers readers of /hev/drive_demand are
#: matched; the other topics of a process may match a little later, and a late-joining
#: transient-local reader is not guaranteed its history under Fast DDS (eProsima/Fast-DDS
#: issue 3822): without this delay a loaded machine lost a recording's first steps, and a
#: restarted plant met the old run's commands while stepping. The wait lets every match end.
START_DELAY_S = 1.0


class _Listener:
    """The test's view of the graph: PlantState steps and the em_node's diagnostics."""

    def __init__(self, context: Any, executor: Any) -> None:
        self.node = Node("test_fault_listener", context=context)
        self.states: list[PlantState] = []
        self.em_status: list[DiagnosticStatus] = []
        self.node.create_subscription(
            PlantState, topics.PLANT_STATE, self.states.append, topics.HEV_QOS
        )
        self.node.create_subscription(
            DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, topics.DIAGNOSTICS_QOS
        )
        # A reader of the demands too, so the plant (min_subscribers) waits for this node.
        self.node.create_subscription(
            DriveDemand, topics.DRIVE_DEMAND, lambda _msg: None, topics.HEV_QOS
        )
        executor.add_node(self.node)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        self.em_status += [s for s in msg.status if s.name == "/em_node"]

    def last_step(self) -> int:
        return max((s.step for s in self.states), default=-1)


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_em_node_killed_and_restarted_mid_run(
    rclpy_context: Any, executor: Any, spin_until: Any, spawn: Any, tmp_path: Path
) -> None:
    bag = tmp_path / "run.mcap"
    listener = _Listener(rclpy_context, executor)
    # The logger process asks for the /hev history (the plant and em_node offer it): with the
    # default volatile readers a loaded machine lost 0, 121 and 70 PlantStates of this run (three
    # runs of three), with transient-local none (README, "Limits measured").
    tl = [
        a
        for t in topics.CLOSED_LOOP
        for a in (
            "-p",
            f"qos_overrides.{topics.resolved(t)}.subscription.durability:=transient_local",
        )
    ]
    logger = spawn("mcap_logger_node", "-p", f"path:={bag}", *tl)
    em = spawn("em_node", "-p", "stale_timeout_s:=30.0")
    plant = spawn(
        "plant_sim_node",
        "-p",
        "cycle:=nedc",
        "-p",
        f"command_timeout_s:={COMMAND_TIMEOUT_S}",
        "-p",
        "min_subscribers:=3",  # em_node, the logger and this test
        "-p",
        "start_timeout_s:=60.0",
        "-p",
        f"start_delay_s:={START_DELAY_S}",
    )
    assert spin_until(executor, lambda: listener.last_step() >= KILL_AT, 90.0), (
        plant.stderr(),
        em.stderr(),
    )
    em.signal(signal.SIGKILL)
    assert em.wait(10.0) == -signal.SIGKILL
    seen_at_kill = listener.last_step()
    em2 = spawn("em_node", "-p", "stale_timeout_s:=30.0")

    assert spin_until(executor, lambda: not plant.alive(), 120.0), plant.stderr()
    assert plant.wait() == 0, plant.stderr()
    assert spin_until(executor, lambda: listener.last_step() == NEDC_STEPS - 1, 10.0)
    load_bench().wait_quiescent(logger.pid)  # the logger has taken what it was sent
    assert logger.stop() == 0, logger.stderr()
    assert em2.stop() == 0, em2.stderr()
    for proc in (logger, em2, plant):
        assert "Traceback" not in proc.stderr(), proc.stderr()

    reader = BagReader(bag)
    assert not reader.truncated
    states = [m.msg for m in reader.messages([topics.resolved(topics.PLANT_STATE)])]
    assert [s.step for s in states] == list(range(NEDC_STEPS)), "a step is missing in the log"
    demands = [m.msg.step for m in reader.messages([topics.resolved(topics.DRIVE_DEMAND)])]
    assert demands == list(range(NEDC_STEPS))
    gap = [s.step for s in states if s.fallback_used]
    assert gap, "no step fell back while em_node was down"
    assert gap == list(range(gap[0], gap[-1] + 1)), f"fallbacks outside one gap: {gap}"
    assert seen_at_kill < gap[0] and gap[-1] < NEDC_STEPS - 1
    assert all("timeout" in states[k].fallback_reason for k in gap)
    assert all(states[k].mode == EmCommand.MODE_FALLBACK for k in gap)
    # Outside the gap every step applied a controller's command for that very step (the
    # plant applies only the command of the step it awaits; PlantState says it did).
    closed = [s.step for s in states if not s.fallback_used]
    assert len(closed) == NEDC_STEPS - len(gap) and closed[-1] == NEDC_STEPS - 1
    assert all(states[k].mode != EmCommand.MODE_FALLBACK for k in closed)
    # The commands are in the log too, but for the restarted em_node's first ones: the
    # logger records a new writer only once it has discovered it, and transient-local
    # brings back just the last 100 (lockstep runs some 500 steps/s).
    # The killed em_node's last command may reach the plant and not the logger: SIGKILL
    # ends the writer before DDS resends a sample one reader missed. All before it are in.
    logged = {m.msg.step for m in reader.messages([topics.resolved(topics.EM_COMMAND)])}
    assert {k for k in closed if k < gap[0] - 1} <= logged
    after = [k for k in closed if k > gap[-1]]
    unlogged = [k for k in after if k not in logged]
    assert unlogged == after[: len(unlogged)], "a command is missing later than the restart"
    assert len(unlogged) < len(after)
    # Minimum times (the default vehicle's) across the kill and the restart: every whole
    # on- and off-period lasts them (1 s steps); the new em_node never asks for a switch
    # inside one (no step after the gap is held by the plant).
    rules = StartRules.of(load_vehicle(default_vehicle_path()).engine)
    assert rules.min_on_s > 0.0 and rules.min_off_s > 0.0
    on = [bool(s.engine_on) for s in states]
    edges = [k for k in range(1, NEDC_STEPS) if on[k] != on[k - 1]]
    for a, b in zip(edges, edges[1:], strict=False):
        least = rules.min_on_s if on[a] else rules.min_off_s
        assert b - a >= least, f"{'on' if on[a] else 'off'} for {b - a} s from step {a}"
    assert not any(states[k].engine_held for k in after), "the new em_node broke a minimum"
    assert states[-1].engine_starts == sum(
        1 for k in range(NEDC_STEPS) if on[k] and (k == 0 or not on[k - 1])
    )
    print(
        f"\nem_node killed after step {seen_at_kill}; fallback steps {gap[0]}..{gap[-1]} "
        f"({len(gap)} x {COMMAND_TIMEOUT_S} s timeout), closed loop again from {gap[-1] + 1}; "
        f"{len(unlogged)} commands of the new em_node before the logger matched it"
    )


def test_plant_killed_em_node_reports_stale_input(
    rclpy_context: Any, executor: Any, spin_until: Any, spawn: Any, tmp_path: Path
) -> None:
    listener = _Listener(rclpy_context, executor)
    em = spawn("em_node", "-p", "stale_timeout_s:=0.5", "-p", "diagnostics_period_s:=0.2")
    plant = spawn(  # min_subscribers: em_node and this test
        "plant_sim_node",
        *ros_params(
            cycle="nedc", min_subscribers=2, start_timeout_s=60.0, start_delay_s=START_DELAY_S
        ),
    )
    assert spin_until(executor, lambda: listener.last_step() >= 200, 90.0), plant.stderr()
    plant.signal(signal.SIGKILL)
    assert plant.wait(10.0) == -signal.SIGKILL
    n_before = len(listener.em_status)

    def stale() -> bool:
        return any(
            s.level == DiagnosticStatus.STALE and "stale" in s.message
            for s in listener.em_status[n_before:]
        )

    assert spin_until(executor, stale, 15.0), [s.message for s in listener.em_status[-3:]]
    assert em.alive(), em.stderr()
    status = next(s for s in listener.em_status[n_before:] if "stale" in s.message)
    assert int(_values(status)["last_step"]) >= 200
    assert "no /hev/drive_demand" in em.stderr()

    # A new plant starts at step 0: a new run for em_node, closed loop from the first step.
    listener.states.clear()
    short = write_cycle_csv(tmp_path / "short.csv", [0.0, 2.0, 4.0, 6.0, 6.0, 3.0, 0.0, 0.0])
    plant2 = spawn(
        "plant_sim_node",
        "-p",
        f"cycle:={short}",
        "-p",
        "min_subscribers:=2",
        "-p",
        "start_timeout_s:=60.0",
        "-p",  # em_node's StorageState reader must match the new plant before step 0: the
        # plant counts DriveDemand readers only, and Fast DDS may not hand a late reader its
        # history (README, "Limits measured"), which left step 0 without a command
        "start_delay_s:=3.0",
        "-p",
        "command_timeout_s:=2.0",
    )
    assert spin_until(executor, lambda: not plant2.alive(), 60.0), plant2.stderr()
    assert plant2.wait() == 0, plant2.stderr()
    assert spin_until(executor, lambda: listener.last_step() == 6, 10.0)
    assert [s.step for s in listener.states] == list(range(7))
    fell_back = [(s.step, s.fallback_reason) for s in listener.states if s.fallback_used]
    assert not fell_back, (fell_back, plant2.stderr(), em.stderr()[-2000:])
    assert "step 0 again: a new run" in em.stderr()
    assert spin_until(
        executor, lambda: any(_values(s)["last_step"] == "6" for s in listener.em_status), 5.0
    )
    assert em.stop() == 0, em.stderr()
    assert "Traceback" not in em.stderr()
