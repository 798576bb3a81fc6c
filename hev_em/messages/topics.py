"""The topics of the hev_em graph: name, message type and QoS, as plain data.

/hev topics are reliable, keep-last 100 and transient-local: a lockstep run must not lose a
message, and a sample published in the instant before discovery has matched both ends
(say em_node's first command) still reaches a transient-local reader when it matches. A
transient-local writer also serves volatile readers, so ordinary subscribers (ros2 topic echo,
a recorder) work unchanged. /clock follows the ROS convention (best effort, depth 1), as
rclpy's TimeSource subscribes to it; /diagnostics is what diagnostic_updater offers
(reliable, volatile, depth 10).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Qos:
    """A QoS profile in rmw's policy names (the words rosbag2 writes)."""

    reliability: str  # reliable | best_effort
    durability: str  # volatile | transient_local
    depth: int
    history: str = "keep_last"


@dataclass(frozen=True)
class Topic:
    """One topic of the graph."""

    name: str
    type: str  # ROS type name, 'pkg/msg/Type'
    qos: Qos
    sim_stamped: bool  # the message starts with a stamp in simulation time
    description: str


#: Depth of the /hev queues: far more than the one message a lockstep step has in flight.
HEV_DEPTH = 100
HEV_QOS = Qos("reliable", "transient_local", HEV_DEPTH)
CLOCK_QOS = Qos("best_effort", "volatile", 1)
DIAGNOSTICS_QOS = Qos("reliable", "volatile", 10)

DRIVE_DEMAND = "/hev/drive_demand"
BATTERY = "/hev/battery"
EM_COMMAND = "/hev/em_command"
PLANT_STATE = "/hev/plant_state"
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"

#: Every topic of the graph, in the order the logger records them.
GRAPH: dict[str, Topic] = {
    t.name: t
    for t in (
        Topic(
            DRIVE_DEMAND,
            "hev_em_msgs/msg/DriveDemand",
            HEV_QOS,
            True,
            "plant -> em_node: what step k asks of the power split",
        ),
        Topic(
            BATTERY,
            "hev_em_msgs/msg/StorageState",
            HEV_QOS,
            True,
            "plant -> em_node: the battery at the start of step k",
        ),
        Topic(
            EM_COMMAND,
            "hev_em_msgs/msg/EmCommand",
            HEV_QOS,
            True,
            "em_node -> plant: the set-points of step k",
        ),
        Topic(
            PLANT_STATE,
            "hev_em_msgs/msg/PlantState",
            HEV_QOS,
            True,
            "plant -> anyone: what step k did",
        ),
        Topic(CLOCK, "rosgraph_msgs/msg/Clock", CLOCK_QOS, True, "plant: simulation time"),
        Topic(
            DIAGNOSTICS,
            "diagnostic_msgs/msg/DiagnosticArray",
            DIAGNOSTICS_QOS,
            False,
            "every node: its status and counters",
        ),
    )
}

#: The topics of a closed-loop recording (what `hev-em simulate --record` writes).
CLOSED_LOOP = (DRIVE_DEMAND, BATTERY, EM_COMMAND, PLANT_STATE)


def markdown_table() -> str:
    """The topic table as Markdown (docs/nodes.md)."""
    rows = ["| topic | type | QoS | |", "|---|---|---|---|"]
    for t in GRAPH.values():
        q = t.qos
        rows.append(
            f"| `{t.name}` | `{t.type}` | {q.reliability}, {q.durability}, "
            f"{q.history.replace('_', '-')} {q.depth} | {t.description} |"
        )
    return "\n".join(rows)
