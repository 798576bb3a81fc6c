"""Refused messages never reach em_node's controller: a valid run with and without invalid,
too long or old messages mixed in gives bit-identical law commands.

The node is a real EmNode whose callbacks are called directly, its publisher replaced by a
list (as in test_em_node_fuzz.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from em_node_reference import Published
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from hev_em.nodes import convert
from hev_em_msgs.msg import EmCommand


@dataclass(frozen=True)
class Junk:
    """A message em_node must refuse without touching its controller."""

    kind: str  # invalid_demand | long_step | old_demand | old_battery
    field: str
    value: float
    back: int  # old_*: how far behind the last answered step
    valid_state: bool


junks = st.builds(
    Junk,
    kind=st.sampled_from(("invalid_demand", "long_step", "old_demand", "old_battery")),
    field=st.sampled_from(("speed_mps", "p_l_w", "omega_ice_radps", "p_d_w", "dt_s")),
    value=st.sampled_from((math.nan, math.inf, -math.inf, -1.0, -1e300)),
    back=st.integers(0, 30),
    valid_state=st.booleans(),
)


def test_refused_messages_leave_the_controller_untouched(
    rclpy_context: Any, model: Any, nedc_demand: Any
) -> None:
    """The same valid run with and without refused messages mixed in gives bit-identical
    law commands: a refused message never reaches the PI integrator or the pairing."""
    from hev_em.nodes.em_node import EmNode

    n_steps = 60
    e_cap = model.battery.e_cap_j
    junk_stamp = convert.stamp_from_s(999_999.0)

    def run(start: int, soe: float, mixed: dict[int, list[Junk]]) -> list[EmCommand]:
        node = EmNode(context=rclpy_context)
        out = Published()
        node._cmd_pub = out
        try:
            for k in range(n_steps):
                for j in mixed.get(k, []):
                    if j.kind == "old_battery":
                        old = max(k - 1 - j.back, 0)
                        smsg = convert.storage_to_msg(old, 0.0, soe * e_cap, model.battery)
                        if not j.valid_state:
                            smsg.soe = j.value
                        node._on_battery(smsg)
                        continue
                    if j.kind == "old_demand" and k < 2:
                        continue  # no answered step but 0 yet (0 again starts a new run)
                    dmsg = convert.demand_to_msg(nedc_demand.at(start + k))
                    dmsg.header.stamp = junk_stamp
                    if j.kind == "invalid_demand":
                        dmsg.step = k + j.back % 3  # this step, or one ahead
                        setattr(dmsg, j.field, j.value)
                    elif j.kind == "long_step":
                        dmsg.step = k
                        dmsg.dt_s = 1e300 if j.valid_state else convert.MAX_DT_S * 1.5
                    else:  # old_demand: a step already answered
                        dmsg.step = max(k - 1 - j.back, 1)
                    node._on_demand(dmsg)
                e_s = soe * e_cap + 1e3 * k
                node._on_battery(convert.storage_to_msg(k, float(k), e_s, model.battery))
                dmsg = convert.demand_to_msg(nedc_demand.at(start + k))
                dmsg.step = k
                node._on_demand(dmsg)
        finally:
            node.destroy_node()
        return out.msgs

    def key(cmds: list[EmCommand]) -> list[tuple[Any, ...]]:
        return [(c.step, c.engine_on, c.p_em_w, c.p_s_w, c.lambda_gpj, c.mode) for c in cmds]

    @settings(
        max_examples=40,
        derandomize=True,
        database=None,
        deadline=None,
        phases=(Phase.explicit, Phase.reuse, Phase.generate),
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(
        st.integers(0, 1180 - n_steps),
        st.floats(0.45, 0.85),
        st.dictionaries(
            st.integers(0, n_steps - 1), st.lists(junks, min_size=1, max_size=3), max_size=25
        ),
    )
    def check(start: int, soe: float, mixed: dict[int, list[Junk]]) -> None:
        clean = run(start, soe, {})
        dirty = run(start, soe, mixed)
        assert len(clean) == n_steps
        assert all(c.mode != EmCommand.MODE_FALLBACK for c in clean)
        kept = [c for c in dirty if c.header.stamp != junk_stamp]
        refused = [c for c in dirty if c.header.stamp == junk_stamp]
        assert key(kept) == key(clean)
        assert all(c.mode == EmCommand.MODE_FALLBACK for c in refused)

    check()
