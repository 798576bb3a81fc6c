"""em_node's documented input protocol as a reference model, and what its commands must be.

Imported by name (test/reliability is on sys.path) by the em_node property tests. What the
input is, is judged here independently of hev_em.nodes.convert; the pairing rules follow
the module doc of hev_em.nodes.em_node.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from hev_em.messages.fields import DEMAND, FLOAT
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.model.topology import Actuators
from hev_em.nodes import convert
from hev_em.strategy.ecms import safe_decision
from hev_em_msgs.msg import DriveDemand, EmCommand, StorageState

#: The DriveDemand fields that are floats (the field table's).
DEMAND_FLOATS = DEMAND.names_of(FLOAT)


def demand_ok(msg: DriveDemand, n_gears: int) -> bool:
    values = [getattr(msg, f) for f in DEMAND_FLOATS]
    return (
        all(math.isfinite(x) for x in values)
        and 0.0 < msg.dt_s <= convert.MAX_DT_S
        and msg.speed_mps >= 0.0
        and msg.omega_d_radps >= 0.0
        and msg.omega_ice_radps >= 0.0
        and msg.p_l_w >= 0.0
        and msg.gear <= n_gears
    )


def storage_ok(msg: StorageState, e_cap_j: float) -> bool:
    """E_s within [0, the capacity the message reports] (the model's if it reports none)."""
    cap = msg.e_cap_j if msg.e_cap_j > 0.0 else e_cap_j
    return (
        all(math.isfinite(x) for x in (msg.e_s_j, msg.soe, msg.e_cap_j))
        and 0.0 <= msg.soe <= 1.0
        and 0.0 <= msg.e_s_j <= cap
    )


# -- the documented protocol, as a reference model -------------------------------------------
@dataclass
class Expected:
    step: int
    law: bool  # the strategy decides (else the safe command)
    demand: DriveDemand
    storage: StorageState | None


@dataclass
class Protocol:
    """em_node's pairing rules (module doc of hev_em.nodes.em_node), counted by kind."""

    n_gears: int
    e_cap_j: float
    max_pending: int
    last: int = -1
    demands: dict[int, DriveDemand] = field(default_factory=dict)
    storage: dict[int, StorageState | None] = field(default_factory=dict)
    answers: list[Expected] = field(default_factory=list)
    counts: Counter[str] = field(default_factory=Counter)

    def safe(self, msg: DriveDemand, kind: str = "") -> None:
        if kind:
            self.counts[kind] += 1
        self.answers.append(Expected(int(msg.step), False, msg, None))

    def on_demand(self, msg: DriveDemand) -> None:
        k = int(msg.step)
        if not demand_ok(msg, self.n_gears):
            self.safe(msg, "demand_invalid")
            return
        if k <= self.last:
            if k != 0:
                self.safe(msg, "demand_out_of_order")
                return
            self.last = -1  # step 0 again: a new run
            for j in sorted(self.demands):
                self.safe(self.demands.pop(j), "battery_missing")
            self.storage = {j: s for j, s in self.storage.items() if j == 0}
        for j in sorted(j for j in self.demands if j < k):
            self.safe(self.demands.pop(j), "battery_missing")
        if k in self.demands:
            self.counts["demand_repeated"] += 1  # the newer one replaces it, one answer
        self.demands[k] = msg
        self.answer(k)

    def on_battery(self, msg: StorageState) -> None:
        k = int(msg.step)
        ok = storage_ok(msg, self.e_cap_j)
        if not ok:
            self.counts["battery_invalid"] += 1
        self.storage[k] = msg if ok else None
        while len(self.storage) > self.max_pending:
            del self.storage[min(self.storage)]
        self.answer(k)

    def answer(self, k: int) -> None:
        if k not in self.demands or k not in self.storage:
            return
        dmsg, smsg = self.demands.pop(k), self.storage[k]
        self.storage = {j: s for j, s in self.storage.items() if j > k}
        self.last = k
        self.answers.append(Expected(k, smsg is not None, dmsg, smsg))


# -- the node under test ------------------------------------------------------------------
class Published:
    """Stands in for the command publisher."""

    def __init__(self) -> None:
        self.msgs: list[EmCommand] = []

    def publish(self, msg: EmCommand) -> None:
        self.msgs.append(msg)


class Logger:
    """Records each call (and forwards it, so its arguments are checked by rclpy)."""

    def __init__(self, real: Any) -> None:
        self.real = real
        self.warnings: list[dict[str, Any]] = []

    def warning(self, message: str, **kwargs: Any) -> None:
        self.warnings.append(kwargs)
        self.real.warning(message, **kwargs)

    warn = warning

    def info(self, message: str, **kwargs: Any) -> None:
        self.real.info(message, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)


def _tol(x: float) -> float:
    return 1e-6 + 1e-9 * abs(x)


def check_safe(cmd: EmCommand, model: ParallelHybrid, demand: DriveDemand) -> None:
    assert cmd.mode == EmCommand.MODE_FALLBACK and cmd.engine_on and cmd.p_s_w == 0.0, cmd
    assert model.mg.p_em_min_w <= cmd.p_em_w <= model.mg.p_em_max_w, cmd
    if demand_ok(demand, len(model.vehicle.transmission.gear_ratios)):
        want = safe_decision(model, convert.demand_from_msg(demand))
        assert cmd.p_em_w == want.p_em_w, (cmd, want)


def check_law(cmd: EmCommand, model: ParallelHybrid, exp: Expected) -> None:
    """The strategy's command: the plant applies it as it is, within every limit."""
    if cmd.mode == EmCommand.MODE_FALLBACK:  # nothing feasible: the law's own safe command
        assert cmd.engine_on and cmd.p_s_w == 0.0, cmd
        assert model.mg.p_em_min_w <= cmd.p_em_w <= model.mg.p_em_max_w, cmd
        return
    assert exp.storage is not None
    d = convert.demand_from_msg(exp.demand)
    e_s = exp.storage.e_s_j
    mg, bat = model.mg, model.battery
    assert mg.p_em_min_w - _tol(cmd.p_em_w) <= cmd.p_em_w <= mg.p_em_max_w + _tol(cmd.p_em_w)
    lo, hi = bat.p_s_limits_w(e_s, d.dt_s)
    assert lo - _tol(lo) <= cmd.p_s_w <= hi + _tol(hi), (cmd, lo, hi)
    p_b = bat.terminal_from_internal(cmd.p_s_w)
    assert bat.p_b_min_w - _tol(p_b) <= p_b <= bat.p_b_max_w + _tol(p_b)
    applied = model.apply(d, e_s, cmd.engine_on, Actuators(cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w))
    assert applied is not None, ("the plant would refuse", cmd, d, e_s)
    flow, clamped, reason = applied
    assert not clamped, (reason, cmd, d, e_s)
    assert math.isclose(flow.p_s_w, cmd.p_s_w, rel_tol=1e-9, abs_tol=1e-6), (flow, cmd)
