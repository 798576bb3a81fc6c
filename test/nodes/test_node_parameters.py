"""Node parameters: bad values stop a node with one clear line; PI gains change at run time."""

from __future__ import annotations

import math
from typing import Any

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

START_FAILURES = [
    ("em_node", "k_p_gpj:=-1.0", "k_p_gpj"),
    ("em_node", "k_p_gpj:=1", "k_p_gpj"),  # an integer where a float is expected
    ("em_node", "k_i_gpjs:=0.5", "k_i_gpjs"),
    ("em_node", "lambda_gpj:=0.5", "lambda_gpj"),
    ("em_node", "strategy:=fuzzy", "strategy"),
    ("em_node", "modes:=MA,XX", "modes"),
    ("em_node", "vehicle:=/nonexistent/vehicle.yaml", "vehicle"),
    ("em_node", "stale_timeout_s:=0.0", "stale_timeout_s"),
    ("em_node", "qos_overrides./hev/drive_demand.subscription.history:=forever", "qos_overrides"),
    ("plant_sim_node", "qos_overrides./clock.publisher.reliability:=sometimes", "qos_overrides"),
    ("plant_sim_node", "mode:=fast", "mode"),
    ("plant_sim_node", "cycle:=nope", "cycle"),
    ("plant_sim_node", "command_timeout_s:=-1.0", "command_timeout_s"),
    ("mcap_logger_node", "path:=/tmp/unused.mcap compression:=gzip", "compression"),
    ("mcap_logger_node", "path:=''", "path"),
    ("mcap_logger_node", "path:=", "ROS arguments"),  # not even a parameter rule
    ("bag_player_node", "path:=/nonexistent/bag", "path"),
]


@pytest.mark.parametrize(
    ("exe", "arg", "name"), START_FAILURES, ids=[a for _, a, _ in START_FAILURES]
)
def test_bad_parameter_stops_the_node_with_one_line(
    ros_domain_id: int, processes: Any, exe: str, arg: str, name: str
) -> None:
    ros_args = [a for rule in arg.split() for a in ("-p", rule)]
    proc = processes(exe, *ros_args)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert "Traceback" not in err
    # rcl logs its own line about arguments it cannot parse; everything else is ours.
    lines = [ln for ln in err.splitlines() if ln.strip() and "[rcl]:" not in ln]
    assert len(lines) == 1, err
    what = name if " " in name else f"parameter '{name}'"
    assert lines[0].startswith(f"{exe}: error: {what}"), lines[0]


def _em_node(context: Any, **overrides: Any) -> Any:
    from hev_em.nodes.em_node import EmNode

    return EmNode(
        context=context, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()]
    )


def test_in_process_bad_parameter_raises_node_config_error(rclpy_context: Any) -> None:
    from hev_em.nodes.node_params import NodeConfigError

    with pytest.raises(NodeConfigError, match="k_i_gpjs"):
        _em_node(rclpy_context, k_i_gpjs=-1e-7)


def test_gains_change_at_run_time_over_the_parameter_service(
    rclpy_context: Any, executor: Any, spin_until: Any
) -> None:
    from rclpy.parameter_client import AsyncParameterClient

    em = _em_node(rclpy_context, strategy="ecms-pi")
    client_node = Node("test_param_client", context=rclpy_context)
    executor.add_node(em)
    executor.add_node(client_node)
    client = AsyncParameterClient(client_node, "em_node")
    assert spin_until(executor, client.services_are_ready, 20.0)

    def set_remote(**values: Any) -> list[Any]:
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        assert spin_until(executor, future.done, 20.0)
        return list(future.result().results)

    lam = em.strategy.lam
    (ok,) = set_remote(k_p_gpj=5e-4)
    assert ok.successful, ok.reason
    assert lam.k_p_gpj == 5e-4
    (ok,) = set_remote(k_i_gpjs=2e-7)
    assert ok.successful, ok.reason
    assert lam.k_i_gpjs == 2e-7

    for bad in (-1e-4, math.nan, math.inf, 1.0):
        (res,) = set_remote(k_p_gpj=bad)
        assert not res.successful and res.reason, bad
    (res,) = set_remote(k_i_gpjs=-1e-9)
    assert not res.successful and res.reason
    assert (lam.k_p_gpj, lam.k_i_gpjs) == (5e-4, 2e-7)  # unchanged by the refusals

    for name, value in (("strategy", "ecms"), ("lambda_gpj", 1e-5), ("modes", "MA")):
        (res,) = set_remote(**{name: value})
        assert not res.successful
        assert "read-only" in res.reason, res.reason


def test_gains_refused_without_a_pi_law(rclpy_context: Any) -> None:
    em = _em_node(rclpy_context, strategy="ecms")
    try:
        (res,) = em.set_parameters([Parameter("k_p_gpj", value=1e-4)])
        assert not res.successful
        assert "no PI law" in res.reason
    finally:
        em.destroy_node()


def test_direct_set_checks_the_documented_maximum(rclpy_context: Any) -> None:
    from hev_em.nodes.em_node import K_I_MAX_GPJS, K_P_MAX_GPJ

    em = _em_node(rclpy_context)
    try:
        assert em.set_parameters([Parameter("k_p_gpj", value=K_P_MAX_GPJ)])[0].successful
        assert em.set_parameters([Parameter("k_i_gpjs", value=K_I_MAX_GPJS)])[0].successful
        assert not em.set_parameters([Parameter("k_p_gpj", value=K_P_MAX_GPJ * 1.01)])[0].successful
        assert em.strategy.lam.k_p_gpj == K_P_MAX_GPJ
    finally:
        em.destroy_node()


def test_parameter_files_match_the_declared_defaults(rclpy_context: Any) -> None:
    """config/<node>.yaml documents exactly the parameters each node declares, at their
    defaults, so the file is a faithful starting point for --params-file; a default taken
    from the vehicle is not in it (declared without a value: each vehicle's own applies)."""
    from pathlib import Path

    import yaml

    from hev_em.nodes.em_node import PARAMS as EM_PARAMS
    from hev_em.nodes.em_node import EmNode
    from hev_em.nodes.param_table import FromVehicle
    from hev_em_sim.plant_sim_node import PARAMS as PLANT_PARAMS
    from hev_em_sim.plant_sim_node import PlantSimNode

    config = Path(__file__).resolve().parents[2] / "config"
    for node_class, table in ((EmNode, EM_PARAMS), (PlantSimNode, PLANT_PARAMS)):
        name = table.node
        data = yaml.safe_load((config / f"{name}.yaml").read_text(encoding="utf-8"))
        values = data[name]["ros__parameters"]
        from_vehicle = {p.name for p in table.params if isinstance(p.default, FromVehicle)}
        node = node_class(context=rclpy_context)
        try:
            builtin = {"use_sim_time", "start_type_description_service"}
            declared = {
                n for n in node.get_parameters_by_prefix("") if not n.startswith("qos_overrides.")
            } - builtin
            assert from_vehicle and not from_vehicle & set(values), name
            assert set(values) | from_vehicle == declared, name
            for key, value in values.items():
                assert node.get_parameter(key).value == value, (name, key)
        finally:
            node.destroy_node()


def test_the_parameter_file_leaves_the_gains_to_the_vehicle(rclpy_context: Any) -> None:
    """--params-file config/em_node.yaml with the S-HEV runs the S-HEV's own PI gains; a
    gain given explicitly still wins."""
    from pathlib import Path

    from hev_em.model.params import load_vehicle
    from hev_em.nodes.em_node import EmNode

    root = Path(__file__).resolve().parents[2]
    s_hev = root / "config" / "s_hev.yaml"
    own = load_vehicle(s_hev).strategy
    p_hev = load_vehicle(root / "config" / "p_hev_midsize.yaml").strategy
    assert (own.k_p_gpj, own.k_i_gpjs) != (p_hev.k_p_gpj, p_hev.k_i_gpjs)
    args = ["--ros-args", "--params-file", str(root / "config" / "em_node.yaml")]
    for extra, k_p in (([], own.k_p_gpj), (["-p", "k_p_gpj:=0.0003"], 0.0003)):
        em = EmNode(context=rclpy_context, cli_args=[*args, "-p", f"vehicle:={s_hev}", *extra])
        try:
            assert (em.strategy.lam.k_p_gpj, em.strategy.lam.k_i_gpjs) == (k_p, own.k_i_gpjs)
        finally:
            em.destroy_node()
