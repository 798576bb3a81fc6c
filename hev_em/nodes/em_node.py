"""ROS 2 node em_node: the supervisory energy-management controller.

Subscribes /hev/drive_demand and /hev/battery, and for each step k answers on /hev/em_command
once both the demand and the StorageState of step k are there (either may come first). The
decision is the core Strategy's, called exactly as the offline runner calls it:
``strategy.step(demand, e_s_j, engine)``, the engine's real state coming in StorageState.
A message the law cannot use (non-finite, SOE outside
[0, 1], a step out of order) gets the safe command (engine on, battery idle) and is counted
on /diagnostics; the node never raises on input.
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
from rclpy.node import Node
from rclpy.parameter import Parameter

from hev_em.model.demand import Demand
from hev_em.nodes import convert, diagnostics, topics
from hev_em.nodes.node_params import NodeConfigError, declare_params, node_main
from hev_em.nodes.param_table import DIAGNOSTICS_PERIOD, VEHICLE, FromVehicle, Param, ParamTable
from hev_em.strategy.controller import Command
from hev_em.strategy.ecms import safe_decision
from hev_em.strategy.factory import STRATEGIES, make_strategy
from hev_em.strategy.lambda_control import PiLambda
from hev_em.strategy.modes import Mode, ModeSet
from hev_em_msgs.msg import DriveDemand, StorageState

#: Largest PI gains accepted (at start and at run time). K_P = 1e-2 g/J turns a 0.01 SOE
#: error into 1e-4 g/J, more than the vehicle's whole lambda0; K_I = 1e-4 g/(J s) makes the
#: integral time K_P/K_I as short as 100 s for that K_P. Beyond these the loop is not slow.
K_P_MAX_GPJ = 1e-2
K_I_MAX_GPJS = 1e-4
LAMBDA_MAX_GPJ = 1e-3  # the vehicle schema's bound on lambda
#: Keep at most this many StorageStates that wait for their demand.
_MAX_PENDING = 16
NODE_NAME = "em_node"

PARAMS = ParamTable(
    NODE_NAME,
    "Energy-management controller: subscribes to /hev/drive_demand and /hev/battery, solves "
    "the ECMS law of Kessels et al. 2008 with a PI-adapted lambda each step and publishes the "
    "set-points on /hev/em_command.",
    (
        VEHICLE,
        Param("strategy", str, "ecms-pi", "the energy-management law", choices=STRATEGIES),
        Param(
            "lambda_gpj",
            float,
            FromVehicle("strategy.lambda0_gpj"),
            "constant lambda of 'ecms' [g/J]",
            (0.0, LAMBDA_MAX_GPJ),
        ),
        Param("modes", str, "all", "modes the law may use: all | none | a list such as 'MA,C'"),
        Param(
            "k_p_gpj",
            float,
            FromVehicle("strategy.k_p_gpj"),
            "PI gain K_P of ecms-pi [g/J per unit SOE error]",
            (0.0, K_P_MAX_GPJ),
            dynamic=True,
        ),
        Param(
            "k_i_gpjs",
            float,
            FromVehicle("strategy.k_i_gpjs"),
            "PI gain K_I of ecms-pi [g/J per unit SOE error and s]",
            (0.0, K_I_MAX_GPJS),
            dynamic=True,
        ),
        Param(
            "stale_timeout_s",
            float,
            2.0,
            "warn (log and /diagnostics) if no demand arrives for this long once demands came [s]",
            (0.01, 3600.0),
        ),
        DIAGNOSTICS_PERIOD,
    ),
)
__doc__ = PARAMS.docstring(__doc__)
GAINS = PARAMS.dynamic


class EmNode(Node):
    """Translates demand + battery messages into strategy.step() calls and back."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        params = declare_params(self, PARAMS)
        vehicle, self.model = params.vehicle, params.model
        st = vehicle.strategy
        name, lam = params["strategy"], params["lambda_gpj"]
        try:
            modes = ModeSet.parse(params["modes"])
        except ValueError as exc:
            raise NodeConfigError(f"parameter 'modes': {exc}") from None
        k_p, k_i = params["k_p_gpj"], params["k_i_gpjs"]
        self.stale_timeout_s = params["stale_timeout_s"]
        diag_period_s = params["diagnostics_period_s"]
        self.strategy = make_strategy(self.model, name, lam, modes)
        law = getattr(self.strategy, "lam", None)  # the PI law of ecms-pi, for run-time gains
        self._pi: PiLambda | None = law if isinstance(law, PiLambda) else None
        if self._pi is not None and (k_p, k_i) != (self._pi.k_p_gpj, self._pi.k_i_gpjs):
            self._pi.set_gains(k_p, k_i)
        self._n_gears = len(vehicle.transmission.gear_ratios)
        self._modes_label = modes.label()

        self._demands: dict[int, DriveDemand] = {}
        self._storage: dict[int, StorageState | None] = {}  # None: unusable message
        self._last_step = -1
        self.ticks = 0
        self.rejected: Counter[str] = Counter()
        self.mode_counts: Counter[Mode] = Counter()
        self.lambda_gpj = lam if name == "ecms" else st.lambda0_gpj
        self._last_demand_s: float | None = None
        self._stale = False
        self._rejected_reported = 0

        self._cmd_pub = topics.publisher(self, topics.EM_COMMAND)
        self._diag_pub = topics.publisher(self, topics.DIAGNOSTICS)
        topics.subscription(self, topics.DRIVE_DEMAND, self._on_demand)
        topics.subscription(self, topics.BATTERY, self._on_battery)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(diag_period_s, self._publish_diagnostics, clock=steady)
        self.create_timer(min(self.stale_timeout_s / 4.0, 0.5), self._watchdog, clock=steady)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(
            f"{name} on {vehicle.name}, modes {self._modes_label}"
            + (f", K_P {k_p:g} g/J, K_I {k_i:g} g/(J s)" if self._pi else "")
        )

    # -- input ------------------------------------------------------------------------
    def _on_demand(self, msg: DriveDemand) -> None:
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
            convert.demand_from_msg(dmsg), convert.e_s_from_msg(smsg), convert.engine_from_msg(smsg)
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

    # -- parameters -----------------------------------------------------------------------
    def _check_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Only the PI gains change at run time, and only to safe values."""
        for p in params:
            if p.name == "use_sim_time":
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
            if self._pi is None:
                return SetParametersResult(
                    successful=False,
                    reason=f"strategy '{self.strategy.name}' has no PI law: {p.name} unused",
                )
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        if self._pi is None or not any(p.name in GAINS for p in params):
            return
        k_p = self.get_parameter("k_p_gpj").value
        k_i = self.get_parameter("k_i_gpjs").value
        self._pi.set_gains(k_p, k_i)
        self.get_logger().info(f"PI gains now K_P {k_p:g} g/J, K_I {k_i:g} g/(J s)")

    # -- supervision ----------------------------------------------------------------------
    def _watchdog(self) -> None:
        if self._last_demand_s is None:
            return
        age_s = time.monotonic() - self._last_demand_s
        if age_s < self.stale_timeout_s:
            return
        self.get_logger().warning(
            f"no {topics.DRIVE_DEMAND} for {age_s:.1f} s "
            f"(stale_timeout_s {self.stale_timeout_s:g})",
            throttle_duration_sec=10.0,
        )
        if not self._stale:
            self._stale = True
            self._publish_diagnostics()

    def diagnostic_status(self) -> DiagnosticStatus:
        """The node's status: OK, or WARN when stale or when input was rejected."""
        n_rejected = sum(self.rejected.values())
        new = n_rejected - self._rejected_reported
        if self._stale:
            level, message = DiagnosticStatus.WARN, "stale: no drive demand"
        elif new > 0:
            level, message = DiagnosticStatus.WARN, f"{new} malformed messages answered safe"
        else:
            level, message = DiagnosticStatus.OK, "running"
        values = {
            "strategy": self.strategy.name,
            "modes": self._modes_label,
            "ticks": str(self.ticks),
            "last_step": str(self._last_step),
            "lambda_gpj": repr(self.lambda_gpj),
            "rejected_messages": str(n_rejected),
            **{f"mode_{m.name}": str(self.mode_counts[m]) for m in Mode},
            **{f"rejected_{r}": str(n) for r, n in sorted(self.rejected.items())},
        }
        if self._pi is not None:
            values["k_p_gpj"] = repr(self._pi.k_p_gpj)
            values["k_i_gpjs"] = repr(self._pi.k_i_gpjs)
        return diagnostics.status(
            level, f"{NODE_NAME}: energy manager", self.model.vehicle.name, message, values
        )

    def _publish_diagnostics(self) -> None:
        status = self.diagnostic_status()
        self._rejected_reported = sum(self.rejected.values())
        diagnostics.publish(self, self._diag_pub, status)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``em_node``; ROS arguments (``--ros-args ...``) are left for rclpy."""
    return node_main(PARAMS, argv, EmNode)


if __name__ == "__main__":
    sys.exit(main())
