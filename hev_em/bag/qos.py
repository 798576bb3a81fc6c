"""rosbag2's ``offered_qos_profiles`` (what ``ros2 bag play`` offers), as ROS 2 Jazzy writes it.

Profiles, policy names and version-9 maps are rosbags' (``rosbags.interfaces.Qos``,
``rosbags.rosbag2.metadata``). Ours is the text: yaml-cpp's block style, as the MCAP channel
metadata string; metadata.yaml holds the list itself.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any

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
DURATION_UNSPECIFIED_NS = 0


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

    def to_dict(self) -> dict[str, Any]:
        """The profile as rosbag2's version-9 YAML map, keys in rosbag2's order."""
        return dict(dump_qos_v9([self.to_qos()])[0])

    @classmethod
    def from_rclpy(cls, profile: Any) -> QosProfile:
        """From an ``rclpy.qos.QoSProfile`` (e.g. ``TopicEndpointInfo.qos_profile``)."""

        def name(key: str) -> str:
            value = getattr(profile, key)
            return str(getattr(value, "name", value)).lower()

        def ns(key: str) -> int:
            duration = getattr(profile, key)
            return min(
                max(int(getattr(duration, "nanoseconds", duration)), 0), DURATION_INFINITE_NS
            )

        return cls(
            history=name("history"),
            depth=int(profile.depth),
            reliability=name("reliability"),
            durability=name("durability"),
            deadline_ns=ns("deadline"),
            lifespan_ns=ns("lifespan"),
            liveliness=name("liveliness"),
            liveliness_lease_duration_ns=ns("liveliness_lease_duration"),
            avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
        )


def render_qos_profiles(profiles: Iterable[QosProfile | Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` string: yaml-cpp's block style, no trailing newline.

    An empty list renders as ``[]`` (what yaml-cpp dumps for an empty sequence).
    """
    lines: list[str] = []
    for profile in profiles:
        item = profile.to_dict() if isinstance(profile, QosProfile) else dict(profile)
        for i, (key, value) in enumerate(item.items()):
            if isinstance(value, Mapping):
                lines.append(f"{'  ' if i else '- '}{key}:")
                lines.extend(f"    {k}: {v}" for k, v in value.items())
            else:
                text = str(value).lower() if isinstance(value, bool) else str(value)
                lines.append(f"{'  ' if i else '- '}{key}: {text}")
    return "\n".join(lines) if lines else "[]"


def qos_profiles_yaml(depth: int = 10, **kwargs: Any) -> str:
    """One profile as rosbag2 (Jazzy) writes it: keep_last(depth), reliable, volatile.

    Durations default to infinite and liveliness to ``automatic``: what Fast DDS reports for a
    publisher created with a plain ``QoSProfile(depth=...)``, so what ``ros2 bag record`` stores.
    Keyword arguments are :class:`QosProfile` fields.
    """
    return render_qos_profiles([QosProfile(depth=depth, **kwargs)])


def qos_list(text: str) -> list[Qos]:
    """rosbags' ``Qos`` of each profile in an ``offered_qos_profiles`` string (``""`` -> ``[]``).

    Raises ValueError if the text is not a YAML list of complete profile maps.
    """
    try:
        return parse_qos(text) if text.strip() else []
    except ReaderError as exc:
        raise ValueError(f"offered_qos_profiles is not valid YAML: {exc}") from None
    except (KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"offered_qos_profiles must be a YAML list of QoS maps ({exc})") from None


def parse_qos_profiles(text: str) -> list[dict[str, Any]]:
    """The profiles of an ``offered_qos_profiles`` string as version-9 maps (``""`` -> ``[]``).

    rosbags reads it, so integer policies of older bags come back as names.
    """
    return [dict(profile) for profile in dump_qos_v9(qos_list(text))]
