"""The graph's topics for rclpy: names, message classes and QoS profiles.

The table itself (name, type, QoS as plain data) is hev_em.messages.topics; this module
resolves its types to generated message classes and its QoS to rclpy profiles.
"""

from __future__ import annotations

import importlib
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hev_em.messages.topics import (
    BATTERY,
    CLOCK,
    DIAGNOSTICS,
    DRIVE_DEMAND,
    EM_COMMAND,
    GRAPH,
    HEV_DEPTH,
    PLANT_STATE,
    Qos,
)

__all__ = [
    "BATTERY",
    "CLOCK",
    "CLOCK_QOS",
    "DIAGNOSTICS",
    "DIAGNOSTICS_QOS",
    "DRIVE_DEMAND",
    "EM_COMMAND",
    "GRAPH",
    "HEV_DEPTH",
    "HEV_QOS",
    "PLANT_STATE",
    "message_class",
    "publisher",
    "qos_profile",
    "subscription",
]


def qos_profile(qos: Qos) -> QoSProfile:
    """The rclpy profile of a table QoS."""
    return QoSProfile(
        history=HistoryPolicy[qos.history.upper()],
        depth=qos.depth,
        reliability=ReliabilityPolicy[qos.reliability.upper()],
        durability=DurabilityPolicy[qos.durability.upper()],
    )


def message_class(type_name: str) -> type:
    """The generated class of ``pkg/msg/Type``; ImportError or AttributeError if missing."""
    pkg, _, name = type_name.replace("/msg/", "/").partition("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


HEV_QOS = qos_profile(GRAPH[DRIVE_DEMAND].qos)
CLOCK_QOS = qos_profile(GRAPH[CLOCK].qos)
DIAGNOSTICS_QOS = qos_profile(GRAPH[DIAGNOSTICS].qos)


def publisher(node: Any, topic: str) -> Any:
    """A publisher of a graph topic, with the table's type and QoS."""
    t = GRAPH[topic]
    return node.create_publisher(message_class(t.type), topic, qos_profile(t.qos))


def subscription(node: Any, topic: str, callback: Any, *, raw: bool = False) -> Any:
    """A subscription to a graph topic, with the table's type and QoS."""
    t = GRAPH[topic]
    return node.create_subscription(
        message_class(t.type), topic, callback, qos_profile(t.qos), raw=raw
    )
