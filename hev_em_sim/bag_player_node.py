"""ROS 2 node bag_player_node: replays topics of an MCAP bag (rosbag2 layout).

Messages go out as the CDR bytes the bag holds (raw publishers), in log-time order, paced
by their log times divided by ``rate``. The default topics, hev/drive_demand, hev/battery
and /clock, replay the plant's side of a recording, so em_node can be driven by a recorded
demand stream; a bag written by mcap_logger_node (sim-time log times) replays at
``rate`` simulated seconds per wall second.

Names: a graph topic (``hev/battery``) is read from the bag's channel of that name in the
root namespace (``/hev/battery``, what every bag recorded so far holds) or else from the one
namespaced channel that ends in it (``/car1/hev/battery``), and published under the relative
name, so ``__ns:=/car2`` replays a recording into /car2/hev/... Other topics are replayed
under their recorded name.

Nothing spins: a one-shot wall timer is re-armed for the next message due.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from hev_em.bag import BagError, BagReader, SchemaError, parse_qos_profiles, schema_text
from hev_em.bag.schema import parse_schema_text
from hev_em.nodes import topics
from hev_em.nodes.node_params import NodeConfigError, declare_params, node_main
from hev_em.nodes.param_table import Param, ParamTable

NODE_NAME = "bag_player_node"
_POLL_S = 0.02

PARAMS = ParamTable(
    NODE_NAME,
    "Bag player: replays the topics of an MCAP bag (drive cycles, or a recorded demand "
    "stream into em_node).",
    (
        Param("path", str, "", "the bag: a .mcap file or a bag directory", required=True),
        Param(
            "topics",
            list,
            [topics.DRIVE_DEMAND, topics.BATTERY, topics.CLOCK],
            "topics to replay; ['all'] = every topic in the bag",
        ),
        Param("rate", float, 1.0, "log-time seconds per wall second", (1e-3, 1e6)),
        Param(
            "min_subscribers",
            int,
            1,
            "readers of the first replayed topic to wait for before starting",
            (0, 100),
        ),
        Param("start_timeout_s", float, 10.0, "longest wait for the readers [s]", (0.0, 3600.0)),
        Param("exit_at_end", bool, True, "exit after the last message"),
    ),
)
__doc__ = PARAMS.docstring(__doc__)


def _qos_for(topic: str, offered: str) -> QoSProfile:
    """The graph's QoS for its own topics; otherwise reliability/durability as recorded."""
    if topic in topics.GRAPH:
        return topics.qos_profile(topics.GRAPH[topic].offered)
    qos = QoSProfile(depth=100)
    profiles = parse_qos_profiles(offered) if offered else []
    if profiles:
        if profiles[0].get("reliability") == "best_effort":
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if profiles[0].get("durability") == "transient_local":
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def _graph_name(name: str) -> str:
    """The graph's (relative) name for a topic given as '/hev/battery' or 'hev/battery'."""
    rel = name.lstrip("/")
    return rel if name not in topics.GRAPH and rel in topics.GRAPH else name


def _channel(name: str, available: dict[str, str]) -> str:
    """The bag channel that holds topic `name` ('' + name itself if none does)."""
    if name in available:
        return name
    found = topics.find_recorded(_graph_name(name), available)
    return found if found is not None else name


def _published_name(channel: str) -> str:
    """'/hev/battery' and '/car1/hev/battery' replay on hev/battery, '/car1/clock' on /clock
    (remapped as the player's vehicle wants); others as recorded."""
    for t in topics.GRAPH:
        if channel.endswith(t if t.startswith("/") else "/" + t):
            return t
    return channel


def _message_class(type_name: str) -> type:
    """The generated class of ``pkg/msg/Type`` (the bag's topic type)."""
    try:
        return topics.message_class(type_name)
    except (ImportError, AttributeError):
        raise NodeConfigError(
            f"parameter 'topics': message type {type_name} is not installed"
        ) from None


def _schema_mismatch(reader: Any, type_name: str) -> str:
    """Why the bag's definition of ``type_name`` is not the installed one ('' if it is).

    The player publishes the bag's CDR bytes as they are: bytes written against another
    definition would not decode at the subscriber (rmw drops them, with no count anywhere).
    """
    try:
        installed = parse_schema_text(type_name, schema_text(type_name))
    except SchemaError as exc:
        return f"{type_name} is not installed ({exc})"
    try:
        recorded = parse_schema_text(type_name, reader.schema_text(type_name))
    except SchemaError as exc:
        return f"its schema of {type_name} cannot be parsed ({exc})"
    for name, fields in installed.items():
        if recorded.get(name) != fields:
            want = ", ".join(field for field, _ in fields)
            got = ", ".join(field for field, _ in recorded.get(name, [])) or "missing"
            return f"its {name} is not the installed one (fields {got}; installed: {want})"
    return ""


class BagPlayerNode(Node):
    """Publishes a bag's messages at their (scaled) log times."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        params = declare_params(self, PARAMS)
        path, wanted = params["path"], params["topics"]
        self.rate = params["rate"]
        self.min_subscribers = params["min_subscribers"]
        self.start_timeout_s = params["start_timeout_s"]
        self.exit_at_end = params["exit_at_end"]
        try:
            reader = BagReader(path)
            available = reader.topics()
            if [t for t in wanted if t != "all"]:
                # recorded channel -> the name published (graph topics relative)
                channels = {_channel(t, available): _graph_name(t) for t in wanted if t != "all"}
            else:
                channels = {c: _published_name(c) for c in available}
            missing = [t for c, t in channels.items() if c not in available]
            if missing:
                raise NodeConfigError(
                    f"parameter 'topics': {', '.join(missing)} not in {path} "
                    f"(it has {', '.join(available)})"
                )
            for c in channels:
                problem = _schema_mismatch(reader, available[c])
                if problem:
                    raise NodeConfigError(f"parameter 'path': {path}: {c}: {problem}")
            raw = list(reader.raw_messages(list(channels)))
        except BagError as exc:
            raise NodeConfigError(f"parameter 'path': {exc}") from None
        raw.sort(key=lambda m: m.log_time_ns)  # stable: same-time messages keep file order
        self._messages = [(channels[m.topic], m.log_time_ns, m.msg) for m in raw]
        self._pubs = {
            t: self.create_publisher(
                _message_class(available[c]), t, _qos_for(t, reader.qos_profiles(c))
            )
            for c, t in channels.items()
        }
        chosen = list(self._pubs)
        self._first_topic = chosen[0]
        self.finished: Future = Future()
        self.published = 0
        self._next = 0
        self._t0_log_ns = self._messages[0][1] if self._messages else 0
        self._t0_wall = 0.0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(1.0, self._on_timer, clock=steady, autostart=False)
        self._created = time.monotonic()
        self._poll = self.create_timer(_POLL_S, self._on_poll, clock=steady)
        self.get_logger().info(
            f"{len(self._messages)} messages on {', '.join(chosen)} from {path}, rate {self.rate:g}"
        )

    def _on_poll(self) -> None:
        matched = self._pubs[self._first_topic].get_subscription_count() >= self.min_subscribers
        if not matched and time.monotonic() - self._created < self.start_timeout_s:
            return
        self._poll.cancel()
        self._t0_wall = time.monotonic()
        self._on_timer()

    def _on_timer(self) -> None:
        """Publish everything due, then sleep (in the executor) until the next message."""
        self._timer.cancel()
        elapsed_ns = (time.monotonic() - self._t0_wall) * 1e9 * self.rate
        msgs = self._messages
        while self._next < len(msgs) and msgs[self._next][1] - self._t0_log_ns <= elapsed_ns:
            topic, _, data = msgs[self._next]
            self._pubs[topic].publish(data)
            self._next += 1
            self.published += 1
        if self._next >= len(msgs):
            self.get_logger().info(f"replayed {self.published} messages")
            if not self.finished.done():
                self.finished.set_result(self.published)
            return
        due_ns = (msgs[self._next][1] - self._t0_log_ns - elapsed_ns) / self.rate
        self._timer.timer_period_ns = max(int(due_ns), 1)
        self._timer.reset()

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait until reliable readers acknowledged everything (before exit)."""
        for pub in self._pubs.values():
            pub.wait_for_all_acked(Duration(seconds=timeout_s))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``bag_player_node``; ROS arguments (``--ros-args ...``) are left for rclpy."""
    return node_main(PARAMS, argv, BagPlayerNode, until_finished=True)


if __name__ == "__main__":
    sys.exit(main())
