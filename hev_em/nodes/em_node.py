"""ROS 2 node em_node: the supervisory energy-management controller, a lifecycle node.

Subscribes hev/drive_demand and hev/battery (relative: ``__ns:=/car1`` moves them to
/car1/hev/...), and for each step k answers on hev/em_command once both the demand and the
StorageState of step k are there (either may come first). The decision is the core
Strategy's, called exactly as the offline runner calls it: ``strategy.step(demand,
e_s_j, engine)``, the engine's real state coming in StorageState. A message the law cannot
use (non-finite, SOE outside [0, 1], a step out of order) gets the safe command (engine on,
battery idle) and is counted on /diagnostics; the node never raises on input.

Lifecycle (rclpy.lifecycle, the managed-node states of ROS 2): *configure* loads and
validates the vehicle and the law and creates the topics; *activate* starts commanding;
*deactivate* stops it (demands are counted, not answered: the plant falls back on its
command timeout and says so); *cleanup* and *shutdown* release the vehicle, the law and the
topics. With ``autostart`` (default) the node configures and activates itself, so ``ros2
run hev_em em_node`` is a one-step start and a bad parameter still stops it with one line.
A transition the state machine does not offer from the current state is refused, and the
reason logged, without calling into the state machine.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from hev_em.model.demand import Demand
from hev_em.nodes import convert, diagnostics, lifecycle, topics
from hev_em.nodes.em_params import K_I_MAX_GPJS, K_P_MAX_GPJ, NODE_NAME, PARAMS
from hev_em.nodes.node_params import (
    Declared,
    NodeConfigError,
    declare_params,
    load_vehicle_into,
    node_main,
)
from hev_em.nodes.param_table import FromVehicle
from hev_em.strategy.controller import Command
from hev_em.strategy.ecms import safe_decision
from hev_em.strategy.factory import make_strategy
from hev_em.strategy.lambda_control import PiLambda
from hev_em.strategy.modes import Mode, ModeSet
from hev_em_msgs.msg import DriveDemand, StorageState

#: Keep at most this many StorageStates that wait for their demand.
_MAX_PENDING = 16
__doc__ = PARAMS.docstring(__doc__)
GAINS = PARAMS.dynamic
__all__ = ["GAINS", "K_I_MAX_GPJS", "K_P_MAX_GPJ", "PARAMS", "EmNode", "main"]


class EmNode(LifecycleNode):
    """Translates demand + battery messages into strategy.step() calls and back."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        declared = declare_params(self, PARAMS, load=False)
        self.stale_timeout_s = declared["stale_timeout_s"]
        diag_period_s = declared["diagnostics_period_s"]
        self.model: Any = None
        self.strategy: Any = None
        self._pi: PiLambda | None = None
        self._vehicle_name = ""
        self._modes_label = ""
        self._n_gears = 0
        self._active = False
        self.config_error = ""
        self.refused_transitions = 0
        self._endpoints: list[Any] = []
        self._cmd_pub: Any = None

        self._demands: dict[int, DriveDemand] = {}
        self._storage: dict[int, StorageState | None] = {}  # None: unusable message
        self._last_step = -1
        self.ticks = 0
        self.rejected: Counter[str] = Counter()
        self.mode_counts: Counter[Mode] = Counter()
        self.ignored_inactive = 0
        self.lambda_gpj = math.nan
        self._last_demand_s: float | None = None
        self._stale = False
        self._rejected_reported = 0
        self._storm = diagnostics.Storm()

        self._incidents = topics.QosIncidents(self)
        self._diag_pub = topics.publisher(self, topics.DIAGNOSTICS, self._incidents)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(diag_period_s, self._publish_diagnostics, clock=steady)
        self.create_timer(min(self.stale_timeout_s / 4.0, 0.5), self._watchdog, clock=steady)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        lifecycle.guard_change_state(self, self._on_refused)
        self._autostarting = bool(declared["autostart"])
        if self._autostarting:
            ok = self.trigger_configure() == TransitionCallbackReturn.SUCCESS
            self._autostarting = False
            if not ok:
                raise NodeConfigError(self.config_error or "configure failed")
            self.trigger_activate()

    # -- lifecycle ------------------------------------------------------------------------
    @property
    def lifecycle_state(self) -> str:
        """The current state's label: unconfigured | inactive | active | finalized."""
        return lifecycle.state_label(self)

    def _given(self, name: str) -> Any:
        try:
            return self.get_parameter(name).value
        except ParameterUninitializedException:
            return None

    def _configure(self) -> None:
        """Load and validate the vehicle and the law; create the topics."""
        values = {p.name: self._given(p.name) for p in PARAMS.params}
        explicit = frozenset(
            p.name
            for p in PARAMS.params
            if isinstance(p.default, FromVehicle) and values[p.name] is not None
        )
        params = load_vehicle_into(Declared(values, explicit=explicit), PARAMS)
        vehicle, model = params.vehicle, params.model
        name, lam = params["strategy"], params["lambda_gpj"]
        try:
            modes = ModeSet.parse(params["modes"])
        except ValueError as exc:
            raise NodeConfigError(f"parameter 'modes': {exc}") from None
        k_p, k_i = params["k_p_gpj"], params["k_i_gpjs"]
        strategy = make_strategy(model, name, lam, modes)
        law = getattr(strategy, "lam", None)  # the PI law of ecms-pi, for run-time gains
        self._pi = law if isinstance(law, PiLambda) else None
        if self._pi is not None and (k_p, k_i) != (self._pi.k_p_gpj, self._pi.k_i_gpjs):
            self._pi.set_gains(k_p, k_i)
        self.model, self.strategy = model, strategy
        self._vehicle_name = vehicle.name
        self._n_gears = len(vehicle.transmission.gear_ratios)
        self._modes_label = modes.label()
        self.lambda_gpj = lam if name == "ecms" else vehicle.strategy.lambda0_gpj
        self._demands, self._storage, self._last_step = {}, {}, -1
        inc = self._incidents
        self._cmd_pub = topics.publisher(self, topics.EM_COMMAND, inc, lifecycle=True)
        self._endpoints = [
            topics.subscription(self, topics.DRIVE_DEMAND, self._on_demand, inc),
            topics.subscription(self, topics.BATTERY, self._on_battery, inc),
        ]
        gains = f", K_P {k_p:g} g/J, K_I {k_i:g} g/(J s)" if self._pi else ""
        from_file = " (gains from the vehicle)" if self._pi and not explicit & GAINS else ""
        self.get_logger().info(
            f"configured: {name} on {vehicle.name}, modes {self._modes_label}{gains}{from_file}"
        )

    def _release(self) -> None:
        """Drop the topics, the law and the vehicle (cleanup, shutdown)."""
        for sub in self._endpoints:
            self.destroy_subscription(sub)
        self._endpoints = []
        if self._cmd_pub is not None:
            self.destroy_lifecycle_publisher(self._cmd_pub)
            self._cmd_pub = None
        self.model = self.strategy = self._pi = None
        self._demands, self._storage = {}, {}
        self._active = False

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._configure()
        except NodeConfigError as exc:
            self.config_error = str(exc)
            self._release()
            if not self._autostarting:  # else main() prints it, once, and exits 2
                self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.config_error = ""
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        ret = super().on_activate(state)  # enables the command publisher
        self._active = True
        self._last_demand_s, self._stale = None, False
        self._storm.clear()
        self.get_logger().info("active: commanding")
        return ret

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._demands.clear()
        self.get_logger().info("inactive: not commanding (the plant falls back)")
        ret = super().on_deactivate(state)
        self._publish_diagnostics()  # the status says so ('deactivating')
        return ret

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self.get_logger().info("cleaned up: vehicle and topics released")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _on_refused(self, reason: str) -> None:
        self.refused_transitions += 1
        self.get_logger().warning(reason)

    # -- input ------------------------------------------------------------------------
    def _on_demand(self, msg: DriveDemand) -> None:
        if not self._active:
            self.ignored_inactive += 1
            return
        self._last_demand_s = time.monotonic()
        self._stale = False
        k = int(msg.step)
        problem = convert.demand_problem(msg, self._n_gears)
        if problem:
            self._reply_safe(msg, "demand_invalid", f"drive_demand {k}: {problem}")
            return
        if k <= self._last_step:
            if k != 0:
                self._reply_safe(
                    msg,
                    "demand_out_of_order",
                    f"drive_demand {k}: step out of order (after {self._last_step})",
                )
                return
            self.get_logger().info("step 0 again: a new run, strategy reset")
            self.strategy.reset()
            self._last_step = -1
            # The old run's waiting demands are answered, its waiting states forgotten (a
            # StorageState of step 0 that came first belongs to the new run).
            for j in sorted(self._demands):
                self._reply_safe(
                    self._demands.pop(j), "battery_missing", f"drive_demand {j}: no StorageState"
                )
            self._storage = {j: s for j, s in self._storage.items() if j == 0}
        for j in sorted(j for j in self._demands if j < k):  # StorageState never came
            self._reply_safe(
                self._demands.pop(j), "battery_missing", f"drive_demand {j}: no StorageState"
            )
        if k in self._demands:  # one answer per step: the newer demand replaces the older
            self.rejected["demand_repeated"] += 1
            self.get_logger().warning(
                f"drive_demand {k}: repeated while waiting for its StorageState; the last one "
                "is answered",
                throttle_duration_sec=5.0,
            )
        self._demands[k] = msg
        self._answer(k)

    def _on_battery(self, msg: StorageState) -> None:
        if not self._active:
            return
        k = int(msg.step)
        problem = convert.storage_problem(msg, self.model.battery)
        if problem:
            self.rejected["battery_invalid"] += 1
            self.get_logger().warning(
                f"battery {k}: {problem}; step {k} gets the safe command",
                throttle_duration_sec=5.0,
            )
        self._storage[k] = None if problem else msg
        while len(self._storage) > _MAX_PENDING:
            del self._storage[min(self._storage)]
        self._answer(k)

    def _answer(self, k: int) -> None:
        """Decide step k once its demand and its StorageState are both here."""
        if k not in self._demands or k not in self._storage:
            return
        dmsg = self._demands.pop(k)
        smsg = self._storage[k]
        for j in [j for j in self._storage if j <= k]:
            del self._storage[j]
        self._last_step = k
        if smsg is None:
            self._reply_safe(dmsg)  # already counted by _on_battery (e_s_j unknown)
            return
        cmd = self.strategy.step(
            convert.demand_from_msg(dmsg),
            convert.e_s_from_msg(smsg, self.model.battery),
            convert.engine_from_msg(smsg),
        )
        self.lambda_gpj = cmd.lambda_gpj
        self._publish(cmd, dmsg)

    def _reply_safe(self, msg: DriveDemand, kind: str = "", detail: str = "") -> None:
        """The core's safe decision (engine on, battery idle) for the demand; for a demand
        that cannot be trusted, for the vehicle at standstill with its own P_L."""
        if kind:
            self.rejected[kind] += 1
            self.get_logger().warning(f"{detail}: safe command sent", throttle_duration_sec=5.0)
        d = convert.demand_from_msg(msg)
        if convert.demand_problem(msg, self._n_gears):
            v = self.model.vehicle
            idle = v.engine.idle_speed_radps
            d = Demand(d.step, 0.0, 1.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, v.p_aux_w, idle, False)
        dec = safe_decision(self.model, d)
        act = dec.actuators
        p_em1, p_em2 = (act.p_em1_w, act.p_em2_w) if act is not None else (0.0, 0.0)
        cmd = Command(
            d.step, True, dec.p_em_w, 0.0, self.lambda_gpj, Mode.FALLBACK, math.nan, p_em1, p_em2
        )
        self._publish(cmd, msg)

    def _publish(self, cmd: Command, answered: DriveDemand) -> None:
        self._cmd_pub.publish(convert.command_to_msg(cmd, answered.header.stamp))
        self.ticks += 1
        self.mode_counts[cmd.mode] += 1
        self._storm.add(cmd.mode == Mode.FALLBACK)

    # -- parameters -----------------------------------------------------------------------
    def _check_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Only the PI gains change at run time, and only to safe values."""
        for p in params:
            if p.name in ("use_sim_time", "autostart") or p.name.startswith("qos_overrides."):
                continue
            if p.name not in GAINS:
                return SetParametersResult(
                    successful=False,
                    reason=f"{p.name} is read-only at run time: restart em_node to change it",
                )
            limit = PARAMS[p.name].range[1]  # type: ignore[index]
            v = p.value
            if not isinstance(v, float) or not math.isfinite(v) or not 0.0 <= v <= limit:
                return SetParametersResult(
                    successful=False,
                    reason=f"{p.name} must be a finite number in [0, {limit:g}], got {v!r}",
                )
            if self.strategy is None:
                continue  # not configured: configure takes the value
            if self._pi is None:
                return SetParametersResult(
                    successful=False,
                    reason=f"strategy '{self.strategy.name}' has no PI law: {p.name} unused",
                )
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        if self._pi is None or not any(p.name in GAINS for p in params):
            return
        given = {p.name: p.value for p in params if p.name in GAINS}
        k_p = given.get("k_p_gpj", self._pi.k_p_gpj)
        k_i = given.get("k_i_gpjs", self._pi.k_i_gpjs)
        self._pi.set_gains(k_p, k_i)
        self.get_logger().info(f"PI gains now K_P {k_p:g} g/J, K_I {k_i:g} g/(J s)")

    # -- supervision ----------------------------------------------------------------------
    def _watchdog(self) -> None:
        if self._last_demand_s is None or not self._active:
            return
        age_s = time.monotonic() - self._last_demand_s
        if age_s < self.stale_timeout_s:
            return
        self.get_logger().warning(
            f"no {self.resolve_topic_name(topics.DRIVE_DEMAND)} for {age_s:.1f} s "
            f"(stale_timeout_s {self.stale_timeout_s:g})",
            throttle_duration_sec=10.0,
        )
        if not self._stale:
            self._stale = True
            self._publish_diagnostics()

    def _level(self) -> tuple[bytes, str]:
        """The worst that holds now: ERROR (incompatible QoS, a storm of fallbacks, a failed
        configure), STALE (active, no demand for stale_timeout_s), WARN (malformed input
        since the last report), else OK with the lifecycle state."""
        new = sum(self.rejected.values()) - self._rejected_reported
        qos = self._incidents.problem()
        if qos:
            return DiagnosticStatus.ERROR, qos
        if self._storm.raging:
            return DiagnosticStatus.ERROR, "storm: most recent steps answered with the safe command"
        if self.config_error:
            return DiagnosticStatus.ERROR, f"configure failed: {self.config_error}"
        if self._stale and self._active:
            return DiagnosticStatus.STALE, "stale: no drive demand"
        if new > 0:
            return DiagnosticStatus.WARN, f"{new} malformed messages answered safe"
        state = self.lifecycle_state
        return DiagnosticStatus.OK, "running" if state == "active" else state

    def diagnostic_status(self) -> DiagnosticStatus:
        """The node's status: its level (see _level), counters and lifecycle state."""
        level, message = self._level()
        values = {
            "lifecycle_state": self.lifecycle_state,
            "strategy": self.strategy.name if self.strategy is not None else "",
            "modes": self._modes_label,
            "ticks": str(self.ticks),
            "last_step": str(self._last_step),
            "lambda_gpj": repr(self.lambda_gpj),
            "rejected_messages": str(sum(self.rejected.values())),
            "ignored_inactive": str(self.ignored_inactive),
            "refused_transitions": str(self.refused_transitions),
            **{f"mode_{m.name}": str(self.mode_counts[m]) for m in Mode},
            **{f"rejected_{r}": str(n) for r, n in sorted(self.rejected.items())},
            **self._incidents.values(),
        }
        if self._pi is not None:
            values["k_p_gpj"] = repr(self._pi.k_p_gpj)
            values["k_i_gpjs"] = repr(self._pi.k_i_gpjs)
        return diagnostics.status(level, self, self._vehicle_name, message, values)

    def _publish_diagnostics(self) -> None:
        status = self.diagnostic_status()
        self._rejected_reported = sum(self.rejected.values())
        diagnostics.publish(self, self._diag_pub, status)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``em_node``; ROS arguments (``--ros-args ...``) are left for rclpy."""
    return node_main(PARAMS, argv, EmNode)


if __name__ == "__main__":
    sys.exit(main())
