"""/diagnostics for the hev_em nodes: one status per node, its counters as key-value pairs.

The status is named after the node's fully qualified name (``/em_node``, ``/car1/em_node``),
so a renamed or namespaced node is told apart. Levels: OK; WARN for something the node
answered (malformed input, a fallback); ERROR for an incompatible QoS or a storm (at least
STORM_COUNT of the last STORM_WINDOW steps fell back or were clamped); STALE for an active
em_node without demands. The stamp is the node's clock: with use_sim_time, /clock's timeline,
as every other message of a simulated run.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.publisher import Publisher

#: A storm: at least STORM_COUNT of the last STORM_WINDOW steps fell back (or were clamped).
STORM_WINDOW = 20
STORM_COUNT = 10


class Storm:
    """The last STORM_WINDOW steps, each flagged bad (fallback, clamp) or not."""

    def __init__(self) -> None:
        self._last: deque[bool] = deque(maxlen=STORM_WINDOW)

    def add(self, bad: bool) -> None:
        self._last.append(bad)

    def clear(self) -> None:
        self._last.clear()

    @property
    def raging(self) -> bool:
        return sum(self._last) >= STORM_COUNT


def status(
    level: bytes, node: Node, hardware_id: str, message: str, values: Mapping[str, str]
) -> DiagnosticStatus:
    """A DiagnosticStatus of `node`, named by its fully qualified name, whose values are
    `values` in their order."""
    return DiagnosticStatus(
        level=level,
        name=node.get_fully_qualified_name(),
        hardware_id=hardware_id,
        message=message,
        values=[KeyValue(key=k, value=v) for k, v in values.items()],
    )


def publish(
    node: Node, publisher: Publisher, st: DiagnosticStatus, stamp: Time | None = None
) -> None:
    """Publish one status, stamped `stamp` or else with the node's clock (sim time under
    use_sim_time)."""
    arr = DiagnosticArray(status=[st])
    arr.header.stamp = stamp if stamp is not None else node.get_clock().now().to_msg()
    publisher.publish(arr)
