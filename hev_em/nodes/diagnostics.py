"""/diagnostics for the hev_em nodes: one status per node, its counters as key-value pairs."""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.publisher import Publisher


def status(
    level: bytes, name: str, hardware_id: str, message: str, values: Mapping[str, str]
) -> DiagnosticStatus:
    """A DiagnosticStatus whose values are `values` in their order."""
    return DiagnosticStatus(
        level=level,
        name=name,
        hardware_id=hardware_id,
        message=message,
        values=[KeyValue(key=k, value=v) for k, v in values.items()],
    )


def publish(node: Node, publisher: Publisher, st: DiagnosticStatus) -> None:
    """Publish one status, stamped with the node's clock."""
    arr = DiagnosticArray(status=[st])
    arr.header.stamp = node.get_clock().now().to_msg()
    publisher.publish(arr)
