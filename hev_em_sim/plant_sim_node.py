"""ROS 2 node plant_sim_node: the hybrid-vehicle plant simulator.

Each step k it publishes /clock, hev/battery (E_s at the start of step k) and
hev/drive_demand, takes the hev/em_command of step k, applies it with the core
``Plant.step`` and publishes hev/plant_state (relative names: ``__ns:=/car1`` moves them to
/car1/hev/...; a second vehicle in the graph remaps ``/clock:=/car1/clock`` too). A
command that is missing, late, for another step (stale, ignored) or non-finite never stops
the plant: it applies the safe fallback ``Plant.step(d, None, None)`` and says why in
PlantState and on /diagnostics.

Timing (``mode``):
  lockstep  step k+1 starts in the callback of command k, so a run is deterministic and as
            fast as the executor; a one-shot timer of ``command_timeout_s`` (wall time) stands
            in for a command that does not come. Nothing spins: the executor waits.
  realtime  a wall timer ticks every dt / ``rate_factor``; the command of step k must arrive
            before the next tick (its deadline).

Before step 0 the node waits (up to ``start_timeout_s``) until ``min_subscribers`` readers
of hev/drive_demand (em_node, a recorder, ...) and a writer of /hev/em_command are
matched (none with ``min_subscribers`` 0), then
``start_delay_s``. At the end it publishes the final /clock and StorageState (step n) and,
with ``exit_at_end``, the executable exits.

/diagnostics: WARN once a step fell back or was clamped, ERROR during a storm (most of the
last steps) or on an incompatible QoS; with use_sim_time stamped with the simulation time
of the current step (the time the node publishes on /clock).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from hev_em.cycles import CycleError, load_cycle
from hev_em.model.demand import Demand, demand_series
from hev_em.nodes import convert, diagnostics, topics
from hev_em.nodes.node_params import NodeConfigError, declare_params, node_main
from hev_em.nodes.param_table import DIAGNOSTICS_PERIOD, VEHICLE, FromVehicle, Param, ParamTable
from hev_em.sim.plant import Plant, PlantStep
from hev_em.sim.sensor import MAX_BIAS, MAX_SIGMA, SoeSensor
from hev_em_msgs.msg import EmCommand

NODE_NAME = "plant_sim_node"
MODES = ("lockstep", "realtime")
#: How often the node looks for its peers before step 0 [s].
_MATCH_POLL_S = 0.02


PARAMS = ParamTable(
    NODE_NAME,
    "Plant simulator: steps the hybrid vehicle along a drive cycle, publishes "
    "hev/drive_demand, hev/battery, hev/plant_state and /clock, and applies the "
    "hev/em_command of each step (with a safe fallback if it is missing or invalid).",
    (
        VEHICLE,
        Param(
            "cycle",
            str,
            "nedc",
            "bundled name (nedc, wltc3b, udds, ftp75, hwfet, us06), cycle CSV or cycle bag",
        ),
        Param("mode", str, "lockstep", "timing of the steps", choices=MODES),
        Param(
            "command_timeout_s",
            float,
            1.0,
            "lockstep: wall time to wait for a step's command before the fallback [s]",
            (1e-4, 3600.0),
        ),
        Param(
            "rate_factor",
            float,
            1.0,
            "realtime: simulated seconds per wall second [-]",
            (0.01, 1000.0),
        ),
        Param(
            "start_timeout_s",
            float,
            10.0,
            "longest wait for em_node (and other readers) before step 0 [s]",
            (0.0, 3600.0),
        ),
        Param("start_delay_s", float, 0.0, "extra wait once the peers matched [s]", (0.0, 3600.0)),
        Param(
            "min_subscribers",
            int,
            1,
            "readers of hev/drive_demand to wait for before step 0 (2 with a recorder)",
            (0, 100),
        ),
        Param(
            "soe0", float, FromVehicle("battery.soe0"), "initial state of energy [-]", (0.0, 1.0)
        ),
        Param("soe_bias", float, 0.0, "bias of the SOE em_node is told [-]", (-MAX_BIAS, MAX_BIAS)),
        Param(
            "soe_noise_sigma",
            float,
            0.0,
            "standard deviation of the SOE noise em_node is told [-] (seeded per step)",
            (0.0, MAX_SIGMA),
        ),
        Param("soe_noise_seed", int, 0, "seed of the SOE noise", (0, 2**62)),
        Param(
            "exit_at_end",
            bool,
            True,
            "exit when the cycle ends (false: stay alive, e.g. for inspection)",
        ),
        DIAGNOSTICS_PERIOD,
    ),
)
__doc__ = PARAMS.docstring(__doc__)


class PlantSimNode(Node):
    """Publishes each step's demand, applies each step's command with Plant.step."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        params = declare_params(self, PARAMS)
        vehicle, self.model = params.vehicle, params.model
        cycle_name = params["cycle"]
        try:
            cycle = load_cycle(cycle_name)
        except CycleError as exc:
            raise NodeConfigError(f"parameter 'cycle': {exc}") from None
        self.mode = params["mode"]
        self.command_timeout_s = params["command_timeout_s"]
        rate_factor = params["rate_factor"]
        self.start_timeout_s = params["start_timeout_s"]
        start_delay_s = params["start_delay_s"]
        self.min_subscribers = params["min_subscribers"]
        soe0 = params["soe0"]
        self.sensor = SoeSensor(
            params["soe_bias"], params["soe_noise_sigma"], params["soe_noise_seed"]
        )
        self.exit_at_end = params["exit_at_end"]
        diag_period_s = params["diagnostics_period_s"]

        try:
            self.demand = demand_series(vehicle, cycle)
        except CycleError as exc:  # a gear the vehicle does not have
            raise NodeConfigError(f"parameter 'cycle': {exc}") from None
        self._steps: list[Demand] = self.demand.steps()
        if not self._steps:
            raise NodeConfigError(f"parameter 'cycle': {cycle_name!r} has no steps")
        self.plant = Plant(self.model, soe0)
        self.finished: Future = Future()
        self.states: list[PlantStep] = []  # every step, for callers in the same process
        self._k = -1  # the step whose command is awaited
        self._awaiting = False
        self._pending: EmCommand | None = None  # realtime: the command of step k so far
        self.fallbacks = 0
        self.clamps = 0
        self.stale_commands = 0
        self.timeouts = 0
        self._t_wall0 = 0.0
        self.loop_wall_s = math.nan

        self._storm = diagnostics.Storm()
        self.incidents = inc = topics.QosIncidents(self)
        self._clock_pub = topics.publisher(self, topics.CLOCK, inc)
        self._battery_pub = topics.publisher(self, topics.BATTERY, inc)
        self._demand_pub = topics.publisher(self, topics.DRIVE_DEMAND, inc)
        self._state_pub = topics.publisher(self, topics.PLANT_STATE, inc)
        self._diag_pub = topics.publisher(self, topics.DIAGNOSTICS, inc)
        self._cmd_sub = topics.subscription(self, topics.EM_COMMAND, self._on_command, inc)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._steady = steady
        self._timeout = self.create_timer(
            self.command_timeout_s, self._on_timeout, clock=steady, autostart=False
        )
        period_s = self._steps[0].dt_s / rate_factor  # the bundled cycles are on a 1 s grid
        self._tick = self.create_timer(period_s, self._on_tick, clock=steady, autostart=False)
        self._start_delay_s = start_delay_s
        self._delay = self.create_timer(
            max(start_delay_s, 1e-3), self._on_delay_over, clock=steady, autostart=False
        )
        self._diag = self.create_timer(diag_period_s, self.publish_diagnostics, clock=steady)
        self._t_created = time.monotonic()
        self._poll = self.create_timer(_MATCH_POLL_S, self._on_poll, clock=steady)
        self.get_logger().info(
            f"{vehicle.name} on {cycle.name} ({len(self._steps)} steps), {self.mode}; "
            f"waiting for em_node"
        )

    # -- start ----------------------------------------------------------------------------
    def peers_matched(self) -> bool:
        """em_node (and any other wanted readers) is there: demands will not be lost.

        With a controller wanted, its StorageState reader must be matched too: a demand
        whose StorageState was lost is answered late or not at all."""
        n = self.min_subscribers
        return (
            self._demand_pub.get_subscription_count() >= n
            and self._battery_pub.get_subscription_count() >= min(n, 1)
            and self._cmd_sub.get_publisher_count() >= min(n, 1)
        )

    def _on_poll(self) -> None:
        waited_s = time.monotonic() - self._t_created
        matched = self.peers_matched()
        if not matched and waited_s < self.start_timeout_s:
            return
        self._poll.cancel()
        if not matched:
            self.get_logger().warning(
                f"no em_node after {waited_s:.1f} s: starting anyway (steps will fall back)"
            )
        if self._start_delay_s > 0.0:
            self._delay.reset()
        else:
            self._begin()

    def _on_delay_over(self) -> None:
        self._delay.cancel()
        self._begin()

    def _begin(self) -> None:
        self._t_wall0 = time.monotonic()
        self._publish_step(0)
        if self.mode == "realtime":
            self._tick.reset()

    # -- one step -------------------------------------------------------------------------
    def _e_s_told(self, k: int) -> float:
        """E_s as the BMS reports it at step k (the true E_s without bias and noise)."""
        return self.sensor.read_e_s_j(k, self.plant.e_s_j, self.model.battery.e_cap_j)

    def _publish_step(self, k: int) -> None:
        """Publish what em_node needs for step k, then wait for its command."""
        d = self._steps[k]
        self._k, self._awaiting, self._pending = k, True, None
        self._clock_pub.publish(ClockMsg(clock=convert.stamp_from_s(d.t_s)))
        self._battery_pub.publish(
            convert.storage_to_msg(
                k, d.t_s, self._e_s_told(k), self.model.battery, self.plant.engine
            )
        )
        self._demand_pub.publish(convert.demand_to_msg(d))
        if self.mode == "lockstep":
            self._timeout.reset()

    def _on_command(self, msg: EmCommand) -> None:
        if not self._awaiting or msg.step != self._k:
            self.stale_commands += 1
            self.get_logger().warning(
                f"stale command for step {msg.step} (awaiting {self._k}): ignored",
                throttle_duration_sec=5.0,
            )
            return
        if self.mode == "realtime":
            self._pending = msg  # applied at the next tick, the deadline
            return
        self._timeout.cancel()
        self._apply(msg, "")
        self._advance()

    def _on_timeout(self) -> None:
        self._timeout.cancel()
        if not self._awaiting:
            return
        self.timeouts += 1
        self._apply(None, f"no command within {self.command_timeout_s:g} s (timeout)")
        self._advance()

    def _on_tick(self) -> None:
        """Realtime: apply the command of the step that ends now, start the next one."""
        if self._awaiting:
            pending = self._pending
            if pending is None:
                self.timeouts += 1
            self._apply(pending, "no command before the deadline (late or missing)")
        self._advance()

    def _apply(self, msg: EmCommand | None, why_none: str) -> None:
        """Plant.step with the command, or the fallback if there is none or it is unusable."""
        d = self._steps[self._k]
        problem = why_none if msg is None else convert.command_problem(msg)
        if msg is None or problem:
            s = dataclasses.replace(self.plant.step(d, None, None), reason=problem)
        else:
            s = self.plant.step(d, msg.engine_on, msg.p_em_w, msg.p_em1_w, msg.p_em2_w)
        self._awaiting = False
        self.fallbacks += s.fallback
        self.clamps += s.clamped
        self._storm.add(s.fallback or s.clamped)
        self.states.append(s)
        self._state_pub.publish(convert.plant_step_to_msg(s))

    def _advance(self) -> None:
        if self._k + 1 < len(self._steps):
            self._publish_step(self._k + 1)
        else:
            self._finish()

    def _finish(self) -> None:
        if self.finished.done():
            return
        self.loop_wall_s = time.monotonic() - self._t_wall0
        self._tick.cancel()
        self._timeout.cancel()
        n = len(self._steps)
        t_end = self.plant.t_s
        self._clock_pub.publish(ClockMsg(clock=convert.stamp_from_s(t_end)))
        self._battery_pub.publish(
            convert.storage_to_msg(
                n, t_end, self._e_s_told(n), self.model.battery, self.plant.engine
            )
        )
        self.publish_diagnostics()
        self.get_logger().info(
            f"cycle done: {n} steps in {self.loop_wall_s:.3f} s wall, "
            f"fuel {self.plant.fuel_total_g:.3f} g, SOE {self.plant.soe:.6f}, "
            f"{self.fallbacks} fallbacks, {self.clamps} clamps, "
            f"{self.stale_commands} stale commands"
        )
        self.finished.set_result(self.summary())

    def summary(self) -> dict[str, Any]:
        """The run's figures (also the result of `finished`)."""
        return {
            "steps": len(self.states),
            "fuel_total_g": self.plant.fuel_total_g,
            "soe_end": self.plant.soe,
            "e_s_end_j": self.plant.e_s_j,
            "fallbacks": self.fallbacks,
            "clamps": self.clamps,
            "stale_commands": self.stale_commands,
            "timeouts": self.timeouts,
            "loop_wall_s": self.loop_wall_s,
        }

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait until the reliable readers acknowledged what was published (before exit)."""
        from rclpy.duration import Duration

        for pub in (self._state_pub, self._battery_pub, self._demand_pub):
            pub.wait_for_all_acked(Duration(seconds=timeout_s))

    # -- diagnostics ----------------------------------------------------------------------
    def diagnostic_status(self) -> DiagnosticStatus:
        """OK; WARN with the counts once any step fell back or was clamped; ERROR on an
        incompatible QoS or during a storm of fallbacks and clamps."""
        qos = self.incidents.problem()
        counts = f"{self.fallbacks} fallbacks, {self.clamps} clamps"
        if qos:
            level, message = DiagnosticStatus.ERROR, qos
        elif self._storm.raging:
            level, message = DiagnosticStatus.ERROR, f"storm of fallbacks or clamps: {counts}"
        elif self.fallbacks or self.clamps:
            level, message = DiagnosticStatus.WARN, counts
        else:
            level, message = DiagnosticStatus.OK, "running" if not self.finished.done() else "done"
        values = {
            "mode": self.mode,
            "step": str(self._k),
            "steps_done": str(len(self.states)),
            "n_steps": str(len(self._steps)),
            "t_s": repr(self.plant.t_s),
            "soe": repr(self.plant.soe),
            "fuel_total_g": repr(self.plant.fuel_total_g),
            "fallbacks": str(self.fallbacks),
            "clamps": str(self.clamps),
            "stale_commands": str(self.stale_commands),
            "timeouts": str(self.timeouts),
            **self.incidents.values(),
        }
        return diagnostics.status(level, self, self.model.vehicle.name, message, values)

    def publish_diagnostics(self) -> None:
        sim = self.get_parameter("use_sim_time").value
        stamp = convert.stamp_from_s(self.plant.t_s) if sim else None
        diagnostics.publish(self, self._diag_pub, self.diagnostic_status(), stamp)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``plant_sim_node``; ROS arguments (``--ros-args ...``) are left for rclpy."""
    return node_main(PARAMS, argv, PlantSimNode, until_finished=True)


if __name__ == "__main__":
    sys.exit(main())
