"""Parameter declaration, start-up errors and main() shared by the hev_em nodes.

declare_params() declares a node's ParamTable (hev_em.nodes.param_table) with descriptors
and ranges. A bad parameter must stop a node with one clear line and a non-zero exit code,
not a traceback: the nodes raise NodeConfigError, and run_node() prints it and returns 2.
"""

from __future__ import annotations

import re
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hev_em.model.factory import make_topology
from hev_em.model.params import ConfigError, load_vehicle
from hev_em.nodes.param_table import VEHICLE, FromVehicle, Param, ParamTable, parser
from hev_em.share import default_vehicle_path

#: Exit code of a node that refused to start because of its parameters.
EXIT_CONFIG = 2

_TYPE_NAMES = {
    bool: "a boolean",
    int: "an integer",
    float: "a floating-point number",
    str: "a string",
    list: "a list of strings",
}


class NodeConfigError(ValueError):
    """A node parameter is invalid; the message names it and says what is allowed."""


def descriptor(
    description: str,
    range_: tuple[float, float] | None = None,
    *,
    read_only: bool = False,
    constraints: str = "",
) -> ParameterDescriptor:
    """A descriptor with a range that matches the default's type (float or int)."""
    d = ParameterDescriptor(
        description=description, read_only=read_only, additional_constraints=constraints
    )
    if range_ is not None:
        lo, hi = range_
        if isinstance(lo, int) and isinstance(hi, int):
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        else:
            d.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
    return d


_PARAM_TYPES = {
    bool: Parameter.Type.BOOL,
    int: Parameter.Type.INTEGER,
    float: Parameter.Type.DOUBLE,
    str: Parameter.Type.STRING,
    list: Parameter.Type.STRING_ARRAY,
}


def declare(node: Node, p: Param, default: Any) -> Any:
    """Declare one parameter and return its value; a bad override is a NodeConfigError.

    A `default` of None declares the parameter with its type and no value (a default taken
    from the vehicle): its value is None unless it was given (-p, a parameter file)."""
    constraints = f"one of {', '.join(p.choices)}" if p.choices else ""
    desc = descriptor(p.description, p.range, read_only=not p.dynamic, constraints=constraints)
    try:
        initial = _PARAM_TYPES[p.type] if default is None else default
        value = node.declare_parameter(p.name, initial, desc).value
    except InvalidParameterTypeException as exc:
        want = _TYPE_NAMES.get(p.type, p.type.__name__)
        hint = " (write e.g. 1.0, not 1)" if p.type is float else ""
        msg = f"parameter '{p.name}': expected {want}{hint}; {p.description}"
        raise NodeConfigError(msg) from exc
    except InvalidParameterValueException as exc:
        got = re.search(r"value \((.*?)\) for parameter", str(exc))
        shown = got.group(1) if got else "the given value"
        lo_hi = p.range
        where = f"is outside [{lo_hi[0]:g}, {lo_hi[1]:g}]" if lo_hi else "is not allowed"
        raise NodeConfigError(f"parameter '{p.name}': {shown} {where}; {p.description}") from exc
    if p.choices:
        choice(p.name, value, p.choices)
    if p.required and not value:
        raise NodeConfigError(f"parameter '{p.name}': required ({p.description})")
    return value


@dataclass
class Declared:
    """A node's parameter values; with a `vehicle` parameter also the loaded vehicle.

    A default taken from the vehicle (FromVehicle) is filled in by load_vehicle_into(); the
    names given explicitly (-p, a parameter file) are in `explicit`, and win."""

    values: dict[str, Any] = field(default_factory=dict)
    vehicle: Any = None  # VehicleParams
    model: Any = None  # its Topology
    explicit: frozenset[str] = frozenset()

    def __getitem__(self, name: str) -> Any:
        return self.values[name]


def declare_params(node: Node, table: ParamTable, *, load: bool = True) -> Declared:
    """Declare every parameter of `table` in order and check it. A default taken from the
    vehicle (FromVehicle) is declared without a value, so a parameter file never carries one
    vehicle's value onto another; with `load` the shared `vehicle` parameter
    (param_table.VEHICLE) is loaded here and those defaults are its values."""
    out = Declared()
    for p in table.params:
        from_vehicle = isinstance(p.default, FromVehicle)
        out.values[p.name] = declare(node, p, None if from_vehicle else p.default_for(None))
    out.explicit = frozenset(
        p.name
        for p in table.params
        if isinstance(p.default, FromVehicle) and out.values[p.name] is not None
    )
    if load:
        load_vehicle_into(out, table)
    return out


def load_vehicle_into(out: Declared, table: ParamTable) -> Declared:
    """Load the `vehicle` parameter's file (NodeConfigError if it is bad) and fill in every
    default taken from it that was not given explicitly."""
    if "vehicle" in table.names and table["vehicle"] == VEHICLE:
        out.vehicle, out.model = _load_vehicle(out.values["vehicle"])
    for p in table.params:
        if isinstance(p.default, FromVehicle) and p.name not in out.explicit:
            out.values[p.name] = p.default_for(out.vehicle)
    return out


def choice(name: str, value: str, allowed: Sequence[str]) -> str:
    """Check a string parameter against its allowed values."""
    if value not in allowed:
        raise NodeConfigError(f"parameter '{name}': {value!r} is not one of {', '.join(allowed)}")
    return value


def init_ros(args: Sequence[str]) -> None:
    """rclpy.init; ROS arguments rcl cannot parse are a NodeConfigError, not a traceback."""
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation

    # rclpy's own SIGINT handler shuts the context down (spin ends in ExternalShutdownException,
    # as on SIGTERM) and then calls the previous Python handler: with the default one that
    # raises KeyboardInterrupt at any bytecode, even inside rclpy's Task.__init__, whose
    # half-built Task then prints a traceback from __del__. Ignoring it leaves rclpy's path.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        rclpy.init(args=list(args))
    except rclpy_implementation.RCLError as exc:
        raise NodeConfigError(f"ROS arguments: {exc}") from None


def run_node(prog: str, body: Callable[[], int]) -> int:
    """Run a node's main body; a NodeConfigError becomes one line on stderr and exit code 2."""
    try:
        return body()
    except NodeConfigError as exc:
        text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        print(f"{prog}: error: {text}", file=sys.stderr)
        return EXIT_CONFIG


def _load_vehicle(path: str) -> tuple[Any, Any]:
    """The `vehicle` parameter's file, loaded and validated: (VehicleParams, Topology)."""
    try:
        vehicle = load_vehicle(path or default_vehicle_path())
        return vehicle, make_topology(vehicle)
    except (ConfigError, OSError) as exc:  # OSError: no data files (hev_em.share)
        raise NodeConfigError(f"parameter 'vehicle': {exc}") from None


def node_main(
    table: ParamTable,
    argv: Sequence[str] | None,
    factory: Callable[[], Node],
    until_finished: bool = False,
) -> int:
    """The `main()` of a node executable: --help before rclpy.init, then spin.

    `until_finished` nodes (plant, player) spin until their `finished` future is done,
    flush, and stay alive only if their `exit_at_end` is false. Ctrl-C and SIGTERM end the
    spin cleanly; destroy_node() runs in every case (the logger closes its bag there).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.impl.implementation_singleton import rclpy_implementation

    prog = table.node
    args = list(sys.argv[1:] if argv is None else argv)
    parser(prog, table.summary, table).parse_known_args(args)  # --help before rclpy.init

    def body() -> int:
        init_ros([prog, *args])
        node: Any = None
        try:
            node = factory()
            if until_finished:
                rclpy.spin_until_future_complete(node, node.finished)
                if node.finished.done():
                    node.flush()
                    if not node.exit_at_end:
                        rclpy.spin(node)
            else:
                rclpy.spin(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except rclpy_implementation.RCLError:
            if rclpy.ok():  # else a signal shut the context down inside rclpy's wait
                raise
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        return 0

    return run_node(prog, body)
