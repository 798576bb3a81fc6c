"""em_node's message-to-core path under hypothesis-generated input (>= 10,000 messages).

The node is a real EmNode (parameters, strategy, converters, counters, diagnostics); its
subscription callbacks are called directly and its command publisher is replaced by a list,
so no message crosses DDS (test/nodes/test_em_node_input.py does that for named cases).
Inputs: NaN, +-inf, huge and tiny magnitudes in every DriveDemand float, negative speeds
and loads, impossible gears, StorageStates with SOE or E_s outside [0, 1] or non-finite,
missing StorageStates, steps next/repeated/backwards/jumping/0 again, either topic first.

What must hold, per generated sequence:
- no callback raises;
- every command answers a demand of the sequence, in the order a reference model of the
  documented protocol predicts (pair demand and StorageState of step k, either first;
  refuse invalid or out-of-order demands; a demand superseded by a later step without its
  StorageState is answered safe), so no demand is silently dropped;
- every command is finite; the law's commands are applied by the plant model as they are
  (no clamp, no fallback) within the MG and battery limits; the others are the safe command;
- the counters by kind equal what was sent, add up to /diagnostics' totals, and every
  warning is throttled.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

from em_node_reference import (
    DEMAND_FLOATS,
    Logger,
    Protocol,
    Published,
    check_law,
    check_safe,
)
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter

from hev_em.nodes import convert
from hev_em.strategy.modes import Mode
from hev_em_msgs.msg import DriveDemand, EmCommand, StorageState

#: Generated sequences, and the least number of messages they must add up to.
MAX_EXAMPLES = 220
MIN_MESSAGES = 10_000
U64_MAX = 2**64 - 1

EDGE_FLOATS = (
    math.nan,
    math.inf,
    -math.inf,
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    1e-300,
    1e300,
    -1e300,
    1.7976931348623157e308,
    -1.7976931348623157e308,
    1e9,
    -1e9,
    1e6,
    -1e6,
    -1.0,
)
any_float = st.one_of(st.sampled_from(EDGE_FLOATS), st.floats())
#: Step rules, weighted towards the plant's own 'next'.
STEP_RULES = ("next",) * 6 + ("same", "back", "jump", "zero", "raw")


@dataclass(frozen=True)
class Event:
    """One step's worth of input: a StorageState and/or a DriveDemand."""

    rule: str
    arg: int
    base: int  # NEDC step whose demand is the starting point
    demand_bad: tuple[tuple[str, float], ...]
    gear: int | None
    clutch_flip: bool
    send_demand: bool
    battery: str  # ok | bad | missing
    battery_bad: tuple[tuple[str, float], ...]
    soe: float  # E_s / E_cap of the state (before battery_bad)
    battery_offset: int  # the state is for step k + offset
    battery_first: bool


events = st.builds(
    Event,
    rule=st.sampled_from(STEP_RULES),
    arg=st.integers(1, 40),
    base=st.integers(0, 1179),
    demand_bad=st.one_of(
        st.just(()),
        st.lists(st.tuples(st.sampled_from(DEMAND_FLOATS), any_float), max_size=3).map(tuple),
    ),
    gear=st.one_of(st.none(), st.none(), st.integers(0, 255)),
    clutch_flip=st.booleans(),
    send_demand=st.sampled_from((True,) * 9 + (False,)),
    battery=st.sampled_from(("ok",) * 5 + ("bad", "bad", "missing")),
    battery_bad=st.lists(
        st.tuples(st.sampled_from(("e_s_j", "soe")), any_float), min_size=1, max_size=2
    ).map(tuple),
    soe=st.one_of(st.sampled_from((0.0, 1.0, 0.3, 0.9, 0.75)), st.floats(-0.5, 1.5)),
    battery_offset=st.sampled_from((0,) * 8 + (1, -1, 3, 20)),
    battery_first=st.booleans(),
)
raw_steps = st.integers(0, U64_MAX - 1)  # the final flush needs one step above them all


def test_generated_messages_never_break_em_node(
    rclpy_context: Any, model: Any, nedc_demand: Any
) -> None:
    from hev_em.nodes import em_node

    n_gears = len(model.vehicle.transmission.gear_ratios)
    e_cap = model.battery.e_cap_j
    st_cfg = model.vehicle.strategy
    totals: Counter[str] = Counter()

    def make_node() -> tuple[Any, Published, Logger]:
        node = em_node.EmNode(
            context=rclpy_context, parameter_overrides=[Parameter("strategy", value="ecms-pi")]
        )
        out = Published()
        node._cmd_pub = out  # the callbacks publish here: no DDS per message
        log = Logger(node.get_logger())
        node.get_logger = lambda: log  # type: ignore[method-assign]
        return node, out, log

    def demand_msg(ev: Event, k: int) -> DriveDemand:
        msg = convert.demand_to_msg(nedc_demand.at(ev.base))
        msg.step = k
        for name, value in ev.demand_bad:
            setattr(msg, name, value)
        if ev.gear is not None:
            msg.gear = ev.gear
        if ev.clutch_flip:
            msg.clutch_slipping = not msg.clutch_slipping
        return msg

    def storage_msg(ev: Event, k: int) -> StorageState:
        msg = convert.storage_to_msg(k, float(k), ev.soe * e_cap, model.battery)
        if ev.battery == "bad":
            for name, value in ev.battery_bad:
                setattr(msg, name, value)
        return msg

    @settings(
        max_examples=MAX_EXAMPLES,
        derandomize=True,
        database=None,
        deadline=None,
        # No shrinking: a failure prints its sequence at once (derandomized, so it comes
        # back on every run) instead of spending minutes starting nodes to shorten it.
        phases=(Phase.explicit, Phase.reuse, Phase.generate),
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(st.lists(events, min_size=30, max_size=60), st.lists(raw_steps, min_size=1))
    def run(seq: list[Event], raws: list[int]) -> None:
        node, out, log = make_node()
        try:
            ref = Protocol(n_gears, e_cap, em_node._MAX_PENDING)
            last, top, sent = -1, 0, 0
            for i, ev in enumerate(seq):
                k = {
                    "next": last + 1,
                    "same": max(last, 0),
                    "back": max(last - ev.arg, 0),
                    "jump": last + 1 + ev.arg,
                    "zero": 0,
                    "raw": raws[i % len(raws)],
                }[ev.rule]
                k = min(max(k, 0), U64_MAX - 1)
                kb = min(max(k + ev.battery_offset, 0), U64_MAX - 1)
                top = max(top, k, kb)
                msgs: list[DriveDemand | StorageState] = []
                if ev.battery != "missing":
                    msgs.append(storage_msg(ev, kb))
                if ev.send_demand:
                    msgs.insert(0 if not ev.battery_first else len(msgs), demand_msg(ev, k))
                    last = k
                for msg in msgs:
                    if isinstance(msg, DriveDemand):
                        node._on_demand(msg)
                        ref.on_demand(msg)
                    else:
                        node._on_battery(msg)
                        ref.on_battery(msg)
                    sent += 1
            # A valid step above all others answers every demand still waiting.
            flush = Event("next", 1, 60, (), None, False, True, "ok", (), 0.75, 0, True)
            node._on_battery(storage_msg(flush, top + 1))
            ref.on_battery(storage_msg(flush, top + 1))
            node._on_demand(demand_msg(flush, top + 1))
            ref.on_demand(demand_msg(flush, top + 1))
            sent += 2
            n_demands = sum(ev.send_demand for ev in seq) + 1
            assert not ref.demands, "the reference model left a demand unanswered"

            # Every demand answered once (a repeat of a waiting step replaces it), in order.
            assert len(out.msgs) == n_demands - ref.counts["demand_repeated"]
            assert [c.step for c in out.msgs] == [a.step for a in ref.answers]
            for cmd, exp in zip(out.msgs, ref.answers, strict=True):
                for name in ("p_em_w", "p_em1_w", "p_em2_w", "p_s_w", "lambda_gpj"):
                    assert math.isfinite(getattr(cmd, name)), (name, cmd)
                assert st_cfg.lambda_min_gpj <= cmd.lambda_gpj <= st_cfg.lambda_max_gpj
                assert cmd.header.stamp == exp.demand.header.stamp
                if exp.law:
                    check_law(cmd, model, exp)
                else:
                    check_safe(cmd, model, exp.demand)

            # Counted by kind, added up on /diagnostics, warned with a throttle.
            assert +node.rejected == +ref.counts
            n_fallback = sum(c.mode == EmCommand.MODE_FALLBACK for c in out.msgs)
            assert node.ticks == len(out.msgs) == sum(node.mode_counts.values())
            assert node.mode_counts[Mode.FALLBACK] == n_fallback
            values = {kv.key: kv.value for kv in node.diagnostic_status().values}
            assert values["rejected_messages"] == str(sum(ref.counts.values()))
            for kind, n in ref.counts.items():
                assert values[f"rejected_{kind}"] == str(n)
            assert values["ticks"] == str(len(out.msgs))
            assert values["mode_FALLBACK"] == str(n_fallback)
            assert len(log.warnings) == sum(ref.counts.values())
            assert all(w.get("throttle_duration_sec", 0) > 0 for w in log.warnings)
            totals["messages"] += sent
            totals["sequences"] += 1
            totals.update(ref.counts)
        finally:
            node.destroy_node()

    run()
    print(f"\nfuzzed em_node: {dict(totals)}")
    assert totals["messages"] >= MIN_MESSAGES, totals
    for kind in (
        "demand_invalid",
        "battery_invalid",
        "demand_out_of_order",
        "battery_missing",
        "demand_repeated",
    ):
        assert totals[kind] > 0, f"no {kind} case was generated: {totals}"
