"""mcap_logger_node records the closed loop; bag_player_node replays a recorded demand stream
into em_node, which answers with the very commands of the recording."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from hev_em.bag import BagReader
from hev_em.nodes import topics
from hev_em_msgs.msg import EmCommand


def test_bringup_records_every_step_in_sim_time(
    rclpy_context: Any, short_cycle_csv: Path, tmp_path: Path
) -> None:
    from hev_em_sim.bringup import run_closed_loop

    bag = tmp_path / "run"
    result = run_closed_loop(rclpy_context, cycle=str(short_cycle_csv), record=str(bag))
    n = result["steps"]
    assert (bag / "metadata.yaml").is_file()
    reader = BagReader(bag)
    counts = reader.counts()
    assert (
        counts[topics.resolved(topics.DRIVE_DEMAND)]
        == counts[topics.resolved(topics.EM_COMMAND)]
        == n
    )
    assert counts[topics.resolved(topics.PLANT_STATE)] == n
    assert counts[topics.resolved(topics.BATTERY)] == n + 1  # and the state after the cycle
    assert topics.DIAGNOSTICS in counts and topics.CLOCK in counts
    states = [m for m in reader.messages([topics.resolved(topics.PLANT_STATE)])]
    assert [m.msg.step for m in states] == list(range(n))
    assert states[-1].msg.fuel_total_g == result["fuel_total_g"]
    assert states[-1].msg.e_s_j == result["e_s_end_j"]
    # Log time = simulation time: the end of each step for PlantState.
    assert [m.log_time_ns for m in states] == [(k + 1) * 1_000_000_000 for k in range(n)]
    assert "transient_local" in reader.qos_profiles(topics.resolved(topics.PLANT_STATE))
    # The plant's vehicle (bringup's default: the bundled P-HEV) travels with the bag.
    vehicle = reader.mcap_metadata()["hev_em.vehicle"]
    assert vehicle["name"] == "p_hev_midsize"
    assert reader.metadata is not None  # metadata.yaml, with the same in custom_data
    assert reader.metadata["custom_data"]["hev_em.vehicle.sha256"] == vehicle["sha256"]


def test_logger_process_closes_the_bag_on_sigint(
    ros_domain_id: int, processes: Any, tmp_path: Path
) -> None:
    target = tmp_path / "idle.mcap"
    logger = processes("mcap_logger_node", "-p", f"path:={target}")
    deadline = time.monotonic() + 20.0
    while not target.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert target.exists(), "the streaming bag is created at start"
    time.sleep(1.0)  # let it reach spin (an earlier Ctrl-C is handled too, see the node)
    logger.send_signal(2)
    _, err = logger.communicate(timeout=20)
    assert logger.returncode == 0, err
    assert "Traceback" not in err
    reader = BagReader(target)
    assert not reader.truncated  # summary and footer were written
    assert reader.message_count == 0


@pytest.mark.parametrize(
    ("recorded_in", "replayed_in"),
    [("", ""), ("car1", "car3")],
    ids=["root", "car1-bag-into-car3"],
)
def test_replayed_demand_stream_gives_the_recorded_commands(
    rclpy_context: Any,
    executor: Any,
    spin_until: Any,
    short_cycle_csv: Path,
    tmp_path: Path,
    recorded_in: str,
    replayed_in: str,
) -> None:
    """A bag recorded in the root (channels /hev/...) or in a namespace (/car1/hev/...)
    replays onto the relative names: into em_node in the player's own namespace."""
    from hev_em.nodes.em_node import EmNode
    from hev_em_sim.bag_player_node import BagPlayerNode
    from hev_em_sim.bringup import run_closed_loop

    bag = tmp_path / "source"
    run_closed_loop(
        rclpy_context, cycle=str(short_cycle_csv), record=str(bag), namespace=recorded_in
    )
    source = f"/{recorded_in}" if recorded_in else "/"
    channel = topics.resolved(topics.EM_COMMAND, source)
    recorded = [m.msg for m in BagReader(bag).messages([channel])]

    ns = {"namespace": replayed_in} if replayed_in else {}
    listener = Node("test_replay_listener", context=rclpy_context, **ns)
    answers: list[EmCommand] = []
    listener.create_subscription(EmCommand, topics.EM_COMMAND, answers.append, topics.HEV_QOS)
    em = EmNode(context=rclpy_context, **ns)
    player = BagPlayerNode(
        context=rclpy_context,
        parameter_overrides=[Parameter("path", value=str(bag)), Parameter("rate", value=100.0)],
        **ns,
    )
    for node in (listener, em, player):
        executor.add_node(node)
    executor.spin_until_future_complete(player.finished, timeout_sec=30.0)
    assert player.finished.done()
    # Every demand, every StorageState (with the one after the cycle), every /clock.
    counts = BagReader(bag).counts()
    clock = f"/{recorded_in}/clock" if recorded_in else topics.CLOCK  # bringup's remap
    assert (
        player.published
        == sum(counts[topics.resolved(t, source)] for t in (topics.DRIVE_DEMAND, topics.BATTERY))
        + counts[clock]
    )
    assert spin_until(executor, lambda: len(answers) >= len(recorded), 10.0), len(answers)
    assert len(answers) == len(recorded)
    for got, want in zip(answers, recorded, strict=True):
        assert got.step == want.step
        assert (got.p_em_w, got.p_s_w, got.lambda_gpj) == (want.p_em_w, want.p_s_w, want.lambda_gpj)
        assert (got.engine_on, got.mode) == (want.engine_on, want.mode)
