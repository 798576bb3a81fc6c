"""hev_em in other people's ROS 2 graphs: a default-QoS peer, incompatible QoS, namespaces.

- A plain rclpy node with rclpy's default QoS (depth 10, reliable, volatile) plays the
  plant: em_node answers every step and the closed loop equals the offline run; the logger
  records what the peer published.
- An endpoint with an incompatible QoS is an ERROR on /diagnostics naming topic and policy.
- Two vehicles side by side in one graph (namespaces car1 and car2, each its own /clock):
  each closed loop equals its offline run and each logger records only its own vehicle.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from hev_em.bag import BagReader
from hev_em.cycles import load_cycle
from hev_em.messages.topics import CLOSED_LOOP
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.nodes import convert, topics
from hev_em.sim.plant import Plant
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy
from hev_em_msgs.msg import DriveDemand, EmCommand, StorageState

CONFIG = Path(__file__).resolve().parents[2] / "config"


def _offline(vehicle_path: Path, cycle: str) -> Any:
    vehicle = load_vehicle(vehicle_path)
    model = make_topology(vehicle)
    demand = demand_series(vehicle, load_cycle(cycle))
    return model, demand, simulate(model, demand, make_strategy(model, "ecms-pi"))


def test_default_qos_peer_drives_em_node_and_is_recorded(
    rclpy_context: Any, executor: Any, spin_until: Any, short_cycle_csv: Path, tmp_path: Path
) -> None:
    from hev_em.nodes.em_node import EmNode
    from hev_em.nodes.mcap_logger_node import McapLoggerNode

    model, demand, offline = _offline(CONFIG / "p_hev_midsize.yaml", str(short_cycle_csv))
    bag = tmp_path / "peer.mcap"
    em = EmNode(context=rclpy_context)
    logger = McapLoggerNode(
        context=rclpy_context, parameter_overrides=[Parameter("path", value=str(bag))]
    )
    peer = Node("third_party_plant", context=rclpy_context)
    default_qos = 10  # rclpy's default: depth 10, reliable, volatile
    demand_pub = peer.create_publisher(DriveDemand, topics.DRIVE_DEMAND, default_qos)
    battery_pub = peer.create_publisher(StorageState, topics.BATTERY, default_qos)
    commands: dict[int, EmCommand] = {}
    peer.create_subscription(
        EmCommand, topics.EM_COMMAND, lambda m: commands.__setitem__(m.step, m), default_qos
    )
    for node in (em, logger, peer):
        executor.add_node(node)
    assert spin_until(
        executor,
        lambda: (
            demand_pub.get_subscription_count() == 2  # em_node and the logger
            and battery_pub.get_subscription_count() == 2
            and peer.count_publishers(topics.EM_COMMAND) == 1
        ),
        20.0,
    )
    plant = Plant(model)
    for d in demand.steps():
        battery_pub.publish(convert.storage_to_msg(d.step, d.t_s, plant.e_s_j, model.battery))
        demand_pub.publish(convert.demand_to_msg(d))
        assert spin_until(executor, lambda k=d.step: k in commands, 10.0), f"no answer {d.step}"
        cmd = commands[d.step]
        assert cmd.mode != EmCommand.MODE_FALLBACK
        plant.step(d, cmd.engine_on, cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w)
    assert plant.fuel_total_g == offline.fuel_g and plant.e_s_j == offline.e_s_end_j
    n = demand.n_steps
    wanted = (topics.DRIVE_DEMAND, topics.BATTERY, topics.EM_COMMAND)
    assert spin_until(executor, lambda: all(logger.counts[t] == n for t in wanted)), logger.counts
    logger.close()
    counts = BagReader(bag).counts()
    for t in wanted:
        assert counts[topics.resolved(t)] == n, (t, counts)


def test_incompatible_qos_is_an_error_naming_topic_and_policy(
    rclpy_context: Any, executor: Any, spin_until: Any, tmp_path: Path
) -> None:
    from hev_em.nodes.em_node import EmNode
    from hev_em.nodes.mcap_logger_node import McapLoggerNode
    from hev_em_sim.plant_sim_node import PlantSimNode

    em = EmNode(
        context=rclpy_context, parameter_overrides=[Parameter("diagnostics_period_s", value=0.1)]
    )
    logger = McapLoggerNode(
        context=rclpy_context,
        parameter_overrides=[Parameter("path", value=str(tmp_path / "qos.mcap"))],
    )
    plant = PlantSimNode(  # waits for peers that never come: it does not step
        context=rclpy_context,
        parameter_overrides=[Parameter("min_subscribers", value=5)],
    )
    odd = Node("odd_qos_peer", context=rclpy_context)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    odd.create_publisher(DriveDemand, topics.DRIVE_DEMAND, best_effort)  # em_node, logger
    odd.create_publisher(EmCommand, topics.EM_COMMAND, best_effort)  # the plant's reader
    statuses: list[DiagnosticStatus] = []
    odd.create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS, lambda m: statuses.extend(m.status), 10
    )
    for node in (em, logger, plant, odd):
        executor.add_node(node)

    def errors(name: str) -> list[DiagnosticStatus]:
        return [s for s in statuses if s.name == name and s.level == DiagnosticStatus.ERROR]

    assert spin_until(executor, lambda: errors("/em_node") and errors("/mcap_logger_node"), 20.0), [
        (s.name, s.level, s.message) for s in statuses[-5:]
    ]
    for name in ("/em_node", "/mcap_logger_node"):
        msg = errors(name)[-1].message
        assert "subscription /hev/drive_demand (RELIABILITY)" in msg, msg
    assert spin_until(executor, lambda: bool(plant.incidents.events), 10.0)
    st = plant.diagnostic_status()
    assert st.level == DiagnosticStatus.ERROR and st.name == "/plant_sim_node"
    assert "subscription /hev/em_command (RELIABILITY)" in st.message, st.message


def _bag_check(bag: Path, ns: str, n: int, fuel_g: float, vehicle_name: str) -> None:
    """The vehicle's bag: its own namespaced channels and clock, n steps, the run's fuel,
    every /diagnostics stamp on the simulation timeline (not wall time)."""
    reader = BagReader(bag)
    channels = set(reader.topics())
    assert channels == {topics.resolved(t, f"/{ns}") for t in CLOSED_LOOP} | {
        f"/{ns}/clock",
        "/diagnostics",
    }, channels
    states = [m.msg for m in reader.messages([f"/{ns}/hev/plant_state"])]
    assert len(states) == n and states[-1].fuel_total_g == fuel_g
    diag = list(reader.messages(["/diagnostics"]))
    names = {s.name for m in diag for s in m.msg.status}
    assert {f"/{ns}/em_node", f"/{ns}/plant_sim_node"} <= names, names
    own = [m for m in diag if all(s.name.startswith(f"/{ns}/") for s in m.msg.status)]
    assert own and all(m.msg.header.stamp.sec <= n for m in own), [m.msg.header.stamp for m in own]
    # hev-em compare finds the namespaced channels and names the vehicle the bag carries.
    from hev_em.analysis.compare import compare_bag

    obj, _text = compare_bag(bag, soe_res=1e-3)
    assert (obj["steps"], obj["fuel_g"], obj["vehicle"]) == (n, fuel_g, vehicle_name)


def test_two_vehicles_side_by_side_each_equal_their_offline_run(
    rclpy_context: Any, executor: Any, short_cycle_csv: Path, tmp_path: Path
) -> None:
    from hev_em_sim.bringup import compose_vehicle, finish_vehicle

    cars = {"car1": CONFIG / "p_hev_midsize.yaml", "car2": CONFIG / "s_hev.yaml"}
    graphs = {}
    for ns, path in cars.items():
        graphs[ns] = compose_vehicle(
            rclpy_context,
            namespace=ns,
            vehicle=str(path),
            cycle=str(short_cycle_csv),
            record=str(tmp_path / f"{ns}.mcap"),
        )
        for node in graphs[ns].nodes:
            executor.add_node(node)
    for g in graphs.values():
        executor.spin_until_future_complete(g.plant.finished, timeout_sec=60.0)
        assert g.plant.finished.done()
    for ns, g in graphs.items():
        result = finish_vehicle(executor, g)
        _model, demand, offline = _offline(cars[ns], str(short_cycle_csv))
        assert result["steps"] == demand.n_steps and result["fallbacks"] == 0, result
        assert result["fuel_total_g"] == offline.fuel_g, ns
        assert result["e_s_end_j"] == offline.e_s_end_j, ns
        assert result["em_node"] == "inactive"
        vehicle_name = load_vehicle(cars[ns]).name
        _bag_check(tmp_path / f"{ns}.mcap", ns, demand.n_steps, offline.fuel_g, vehicle_name)


def test_qos_overrides_apply_per_endpoint(rclpy_context: Any) -> None:
    """A parameter moves one endpoint's QoS (the fully qualified topic names it), so a
    best-effort peer can be met on purpose; the other endpoints keep the table's QoS."""
    from hev_em.nodes.em_node import EmNode

    rule = "qos_overrides./car1/hev/drive_demand.subscription.reliability:=best_effort"
    em = EmNode(context=rclpy_context, namespace="car1", cli_args=["--ros-args", "-p", rule])
    try:
        got = {s.topic_name: s.qos_profile.reliability for s in em.subscriptions}
        assert got["/car1/hev/drive_demand"] == ReliabilityPolicy.BEST_EFFORT, got
        assert got["/car1/hev/battery"] == ReliabilityPolicy.RELIABLE, got
    finally:
        em.destroy_node()
