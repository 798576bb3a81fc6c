"""The graph's topics for rclpy: names, message classes, QoS profiles and QoS incidents.

The table itself (name, type, offered and requested QoS as plain data) is
hev_em.messages.topics; this module resolves its types to generated message classes and its
QoS to rclpy profiles, makes every endpoint's QoS overridable by parameters (rclpy's
QoSOverridingOptions: ``qos_overrides.<fully qualified topic>.publisher.reliability``, ...),
and routes incompatible-QoS events to a node's QosIncidents (logged, and an ERROR on
/diagnostics naming the topic and the policy).
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPolicyKind,
    QoSProfile,
    ReliabilityPolicy,
    qos_policy_name_from_kind,
)
from rclpy.qos_overriding_options import InvalidQosOverridesError, QoSOverridingOptions

from hev_em.messages.topics import (
    BATTERY,
    CLOCK,
    CLOSED_LOOP,
    DIAGNOSTICS,
    DRIVE_DEMAND,
    EM_COMMAND,
    GRAPH,
    HEV_DEPTH,
    PLANT_STATE,
    RECORDER_DEPTH,
    Qos,
    clock_remap,
    find_recorded,
    resolved,
)
from hev_em.nodes.node_params import NodeConfigError

__all__ = [
    "BATTERY",
    "CLOCK",
    "CLOCK_QOS",
    "CLOSED_LOOP",
    "DIAGNOSTICS",
    "DIAGNOSTICS_QOS",
    "DRIVE_DEMAND",
    "EM_COMMAND",
    "GRAPH",
    "HEV_DEPTH",
    "HEV_QOS",
    "HEV_SUB_QOS",
    "PLANT_STATE",
    "RECORDER_DEPTH",
    "QosIncidents",
    "clock_remap",
    "find_recorded",
    "message_class",
    "publisher",
    "qos_profile",
    "resolved",
    "subscription",
]

#: The policies a parameter may override, on every endpoint of the graph.
OVERRIDABLE = (
    QoSPolicyKind.RELIABILITY,
    QoSPolicyKind.DURABILITY,
    QoSPolicyKind.HISTORY,
    QoSPolicyKind.DEPTH,
)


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


#: What the /hev publishers offer, and what the /hev subscriptions request.
HEV_QOS = qos_profile(GRAPH[DRIVE_DEMAND].offered)
HEV_SUB_QOS = qos_profile(GRAPH[DRIVE_DEMAND].requested)
CLOCK_QOS = qos_profile(GRAPH[CLOCK].offered)
DIAGNOSTICS_QOS = qos_profile(GRAPH[DIAGNOSTICS].offered)


class QosIncidents:
    """A node's incompatible-QoS events: each logged as an error, the latest per endpoint
    kept for /diagnostics (an ERROR while any is known)."""

    def __init__(self, node: Any) -> None:
        self._node = node
        #: (side, fully qualified topic) -> (policy name, endpoints so far)
        self.events: dict[tuple[str, str], tuple[str, int]] = {}

    def callback(self, side: str, topic: str) -> Any:
        """The event callback of one endpoint (`side`: publisher | subscription)."""

        def on_incompatible(info: Any) -> None:
            policy = qos_policy_name_from_kind(info.last_policy_kind)
            self.events[(side, topic)] = (policy, int(info.total_count))
            peer = "subscription" if side == "publisher" else "publisher"
            self._node.get_logger().error(
                f"incompatible QoS on {topic}: a {peer} does not match this node's {side} "
                f"(policy {policy}); no messages pass between them"
            )

        return on_incompatible

    def problem(self) -> str:
        """'' or the incidents in one line, e.g. 'incompatible QoS: subscription
        /hev/drive_demand (RELIABILITY)'."""
        if not self.events:
            return ""
        parts = [
            f"{side} {topic} ({policy})" for (side, topic), (policy, _n) in self.events.items()
        ]
        return "incompatible QoS: " + ", ".join(sorted(parts))

    def values(self) -> dict[str, str]:
        """Key-value pairs for /diagnostics: one per endpoint with an incident."""
        return {
            f"qos_incompatible {side} {topic}": f"{policy} ({n} endpoints)"
            for (side, topic), (policy, n) in sorted(self.events.items())
        }


def _check_overrides(qos: QoSProfile) -> SetParametersResult:
    ok = qos.depth >= 1 or qos.history == HistoryPolicy.KEEP_ALL
    return SetParametersResult(successful=ok, reason="" if ok else "depth must be >= 1")


_OVERRIDES = QoSOverridingOptions(OVERRIDABLE, callback=_check_overrides)


def _created(make: Any, topic: str) -> Any:
    """An endpoint made by `make()`; invalid QoS overrides become a NodeConfigError."""
    try:
        return make()
    except (InvalidQosOverridesError, RuntimeError, KeyError) as exc:
        raise NodeConfigError(f"parameter 'qos_overrides' of {topic}: {exc}") from None


def publisher(
    node: Any, topic: str, incidents: QosIncidents | None = None, *, lifecycle: bool = False
) -> Any:
    """A publisher of a graph topic with the table's type and offered QoS (overridable);
    its incompatible-QoS events go to `incidents`. `lifecycle`: a LifecyclePublisher."""
    t = GRAPH[topic]
    fq = node.resolve_topic_name(topic)
    events = PublisherEventCallbacks(
        incompatible_qos=incidents.callback("publisher", fq) if incidents else None
    )
    create = node.create_lifecycle_publisher if lifecycle else node.create_publisher
    return _created(
        lambda: create(
            message_class(t.type),
            topic,
            qos_profile(t.offered),
            event_callbacks=events,
            qos_overriding_options=_OVERRIDES,
        ),
        fq,
    )


def subscription(
    node: Any,
    topic: str,
    callback: Any,
    incidents: QosIncidents | None = None,
    *,
    raw: bool = False,
    depth: int | None = None,
) -> Any:
    """A subscription to a graph topic with the table's type and requested QoS
    (overridable; `depth` instead of the table's, e.g. a recorder's deeper queue); its
    incompatible-QoS events go to `incidents`."""
    t = GRAPH[topic]
    requested = t.requested if depth is None else dataclasses.replace(t.requested, depth=depth)
    fq = node.resolve_topic_name(topic)
    events = SubscriptionEventCallbacks(
        incompatible_qos=incidents.callback("subscription", fq) if incidents else None
    )
    return _created(
        lambda: node.create_subscription(
            message_class(t.type),
            topic,
            callback,
            qos_profile(requested),
            raw=raw,
            event_callbacks=events,
            qos_overriding_options=_OVERRIDES,
        ),
        fq,
    )
