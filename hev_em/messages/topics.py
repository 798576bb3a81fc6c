"""The topics of the hev_em graph: name, message type and QoS, as plain data.

Names. The /hev topics are relative (``hev/drive_demand``, ...): a node's namespace moves
them, so with no namespace they resolve to ``/hev/drive_demand`` and under ``__ns:=/car1``
to ``/car1/hev/drive_demand``. /clock and /diagnostics are absolute, as in every ROS graph
(rclpy's TimeSource subscribes to ``/clock``; diagnostic aggregators read ``/diagnostics``).
Two lockstep vehicles in one graph must not share a clock: each vehicle's nodes remap
``/clock:=/<ns>/clock`` (``clock_remap``; README "Two vehicles side by side").

QoS, following ROS convention. Subscriptions request reliable, volatile: what an ordinary
publisher (rclpy's default, depth 10) offers, so a third-party plant or controller matches.
The /hev publishers offer reliable, keep-last 100, transient-local: a lockstep run must not
lose a message, and a late joiner that asks for transient-local (a recorder started after
the plant, say) still gets the last 100 samples; a transient-local writer serves volatile
readers too. /clock is best effort, depth 1, as rclpy's TimeSource subscribes to it;
/diagnostics is what diagnostic_updater offers (reliable, volatile, depth 10). Every
endpoint's reliability, durability, history and depth can be overridden by parameters
(``qos_overrides.<fully qualified topic>.publisher|subscription.<policy>``).
"""

from __future__ import annotations

from collections.abc import Iterable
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
    """One topic of the graph: what its publishers offer, what its subscriptions request."""

    name: str  # relative (moved by the node's namespace) or absolute
    type: str  # ROS type name, 'pkg/msg/Type'
    offered: Qos
    requested: Qos
    sim_stamped: bool  # the message starts with a stamp in simulation time
    description: str


#: Depth of the /hev queues: far more than the one message a lockstep step has in flight.
HEV_DEPTH = 100
HEV_OFFERED = Qos("reliable", "transient_local", HEV_DEPTH)
HEV_REQUESTED = Qos("reliable", "volatile", HEV_DEPTH)
#: Depth of the recorder's subscriptions: a logger lagging a second behind a 1 kHz graph
#: (a loaded machine) must not lose what its reliable reader already acknowledged.
RECORDER_DEPTH = 1000
CLOCK_QOS = Qos("best_effort", "volatile", 1)
DIAGNOSTICS_QOS = Qos("reliable", "volatile", 10)

DRIVE_DEMAND = "hev/drive_demand"
BATTERY = "hev/battery"
EM_COMMAND = "hev/em_command"
PLANT_STATE = "hev/plant_state"
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"


def _hev(name: str, type_name: str, description: str) -> Topic:
    return Topic(name, type_name, HEV_OFFERED, HEV_REQUESTED, True, description)


#: Every topic of the graph, in the order the logger records them.
GRAPH: dict[str, Topic] = {
    t.name: t
    for t in (
        _hev(
            DRIVE_DEMAND,
            "hev_em_msgs/msg/DriveDemand",
            "plant -> em_node: what step k asks of the power split",
        ),
        _hev(
            BATTERY,
            "hev_em_msgs/msg/StorageState",
            "plant -> em_node: the battery at the start of step k",
        ),
        _hev(EM_COMMAND, "hev_em_msgs/msg/EmCommand", "em_node -> plant: the set-points of step k"),
        _hev(PLANT_STATE, "hev_em_msgs/msg/PlantState", "plant -> anyone: what step k did"),
        Topic(
            CLOCK, "rosgraph_msgs/msg/Clock", CLOCK_QOS, CLOCK_QOS, True, "plant: simulation time"
        ),
        Topic(
            DIAGNOSTICS,
            "diagnostic_msgs/msg/DiagnosticArray",
            DIAGNOSTICS_QOS,
            DIAGNOSTICS_QOS,
            False,
            "every node: its status and counters",
        ),
    )
}

#: The topics of a closed-loop recording (what `hev-em simulate --record` writes).
CLOSED_LOOP = (DRIVE_DEMAND, BATTERY, EM_COMMAND, PLANT_STATE)


def resolved(name: str, namespace: str = "/") -> str:
    """The fully qualified name `name` resolves to in `namespace` (no remaps): what a bag
    recorded there calls it. ``resolved('hev/battery') == '/hev/battery'``."""
    if name.startswith("/"):
        return name
    return f"{namespace.rstrip('/')}/{name}"


def clock_remap(namespace: str) -> str:
    """The remap rule that gives a namespaced vehicle its own clock ('' in the root)."""
    ns = namespace.strip("/")
    return f"{CLOCK}:=/{ns}{CLOCK}" if ns else ""


def find_recorded(name: str, available: Iterable[str]) -> str | None:
    """The channel of a bag that holds graph topic `name`: its root-namespace name (what
    bags recorded before topics were relative hold), else the one namespaced name that ends
    in it (``/car1/hev/battery``, a vehicle's remapped ``/car1/clock``); None if there is none
    or more than one."""
    names = list(available)
    root = resolved(name)
    if root in names:
        return root
    found = [n for n in names if n.endswith(root)]
    return found[0] if len(found) == 1 else None


def markdown_table() -> str:
    """The topic table as Markdown (docs/nodes.md)."""

    def text(q: Qos) -> str:
        return f"{q.reliability}, {q.durability}, {q.history.replace('_', '-')} {q.depth}"

    rows = [
        "| topic (relative: moved by `__ns`) | type | publishers offer | subscriptions request | |",
        "|---|---|---|---|---|",
    ]
    for t in GRAPH.values():
        rows.append(
            f"| `{t.name}` | `{t.type}` | {text(t.offered)} | {text(t.requested)} | "
            f"{t.description} |"
        )
    return "\n".join(rows)
