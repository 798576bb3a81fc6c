"""hev_em_msgs: the message contract, and a DDS round trip of every message type.

Two nodes in one executor: a reliable publisher per type on one node, a subscriber on the
other; each message, every field set to a non-default value, must arrive unchanged.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

from hev_em_msgs.msg import DriveDemand, EmCommand, PlantState, StorageState

MSG_TYPES = [DriveDemand, StorageState, EmCommand, PlantState]

# The fields every message must carry, with their ROS types (the design's contract).
COMMON_FIELDS = {"header": "std_msgs/Header", "step": "uint64"}
EXPECTED_FIELDS: dict[type, dict[str, str]] = {
    DriveDemand: {
        "speed_mps": "double",
        "accel_mps2": "double",
        "grade": "double",
        "gear": "uint8",
        "omega_d_radps": "double",
        "tau_d_nm": "double",
        "p_d_w": "double",
        "p_l_w": "double",
        "omega_ice_radps": "double",
        "dt_s": "double",
        "clutch_slipping": "boolean",
        "omega_ring_radps": "double",
        "tau_ring_nm": "double",
    },
    StorageState: {
        "e_s_j": "double",
        "soe": "double",
        "e_cap_j": "double",
        "p_b_min_w": "double",
        "p_b_max_w": "double",
        "soe_min": "double",
        "soe_max": "double",
        "engine_state_valid": "boolean",
        "engine_running": "boolean",
        "engine_state_s": "double",
    },
    EmCommand: {
        "p_em_w": "double",
        "p_em1_w": "double",
        "p_em2_w": "double",
        "engine_on": "boolean",
        "p_s_w": "double",
        "lambda_gpj": "double",
        "mode": "uint8",
        "cost_gps": "double",
    },
    PlantState: {
        "t_s": "double",
        "fuel_rate_gps": "double",
        "fuel_total_g": "double",
        "p_m_w": "double",
        "p_em_w": "double",
        "p_e_w": "double",
        "p_b_w": "double",
        "p_s_w": "double",
        "p_brake_w": "double",
        "soe": "double",
        "e_s_j": "double",
        "omega_ice_radps": "double",
        "engine_on": "boolean",
        "mode": "uint8",
        "command_clamped": "boolean",
        "fallback_used": "boolean",
        "fallback_reason": "string",
        "distance_m": "double",
        "engine_held": "boolean",
        "engine_starts": "uint64",
    },
}


def _filled(msg_type: Any, seed: int) -> Any:
    """A message of ``msg_type`` with every field set to a distinct non-default value."""
    msg = msg_type()
    for i, (name, ros_type) in enumerate(msg_type.get_fields_and_field_types().items()):
        k = seed * 100 + i + 1
        if ros_type == "std_msgs/Header":
            value: Any = Header(
                stamp=Time(sec=1_700_000_000 + k, nanosec=123_456_789),
                frame_id=f"hev_{msg_type.__name__}",
            )
        elif ros_type == "double":
            value = -1234.5678 * k + 1e-9 * k  # negative, fractional: catches sign/precision
        elif ros_type == "boolean":
            value = True
        elif ros_type == "uint8":
            value = 200 + i % 50
        elif ros_type == "uint64":
            value = 2**63 + k  # above the int64 range
        elif ros_type == "string":
            value = f"stale command ({k}), 5 ms late: µ-test"
        else:
            raise AssertionError(f"{msg_type.__name__}.{name}: unhandled type {ros_type}")
        setattr(msg, name, value)
        assert getattr(msg, name) != getattr(msg_type(), name), name
    return msg


def _reliable_qos() -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


@pytest.mark.parametrize("msg_type", MSG_TYPES, ids=lambda t: t.__name__)
def test_fields_match_the_design(msg_type: Any) -> None:
    fields = msg_type.get_fields_and_field_types()
    assert fields == {**COMMON_FIELDS, **EXPECTED_FIELDS[msg_type]}


def test_em_command_mode_constants() -> None:
    modes = {n: getattr(EmCommand, n) for n in dir(EmCommand) if n.startswith("MODE_")}
    assert modes == {
        "MODE_BL": 0,
        "MODE_MA": 1,
        "MODE_C": 2,
        "MODE_MO": 3,
        "MODE_R": 4,
        "MODE_FALLBACK": 5,
    }


def test_every_message_round_trips_over_dds(rclpy_context: Any, spin_until: Any) -> None:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    qos = _reliable_qos()
    talker = Node("hev_msgs_talker", context=rclpy_context)
    listener = Node("hev_msgs_listener", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(talker)
    executor.add_node(listener)
    try:
        received: dict[type, list[Any]] = {t: [] for t in MSG_TYPES}
        pubs = {}
        subs = []
        for msg_type in MSG_TYPES:
            topic = f"/test/roundtrip/{msg_type.__name__}"
            pubs[msg_type] = talker.create_publisher(msg_type, topic, qos)
            subs.append(
                listener.create_subscription(msg_type, topic, received[msg_type].append, qos)
            )

        def matched() -> bool:
            return all(p.get_subscription_count() >= 1 for p in pubs.values()) and all(
                s.get_publisher_count() >= 1 for s in subs
            )

        assert spin_until(executor, matched, 20.0), "publishers and subscribers never matched"

        sent = {t: [_filled(t, seed) for seed in (1, 2, 3)] for t in MSG_TYPES}
        for msg_type, msgs in sent.items():
            for msg in msgs:
                pubs[msg_type].publish(msg)

        def all_arrived() -> bool:
            return all(len(received[t]) >= len(sent[t]) for t in MSG_TYPES)

        assert spin_until(executor, all_arrived, 20.0), {
            t.__name__: len(v) for t, v in received.items()
        }
        for msg_type in MSG_TYPES:
            assert len(received[msg_type]) == len(sent[msg_type])
            for got, want in zip(received[msg_type], sent[msg_type], strict=True):
                assert type(got) is msg_type
                for name in msg_type.get_fields_and_field_types():
                    g, w = getattr(got, name), getattr(want, name)
                    if isinstance(w, float):
                        assert math.copysign(1.0, g) == math.copysign(1.0, w), name
                    assert g == w, f"{msg_type.__name__}.{name}: got {g!r}, sent {w!r}"
                assert got == want
    finally:
        executor.shutdown()
        talker.destroy_node()
        listener.destroy_node()
