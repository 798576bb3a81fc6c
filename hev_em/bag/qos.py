"""rosbag2's ``offered_qos_profiles`` (what ``ros2 bag play`` offers), as ROS 2 Jazzy writes it.

Policies and version-9 maps are rosbags' (``rosbags.interfaces.Qos``,
``rosbags.rosbag2.metadata``); the MCAP channel metadata is that list as block-style YAML.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, fields
from enum import Enum
from typing import TYPE_CHECKING, Any

import yaml
from rosbags import interfaces
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

if TYPE_CHECKING:
    from rosbags.rosbag2.metadata import QosDict

DURATION_INFINITE_NS = 9_223_372_036_854_775_807  # RMW_DURATION_INFINITE
_POLICIES: dict[str, type[Enum]] = {
    "history": interfaces.QosHistory,
    "reliability": interfaces.QosReliability,
    "durability": interfaces.QosDurability,
    "liveliness": interfaces.QosLiveliness,
}
_DURATIONS = ("deadline_ns", "lifespan_ns", "liveliness_lease_duration_ns")


def _rosbags(key: str, value: Any) -> Any:
    """A field's value as rosbags' ``Qos`` holds it: policies as enums, durations as QosTime."""
    if key in _DURATIONS:
        if not 0 <= value <= DURATION_INFINITE_NS:
            raise ValueError(f"QoS {key} must be in 0..{DURATION_INFINITE_NS}")
        return interfaces.QosTime(*divmod(value, 1_000_000_000))
    if key not in _POLICIES:
        return value
    enum = _POLICIES[key]
    member = enum.__members__.get(value.upper()) if value == value.lower() else None
    if member is None:
        names = ", ".join(name.lower() for name in enum.__members__)
        raise ValueError(f"QoS {key} must be one of {names}; got {value!r}")
    return member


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
        if self.depth < 0:
            raise ValueError(f"QoS depth must be >= 0; got {self.depth}")
        self.to_qos()  # the policies must be rosbags' (rmw's) names, the durations in range

    def to_qos(self) -> interfaces.Qos:
        """The profile as rosbags' ``Qos`` (its fields in this class's order)."""
        return interfaces.Qos(*(_rosbags(f.name, getattr(self, f.name)) for f in fields(self)))

    @classmethod
    def from_rclpy(cls, profile: Any) -> QosProfile:
        """From an ``rclpy.qos.QoSProfile`` (e.g. ``TopicEndpointInfo.qos_profile``)."""
        kwargs: dict[str, Any] = {}
        for f in fields(cls):
            value = getattr(profile, f.name.removesuffix("_ns"))
            if f.name in _POLICIES:
                value = str(getattr(value, "name", value)).lower()
            elif f.name in _DURATIONS:
                value = min(max(int(getattr(value, "nanoseconds", value)), 0), DURATION_INFINITE_NS)
            kwargs[f.name] = value  # depth: int, avoid_ros_namespace_conventions: bool in rclpy
        return cls(**kwargs)


def render_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The ``offered_qos_profiles`` string as yaml-cpp writes it (``[]`` if empty, no final
    newline)."""
    return yaml.safe_dump(dump_qos_v9([p.to_qos() for p in profiles]), sort_keys=False).rstrip("\n")


def qos_profiles_yaml(depth: int = 10, **kwargs: Any) -> str:
    """One profile as ``ros2 bag record`` (Jazzy) stores a plain ``QoSProfile(depth)``;
    keyword arguments are :class:`QosProfile` fields."""
    return render_qos_profiles([QosProfile(depth=depth, **kwargs)])


def parse_qos_profiles(text: str) -> list[QosDict]:
    """An ``offered_qos_profiles`` string as version-9 maps (``""`` -> ``[]``); rosbags reads it,
    so integer policies of older bags come back as names. ValueError if it is not such a list."""
    try:
        profiles = parse_qos(text) if text.strip() else []
    except (ReaderError, KeyError, TypeError, AttributeError) as exc:  # not YAML, or no such list
        raise ValueError(f"offered_qos_profiles must be a YAML list of QoS maps ({exc})") from None
    return dump_qos_v9(profiles)
