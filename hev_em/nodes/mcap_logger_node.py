"""ROS 2 node mcap_logger_node: records the hev_em topics to a rosbag2-compatible MCAP bag.

Each topic is recorded under the fully qualified name it resolves to (``/hev/battery``, or
``/car1/hev/battery`` under ``__ns:=/car1``), as ``ros2 bag record`` names it. Its
subscriptions request reliable, volatile (overridable by parameters), so any ordinary
publisher is recorded; an incompatible QoS is logged and an ERROR on /diagnostics.

Subscriptions are raw (the CDR bytes DDS delivered), so the bag holds exactly what was
published, with no decode/encode round trip. The log time of a message is, with
``time_source: sim`` (default), its own header stamp, i.e. simulation time, so a lockstep
run gives the same bag however fast it ran and lines up with ``hev-em simulate --record``;
topics without a simulation stamp (/diagnostics) get the latest simulation time seen.
``time_source: wall`` logs the receive time, as ``ros2 bag record`` does. The publish time
is the sender's source timestamp.

The bag is closed (summary, metadata.yaml) on SIGINT/SIGTERM or when the node is destroyed.
With ``vehicle`` set (bringup sets the plant's), the bag carries that vehicle from its start
as the MCAP metadata record ``hev_em.vehicle`` (hev_em.model.identity), so `hev-em compare`
needs nothing but the bag.
"""

from __future__ import annotations

import struct
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile

from hev_em.bag import BagWriter, QosProfile, render_qos_profiles
from hev_em.model import identity
from hev_em.model.params import ConfigError, VehicleParams, load_vehicle
from hev_em.nodes import diagnostics, topics
from hev_em.nodes.node_params import NodeConfigError, declare_params, node_main
from hev_em.nodes.param_table import Param, ParamTable

NODE_NAME = "mcap_logger_node"
#: Longest the executor waits without waking (to notice a shutdown) [s].
_WAKE_S = 0.5

PARAMS = ParamTable(
    NODE_NAME,
    "MCAP logger: records the topics of the hev_em graph (hev/drive_demand, hev/battery, "
    "hev/em_command, hev/plant_state, /clock, /diagnostics) to a rosbag2-compatible MCAP "
    "file. Stops and closes the bag on Ctrl-C.",
    (
        Param(
            "path",
            str,
            "",
            "output: a .mcap file, or a rosbag2 bag directory (with metadata.yaml)",
            required=True,
        ),
        Param(
            "vehicle",
            str,
            "",
            "vehicle YAML of the recorded plant, written to the bag's metadata (hev_em.vehicle)"
            " for hev-em compare; '' = record no vehicle (the logger cannot tell which it is)",
        ),
        Param("topics", list, list(topics.GRAPH), "topics to record (of the hev_em graph)"),
        Param("overwrite", bool, False, "replace an existing bag"),
        Param("compression", str, "zstd", "chunk compression", choices=("zstd", "lz4", "none")),
        Param(
            "streaming",
            bool,
            True,
            "write straight to the target, flushing each chunk (crash-recoverable); "
            "false: atomic, the bag appears only when closed",
        ),
        Param(
            "time_source",
            str,
            "sim",
            "log time: sim (header stamps) or wall (receive time)",
            choices=("sim", "wall"),
        ),
    ),
)
__doc__ = PARAMS.docstring(__doc__)


def _graph_name(name: str) -> str:
    """A graph topic's table name: 'hev/battery' for '/hev/battery' too (the names before
    the /hev topics were relative)."""
    rel = name.lstrip("/")
    return rel if name not in topics.GRAPH and rel in topics.GRAPH else name


def _vehicle(path: str) -> VehicleParams | None:
    """The `vehicle` parameter's file, validated; None for ''."""
    if not path:
        return None
    try:
        return load_vehicle(path)
    except ConfigError as exc:
        raise NodeConfigError(f"parameter 'vehicle': {exc}") from None


def _shown_path(path: str) -> str:
    """A file's path for the record: relative to the working directory when inside it (a
    bundled bag should not name the machine it was made on)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return path


def stamp_ns(cdr: bytes) -> int | None:
    """The leading time stamp of a serialized message (Header.stamp or Time), in ns.

    CDR: a 4-byte encapsulation header (byte 1 odd = little endian), then int32 sec and
    uint32 nanosec. Reading it here avoids deserializing every message.
    """
    if len(cdr) < 12:
        return None
    sec, nanosec = struct.unpack_from("<iI" if cdr[1] & 1 else ">iI", cdr, 4)
    return sec * 1_000_000_000 + nanosec if sec >= 0 else None


class McapLoggerNode(Node):
    """Writes every message of the chosen topics, as received, to one bag."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        params = declare_params(self, PARAMS)
        path, wanted = params["path"], params["topics"]
        wanted = [_graph_name(t) for t in wanted]
        unknown = [t for t in wanted if t not in topics.GRAPH]
        if unknown:
            raise NodeConfigError(
                f"parameter 'topics': {', '.join(unknown)} not in the graph "
                f"({', '.join(topics.GRAPH)})"
            )
        overwrite, compression = params["overwrite"], params["compression"]
        streaming = params["streaming"]
        self.time_source = params["time_source"]
        vehicle = _vehicle(params["vehicle"])  # before the bag exists: a bad file writes none
        target = Path(path)
        kwargs_w = {"overwrite": overwrite, "compression": compression, "atomic": not streaming}
        try:
            if target.suffix == ".mcap":
                self.writer = BagWriter(target, **kwargs_w)
            else:
                self.writer = BagWriter.open_dir(target, **kwargs_w)
        except (OSError, ValueError) as exc:
            raise NodeConfigError(f"parameter 'path': {exc}") from None
        self.counts: dict[str, int] = {t: 0 for t in wanted}  # by graph name
        self.incidents = topics.QosIncidents(self)
        self._diag_pub = None
        self._sim_ns = 0
        try:  # a Ctrl-C from here on must still leave a finished bag
            if vehicle is not None:  # first, so a crashed recording keeps it
                data = identity.to_metadata(vehicle, _shown_path(params["vehicle"]))
                self.writer.add_metadata(identity.METADATA_NAME, data)
            for topic in wanted:
                t = topics.GRAPH[topic]
                cb = self._callback(topic, t.type, topics.qos_profile(t.offered), t.sim_stamped)
                topics.subscription(
                    self, topic, cb, self.incidents, raw=True, depth=topics.RECORDER_DEPTH
                )
            # rclpy can miss waking the executor when a signal shuts the context down (SIGTERM
            # to an idle logger hung in about 1 of 12 tries, until a message came); a no-op
            # timer makes the wait return, and the shutdown be seen, within _WAKE_S.
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(_WAKE_S, self._on_wake, clock=steady)
            self._diag_pub = topics.publisher(self, topics.DIAGNOSTICS, self.incidents)
            self._reported = ""
            on = f" of {vehicle.name}" if vehicle is not None else " (no vehicle given)"
            self.get_logger().info(f"recording {len(wanted)} topics{on} to {self.writer.path}")
        except BaseException:
            self.writer.close()
            raise

    def _on_wake(self) -> None:
        """Report a new QoS incident on /diagnostics (ERROR naming the topic and policy)."""
        problem = self.incidents.problem()
        if problem and problem != self._reported and self._diag_pub is not None:
            self._reported = problem
            st = diagnostics.status(
                DiagnosticStatus.ERROR, self, "", problem, self.incidents.values()
            )
            diagnostics.publish(self, self._diag_pub, st)

    def _callback(self, topic: str, type_name: str, qos: QoSProfile, sim_stamped: bool) -> Any:
        channel = self.resolve_topic_name(topic)

        def on_message(data: bytes, info: Any) -> None:
            if self.writer.closed:
                return
            if self.counts[topic] == 0:
                self.writer.add_topic(channel, type_name, self._offered_qos(channel, qos))
            stamp = stamp_ns(data) if sim_stamped else None
            if stamp is not None:
                self._sim_ns = max(self._sim_ns, stamp)
            source_ns = int(info["source_timestamp"])
            if self.time_source == "wall":
                log_ns = int(info["received_timestamp"])
            else:
                log_ns = stamp if stamp is not None else self._sim_ns
            self.writer.write(channel, data, log_ns, source_ns)
            self.counts[topic] += 1

        return on_message

    def _offered_qos(self, topic: str, fallback: QoSProfile) -> str:
        """rosbag2's offered_qos_profiles: what the topic's publishers offer now."""
        infos = self.get_publishers_info_by_topic(topic)
        profiles = [QosProfile.from_rclpy(i.qos_profile) for i in infos] or [
            QosProfile.from_rclpy(fallback)
        ]
        return render_qos_profiles(profiles)

    def close(self) -> None:
        """Finish the bag (idempotent)."""
        if not self.writer.closed:
            self.writer.close()
            if self.context.ok():  # after Ctrl-C /rosout is gone
                self.get_logger().info(
                    f"closed {self.writer.path}: {self.writer.message_count} messages"
                )

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mcap_logger_node``; ROS arguments (``--ros-args``) are left for rclpy."""
    return node_main(PARAMS, argv, McapLoggerNode)


if __name__ == "__main__":
    sys.exit(main())
