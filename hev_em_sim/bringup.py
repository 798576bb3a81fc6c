"""ROS 2 executable bringup: the whole hev_em graph in one process.

plant_sim_node and em_node (and mcap_logger_node with --record, given the plant's vehicle
file to record) are composed in one executor and run one closed loop over a drive cycle.
bringup is em_node's lifecycle manager: it starts it unconfigured (autostart false),
configures and activates it before the plant's first step and deactivates it at the end.
With --namespace every node runs in that namespace and remaps /clock to <ns>/clock, so a
second vehicle can run beside it in the same graph; em_node and the logger run on the
plant's /clock (use_sim_time) unless --wall-time. The process exits when the cycle ends and
prints the plant's summary (fuel, final SOE, fallbacks). A SingleThreadedExecutor is the
default: the lockstep loop is sequential anyway, and one thread avoids the hand-over cost a
MultiThreadedExecutor pays per callback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from hev_em.nodes.param_table import parser

EXECUTORS = ("single", "multi")
#: Each node's parameter-file option (as launch/hev_em.launch.py's *_params_file arguments).
PARAMS_FILE_OPTIONS = {
    "em_node": "--em-params-file",
    "plant_sim_node": "--plant-params-file",
    "mcap_logger_node": "--logger-params-file",
}
#: The options that set a node parameter: (option, node, parameter). One not given on the
#: command line takes the first value a node's parameter file has for it.
OPTION_PARAMS = (
    ("vehicle", "em_node", "vehicle"),
    ("vehicle", "plant_sim_node", "vehicle"),
    ("strategy", "em_node", "strategy"),
    ("lambda_gpj", "em_node", "lambda_gpj"),
    ("modes", "em_node", "modes"),
    ("cycle", "plant_sim_node", "cycle"),
    ("mode", "plant_sim_node", "mode"),
    ("rate_factor", "plant_sim_node", "rate_factor"),
    ("soe_bias", "plant_sim_node", "soe_bias"),
    ("soe_noise", "plant_sim_node", "soe_noise_sigma"),
    ("soe_noise_seed", "plant_sim_node", "soe_noise_seed"),
)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``bringup``."""
    p = parser(
        "bringup",
        "Bring-up: composes plant_sim_node, em_node and mcap_logger_node in one process and "
        "runs the closed loop on a drive cycle (lockstep or realtime). ROS arguments "
        "(--ros-args ...) are passed to rclpy.",
    )
    p.add_argument("--vehicle", default="", help="vehicle YAML (default: the bundled P-HEV)")
    p.add_argument(
        "--controller-vehicle", default="", help="em_node's vehicle YAML (default: --vehicle)"
    )
    p.add_argument("--soe-bias", type=float, default=0.0, help="bias of the SOE em_node is told")
    p.add_argument("--soe-noise", type=float, default=0.0, help="SOE noise sigma em_node is told")
    p.add_argument("--soe-noise-seed", type=int, default=0, help="seed of the SOE noise")
    p.add_argument("--cycle", default="nedc", help="bundled cycle name or CSV path")
    p.add_argument("--strategy", default="ecms-pi", help="baseline | ecms | ecms-pi")
    p.add_argument("--lambda-gpj", type=float, default=None, help="constant lambda of ecms [g/J]")
    p.add_argument("--modes", default="all", help="modes the law may use, e.g. 'MA,C'")
    p.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    p.add_argument("--rate-factor", type=float, default=1.0, help="realtime speed-up [-]")
    p.add_argument(
        "--record",
        metavar="PATH",
        default=None,
        help="record every topic with mcap_logger_node: a .mcap file or a bag directory",
    )
    p.add_argument(
        "--executor",
        default="single",
        choices=EXECUTORS,
        help="single (default: SingleThreadedExecutor, fastest) or multi (MultiThreadedExecutor:"
        " about 2x slower for the sequential lockstep loop, and it can stall a step until the "
        "command timeout, which then falls back; see bench/results/closed_loop.md)",
    )
    p.add_argument(
        "--namespace",
        default="",
        help="the vehicle's namespace, e.g. car1: topics /car1/hev/..., clock /car1/clock",
    )
    p.add_argument(
        "--wall-time",
        action="store_true",
        help="run em_node and the logger on wall time (default: use_sim_time, the plant's /clock)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as a JSON object")
    for node, flag in PARAMS_FILE_OPTIONS.items():
        p.add_argument(
            flag,
            metavar="YAML",
            default=None,
            help=f"ROS parameter file of {node} (as --params-file); the options above, "
            "where given, win over it",
        )
    return p


def file_params(path: str | None, node: str) -> list[Any]:
    """The rclpy Parameters a ROS parameter file sets for `node` ('/**', then its own key).

    rcl's parser (``--params-file``, launch) reads 7e-05 as a float; YAML 1.1, which PyYAML
    and so rclpy's parameter_dict_from_yaml_file follow, reads it as a string (no dot): the
    loader here adds that one float form, so a file means the same to bringup and to a node."""
    if not path:
        return []
    import re

    import yaml
    from rclpy.parameter import Parameter

    class Loader(yaml.SafeLoader):
        pass

    exponent_float = re.compile(r"^[-+]?[0-9]+[eE][-+]?[0-9]+$")
    Loader.add_implicit_resolver("tag:yaml.org,2002:float", exponent_float, list("-+0123456789"))

    from hev_em.nodes.node_params import NodeConfigError

    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.load(f, Loader=Loader)  # a SafeLoader
    except (OSError, yaml.YAMLError) as exc:
        text = getattr(exc, "strerror", None) or str(exc).splitlines()[0]
        raise NodeConfigError(f"{path}: not a parameter file of {node} ({text})") from None
    keys = [k for k in ("/**", node, f"/{node}") if isinstance(data, dict) and k in data]
    if not keys:
        raise NodeConfigError(f"{path}: no parameters for {node} (no '{node}:' or '/**:')")
    values: dict[str, Any] = {}
    for key in keys:
        section = data[key].get("ros__parameters") if isinstance(data[key], dict) else None
        if not isinstance(section, dict):
            raise NodeConfigError(f"{path}: '{key}' has no ros__parameters mapping")
        values.update(section)
    try:
        return [Parameter(name, value=value) for name, value in values.items()]
    except (TypeError, ValueError) as exc:  # a nested mapping, a list of mixed types
        raise NodeConfigError(f"{path}: {node}: {exc}") from None


def _drain(exe: Any, logger: Any, n_steps: int, timeout_s: float = 5.0) -> None:
    """Spin until the logger holds the last step and nothing new came for 0.1 s."""
    from hev_em.nodes import topics

    def total() -> int:
        return sum(logger.counts.values())

    deadline = time.monotonic() + timeout_s
    seen, quiet_since = total(), time.monotonic()
    while time.monotonic() < deadline:
        exe.spin_once(timeout_sec=0.02)
        now = total()
        if now != seen:
            seen, quiet_since = now, time.monotonic()
        complete = (
            logger.counts.get(topics.PLANT_STATE, n_steps) >= n_steps
            and logger.counts.get(topics.BATTERY, n_steps + 1) >= n_steps + 1
        )
        if complete and time.monotonic() - quiet_since >= 0.1:
            return


def _check_same_topology(car_file: str, controller_file: str) -> None:
    """em_node's model must be of the car's topology (NodeConfigError names both)."""
    from hev_em.model.params import ConfigError, load_vehicle
    from hev_em.nodes.node_params import NodeConfigError

    try:
        car, ctrl = load_vehicle(car_file), load_vehicle(controller_file)
    except ConfigError as exc:
        raise NodeConfigError(str(exc)) from None
    if car.topology != ctrl.topology:
        raise NodeConfigError(
            f"--controller-vehicle {controller_file}: a {ctrl.topology} vehicle cannot "
            f"control the {car.topology} car {car.name}"
        )


@dataclass
class VehicleGraph:
    """One vehicle's nodes in a process: the plant, em_node and, if recording, a logger."""

    namespace: str
    em: Any
    plant: Any
    logger: Any = None

    @property
    def nodes(self) -> list[Any]:
        return [n for n in (self.em, self.logger, self.plant) if n is not None]


def compose_vehicle(
    context: Any = None,
    *,
    namespace: str = "",
    vehicle: str = "",
    cycle: str = "nedc",
    strategy: str = "ecms-pi",
    lambda_gpj: float | None = None,
    modes: str = "all",
    mode: str = "lockstep",
    rate_factor: float = 1.0,
    record: str | None = None,
    controller_vehicle: str = "",
    soe_bias: float = 0.0,
    soe_noise_sigma: float = 0.0,
    soe_noise_seed: int = 0,
    use_sim_time: bool = True,
    params_files: dict[str, str] | None = None,
) -> VehicleGraph:
    """Create one vehicle's nodes in `namespace` and bring em_node up (configure, then
    activate: bringup is its lifecycle manager). In a namespace every node also remaps
    /clock to <namespace>/clock, so two vehicles in one graph keep their own time. With
    `use_sim_time` em_node and the logger run on the plant's /clock (their /diagnostics
    too); the plant stamps its own with the time it publishes. A bad parameter raises
    NodeConfigError; nodes already made are destroyed. em_node runs on `controller_vehicle`
    (default: the car's `vehicle`) and is told the SOE with the given bias and noise.
    `params_files` maps a node name to its parameter file; the arguments here win over it."""
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.parameter import Parameter

    from hev_em.nodes.em_node import EmNode
    from hev_em.nodes.node_params import NodeConfigError
    from hev_em.nodes.topics import clock_remap
    from hev_em.share import default_vehicle_path
    from hev_em_sim.plant_sim_node import PlantSimNode

    remap = clock_remap(namespace)
    common: dict[str, Any] = {"context": context, "namespace": namespace}
    if remap:
        common["cli_args"] = ["--ros-args", "-r", remap]
    sim = Parameter("use_sim_time", value=use_sim_time)
    if controller_vehicle:
        _check_same_topology(vehicle or str(default_vehicle_path()), controller_vehicle)
    em_params = [
        Parameter("vehicle", value=controller_vehicle or vehicle),
        Parameter("strategy", value=strategy),
        Parameter("modes", value=modes),
        Parameter("autostart", value=False),
        sim,
    ]
    if lambda_gpj is not None:
        em_params.append(Parameter("lambda_gpj", value=float(lambda_gpj)))
    plant_params = [
        Parameter("vehicle", value=vehicle),
        Parameter("cycle", value=cycle),
        Parameter("mode", value=mode),
        Parameter("rate_factor", value=float(rate_factor)),
        Parameter("min_subscribers", value=2 if record else 1),
        sim,
        Parameter("soe_bias", value=float(soe_bias)),
        Parameter("soe_noise_sigma", value=float(soe_noise_sigma)),
        Parameter("soe_noise_seed", value=int(soe_noise_seed)),
    ]
    files = params_files or {}
    em_params = file_params(files.get("em_node"), "em_node") + em_params
    plant_params = file_params(files.get("plant_sim_node"), "plant_sim_node") + plant_params
    made: list[Any] = []
    try:
        em = EmNode(parameter_overrides=em_params, **common)
        made.append(em)
        if em.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise NodeConfigError(em.config_error or "em_node: configure failed")
        em.trigger_activate()
        logger = None
        if record:
            from hev_em.nodes.mcap_logger_node import McapLoggerNode

            logger = McapLoggerNode(
                parameter_overrides=file_params(files.get("mcap_logger_node"), "mcap_logger_node")
                + [
                    Parameter("path", value=record),
                    Parameter("overwrite", value=True),
                    Parameter("vehicle", value=vehicle or str(default_vehicle_path())),
                    sim,
                ],
                **common,
            )
            made.append(logger)
        plant = PlantSimNode(parameter_overrides=plant_params, **common)
        return VehicleGraph(namespace, em, plant, logger)
    except BaseException:
        for node in made:
            node.destroy_node()
        raise


def finish_vehicle(exe: Any, graph: VehicleGraph) -> dict[str, Any]:
    """After the plant's cycle: flush, hand control back (deactivate em_node, which reports
    it on /diagnostics), let the logger take the last messages and close its bag; the
    plant's summary."""
    from rclpy.lifecycle import TransitionCallbackReturn

    plant = graph.plant
    plant.flush(1.0)
    result = dict(plant.finished.result() or {})
    if graph.em.lifecycle_state == "active":  # before the logger closes: its last status
        ok = graph.em.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        result["em_node"] = graph.em.lifecycle_state if ok else "deactivate failed"
    if graph.logger is not None:
        _drain(exe, graph.logger, len(plant.states))
        graph.logger.close()
        result["record"] = str(graph.logger.writer.path)
    return result


def run_closed_loop(
    context: Any = None,
    *,
    executor: str = "single",
    **vehicle_args: Any,
) -> dict[str, Any]:
    """Compose one vehicle's nodes (compose_vehicle's arguments) in `context`, initialised by
    the caller, run one cycle, return the plant's summary. A bad parameter raises
    NodeConfigError."""
    import rclpy.executors

    if executor == "multi":
        exe: Any = rclpy.executors.MultiThreadedExecutor(context=context)
    else:
        exe = rclpy.executors.SingleThreadedExecutor(context=context)
    graph: VehicleGraph | None = None
    try:
        graph = compose_vehicle(context, **vehicle_args)
        for node in graph.nodes:
            exe.add_node(node)
        exe.spin_until_future_complete(graph.plant.finished)
        result = finish_vehicle(exe, graph)
        result["strategy"] = vehicle_args.get("strategy", "ecms-pi")
        result["cycle"] = vehicle_args.get("cycle", "nedc")
        return result
    finally:
        nodes = graph.nodes if graph is not None else []
        for node in nodes:
            exe.remove_node(node)
        exe.shutdown()
        for node in nodes:
            node.destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``bringup``; ROS arguments (``--ros-args ...``) are left for rclpy."""
    args = list(sys.argv[1:] if argv is None else argv)
    p = build_parser()
    opts, rest = p.parse_known_args(args)  # handles --help before any ROS import
    given = {
        a.dest
        for a in p._actions
        for o in a.option_strings
        for x in args
        if x == o or x.startswith(o + "=")
    }

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from hev_em.nodes.node_params import init_ros, run_node

    def body() -> int:
        files = {n: getattr(opts, f[2:].replace("-", "_")) for n, f in PARAMS_FILE_OPTIONS.items()}
        files = {n: f for n, f in files.items() if f}
        for dest, node, name in OPTION_PARAMS:  # an option not given: the file's
            from_file = {q.name: q.value for q in file_params(files.get(node), node)}
            if dest not in given and name in from_file:
                setattr(opts, dest, from_file[name])
                given.add(dest)
        init_ros(["bringup", *rest])
        try:
            result = run_closed_loop(
                vehicle=opts.vehicle,
                cycle=opts.cycle,
                strategy=opts.strategy,
                lambda_gpj=opts.lambda_gpj,
                modes=opts.modes,
                mode=opts.mode,
                rate_factor=opts.rate_factor,
                record=opts.record,
                executor=opts.executor,
                namespace=opts.namespace,
                use_sim_time=not opts.wall_time,
                controller_vehicle=opts.controller_vehicle,
                soe_bias=opts.soe_bias,
                soe_noise_sigma=opts.soe_noise,
                soe_noise_seed=opts.soe_noise_seed,
                params_files=files,
            )
        except (KeyboardInterrupt, ExternalShutdownException):
            return 130
        finally:
            rclpy.try_shutdown()
        if opts.json:
            print(json.dumps(result))
        else:
            print(
                f"{result['cycle']} / {result['strategy']}: fuel {result['fuel_total_g']:.3f} g, "
                f"SOE end {result['soe_end']:.6f}, {result['steps']} steps in "
                f"{result['loop_wall_s']:.3f} s, {result['fallbacks']} fallbacks, "
                f"{result['clamps']} clamps"
            )
        return 0

    return run_node("bringup", body)


if __name__ == "__main__":
    sys.exit(main())
