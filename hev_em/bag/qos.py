"""rosbag2's ``offered_qos_profiles`` (what ``ros2 bag play`` offers), as ROS 2 Jazzy writes it.

Profiles, policy names and version-9 maps are rosbags' (``rosbags.interfaces.Qos``,
``rosbags.rosbag2.metadata``). The MCAP channel metadata is that list as yaml-cpp's block-style
text; metadata.yaml holds the list itself.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum
from typing import Any

import yaml
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

DURATION_INFINITE_NS = 9_223_372_036_854_775_807  # RMW_DURATION_INFINITE


def _policy(enum: type[Enum], key: str, value: str) -> Any:
    member = enum.__members__.get(value.upper()) if value == value.lower() else None
    if member is None:
        names = ", ".join(name.lower() for name in enum.__members__)
        raise ValueError(f"QoS {key} must be one of {names}; got {value!r}")
    return member


def _time(ns: int) -> QosTime:
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile in rosbag2's terms (durations in ns, policies as rmw names)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        self.to_qos()  # the policies must be rosbags' (rmw's) names
        if self.depth < 0:
            raise ValueError(f"QoS depth must be >= 0; got {self.depth}")
        for key in ("deadline_ns", "lifespan_ns", "liveliness_lease_duration_ns"):
            if not 0 <= getattr(self, key) <= DURATION_INFINITE_NS:
                raise ValueError(f"QoS {key} must be in 0..{DURATION_INFINITE_NS}")

    def to_qos(self) -> Qos:
        """The profile as rosbags' ``Qos``."""
        return Qos(
            _policy(QosHistory, "history", self.history),
            self.depth,
            _policy(QosReliability, "reliability", self.reliability),
            _policy(QosDurability, "durability", self.durability),
            _time(self.deadline_ns),
            _time(self.lifespan_ns),
            _policy(QosLiveliness, "liveliness", self.liveliness),
            _time(self.liveliness_lease_duration_ns),
            self.avoid_ros_namespace_conventions,
        )

    @classmethod
    def from_rclpy(cls, profile: Any) -> QosProfile:
        """From an ``rclpy.qos.QoSProfile`` (e.g. ``TopicEndpointInfo.qos_profile``)."""

        def name(policy: Any) -> str:
            return str(getattr(policy, "name", policy)).lower()

        def ns(duration: Any) -> int:
            nanoseconds = int(getattr(duration, "nanoseconds", duration))
            return min(max(nanoseconds, 0), DURATION_INFINITE_NS)

        return cls(
            history=name(profile.history),
            depth=int(profile.depth),
            reliability=name(profile.reliability),
            durability=name(profile.durability),
            deadline_ns=ns(profile.deadline),
            lifespan_ns=ns(profile.lifespan),
            liveliness=name(profile.liveliness),
            liveliness_lease_duration_ns=ns(profile.liveliness_lease_duration),
            avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
        )


def render_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The ``offered_qos_profiles`` string as yaml-cpp writes it (``[]`` if empty, no final
    newline)."""
    maps = dump_qos_v9([profile.to_qos() for profile in profiles])
    return yaml.safe_dump(maps, sort_keys=False).rstrip("\n")


def qos_profiles_yaml(depth: int = 10, **kwargs: Any) -> str:
    """One profile as ``ros2 bag record`` (Jazzy, Fast DDS) stores a plain ``QoSProfile(depth)``.

    Keyword arguments are :class:`QosProfile` fields.
    """
    return render_qos_profiles([QosProfile(depth=depth, **kwargs)])


def parse_qos_profiles(text: str) -> list[dict[str, Any]]:
    """An ``offered_qos_profiles`` string as version-9 maps (``""`` -> ``[]``); rosbags reads it,
    so integer policies of older bags come back as names. ValueError if it is not such a list."""
    try:
        profiles = parse_qos(text) if text.strip() else []
    except ReaderError as exc:
        raise ValueError(f"offered_qos_profiles is not valid YAML: {exc}") from None
    except (KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"offered_qos_profiles must be a YAML list of QoS maps ({exc})") from None
    return [dict(profile) for profile in dump_qos_v9(profiles)]
