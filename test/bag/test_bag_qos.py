"""offered_qos_profiles: the exact text rosbag2 (Jazzy, yaml-cpp) writes, and parsing it back."""

from __future__ import annotations

from typing import Any

import pytest
import yaml

from hev_em.bag.qos import (
    DURATION_INFINITE_NS,
    QosProfile,
    parse_qos_profiles,
    qos_profiles_yaml,
    render_qos_profiles,
)

JAZZY_RELIABLE_10 = """\
- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""


def test_default_profile_text_matches_rosbag2_jazzy() -> None:
    assert qos_profiles_yaml(10) == JAZZY_RELIABLE_10


def test_keys_and_values_parse_back() -> None:
    text = qos_profiles_yaml(
        1, reliability="best_effort", durability="transient_local", deadline_ns=1_500_000_000
    )
    (profile,) = parse_qos_profiles(text)
    assert list(profile) == [
        "history",
        "depth",
        "reliability",
        "durability",
        "deadline",
        "lifespan",
        "liveliness",
        "liveliness_lease_duration",
        "avoid_ros_namespace_conventions",
    ]
    assert profile["depth"] == 1
    assert profile["reliability"] == "best_effort"
    assert profile["durability"] == "transient_local"
    assert profile["deadline"] == {"sec": 1, "nsec": 500_000_000}
    assert profile["avoid_ros_namespace_conventions"] is False
    assert yaml.safe_load(text) == parse_qos_profiles(qos_profiles_yaml(**_kwargs(profile)))


def _kwargs(profile: dict[str, Any]) -> dict[str, Any]:
    def ns(d: object) -> int:
        assert isinstance(d, dict)
        return int(d["sec"]) * 1_000_000_000 + int(d["nsec"])

    return {
        "history": profile["history"],
        "depth": profile["depth"],
        "reliability": profile["reliability"],
        "durability": profile["durability"],
        "deadline_ns": ns(profile["deadline"]),
        "lifespan_ns": ns(profile["lifespan"]),
        "liveliness": profile["liveliness"],
        "liveliness_lease_duration_ns": ns(profile["liveliness_lease_duration"]),
        "avoid_ros_namespace_conventions": profile["avoid_ros_namespace_conventions"],
    }


def test_several_and_no_profiles() -> None:
    two = render_qos_profiles([QosProfile(depth=1), QosProfile(depth=5, reliability="best_effort")])
    assert [p["depth"] for p in parse_qos_profiles(two)] == [1, 5]
    assert render_qos_profiles([]) == "[]"
    assert parse_qos_profiles("[]") == []
    assert parse_qos_profiles("") == []


@pytest.mark.parametrize(
    "kwargs",
    [
        {"reliability": "sometimes"},
        {"durability": "forever"},
        {"history": "keep_some"},
        {"depth": -1},
        {"deadline_ns": -1},
        {"lifespan_ns": DURATION_INFINITE_NS + 1},
    ],
)
def test_invalid_profiles_are_rejected(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        QosProfile(**kwargs)  # type: ignore[arg-type]


def test_parse_rejects_non_lists() -> None:
    for bad in ("history: keep_last", "- 1\n- 2", "{a: ["):
        with pytest.raises(ValueError):
            parse_qos_profiles(bad)


def test_from_rclpy_profile() -> None:
    from rclpy.duration import Infinite
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    rclpy_profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=7,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        liveliness=LivelinessPolicy.AUTOMATIC,
        deadline=Infinite,
    )
    profile = QosProfile.from_rclpy(rclpy_profile)
    assert profile.history == "keep_last"
    assert profile.depth == 7
    assert profile.reliability == "best_effort"
    assert profile.durability == "transient_local"
    assert profile.liveliness == "automatic"
    assert profile.deadline_ns == DURATION_INFINITE_NS
    assert profile.lifespan_ns == 0  # rclpy's default: unspecified
    assert "deadline:\n    sec: 9223372036\n    nsec: 854775807" in render_qos_profiles([profile])
