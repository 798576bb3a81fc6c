"""rosbag2's ``offered_qos_profiles``, as ROS 2 Jazzy writes it (bag metadata version 9).

rosbag2 stores the QoS profiles the publishers of a topic offered, so ``ros2 bag play`` can
offer the same. The profile type, the policy names and the version-9 maps come from rosbags
(``rosbags.interfaces.Qos``, ``rosbags.rosbag2.metadata``). What is ours is the text: Jazzy
renders the list with yaml-cpp in block style, each duration a ``sec``/``nsec`` map; in the
MCAP channel metadata that text is one string, in metadata.yaml the list itself.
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

# RMW_DURATION_INFINITE: what DDS reports for "no deadline / lifespan / lease".
DURATION_INFINITE_NS = 9_223_372_036_854_775_807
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
        self.to_qos()  # the policy names must be rosbags' (rmw's) names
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

        def policy(value: Any) -> str:
            return str(getattr(value, "name", value)).lower()

        def ns(duration: Any) -> int:
            value = int(getattr(duration, "nanoseconds", duration))
            return min(max(value, 0), DURATION_INFINITE_NS)

        return cls(
            history=policy(profile.history),
            depth=int(profile.depth),
            reliability=policy(profile.reliability),
            durability=policy(profile.durability),
            deadline_ns=ns(profile.deadline),
            lifespan_ns=ns(profile.lifespan),
            liveliness=policy(profile.liveliness),
            liveliness_lease_duration_ns=ns(profile.liveliness_lease_duration),
            avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
        )


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def render_qos_profiles(profiles: Iterable[QosProfile | Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` string: yaml-cpp's block style, no trailing newline.

    An empty list renders as ``[]`` (what yaml-cpp dumps for an empty sequence).
    """
    lines: list[str] = []
    for profile in profiles:
        item = profile.to_dict() if isinstance(profile, QosProfile) else dict(profile)
        for i, (key, value) in enumerate(item.items()):
            lead = "  " if i else "- "
            if isinstance(value, Mapping):
                lines.append(f"{lead}{key}:")
                lines.extend(f"    {k}: {_scalar(v)}" for k, v in value.items())
            else:
                lines.append(f"{lead}{key}: {_scalar(value)}")
    return "\n".join(lines) if lines else "[]"


def qos_profiles_yaml(
    depth: int = 10,
    *,
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
    **kwargs: Any,
) -> str:
    """One reliable/volatile/keep_last(depth) profile as rosbag2 (Jazzy) writes it.

    Durations default to infinite and liveliness to ``automatic``: what Fast DDS reports for a
    publisher created with a plain ``QoSProfile(depth=...)``, so what ``ros2 bag record`` stores.
    Extra keyword arguments are :class:`QosProfile` fields.
    """
    profile = QosProfile(
        history=history, depth=depth, reliability=reliability, durability=durability, **kwargs
    )
    return render_qos_profiles([profile])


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


__all__ = [
    "DURATION_INFINITE_NS",
    "DURATION_UNSPECIFIED_NS",
    "QosProfile",
    "parse_qos_profiles",
    "qos_list",
    "qos_profiles_yaml",
    "render_qos_profiles",
]
