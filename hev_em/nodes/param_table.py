"""Node parameters declared once, as data: name, type, default, description, range or
choices, and whether they may change at run time.

One `ParamTable` per node drives its declare_parameter calls (hev_em.nodes.node_params),
its start-up checks, its `--help`, its module docstring and its shipped YAML parameter file
(config/<node>.yaml, written by ``python -m hev_em_sim.node_files``). docs/nodes.md lists
every table. This module imports no ROS.
"""

from __future__ import annotations

import argparse
import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class FromVehicle:
    """A default taken from the vehicle file: a dotted path into VehicleParams."""

    path: str

    def resolve(self, vehicle: Any) -> Any:
        value = vehicle
        for part in self.path.split("."):
            value = getattr(value, part)
        return value


@dataclass(frozen=True)
class Param:
    """One parameter of a node."""

    name: str
    type: type  # bool | int | float | str | list (of strings)
    default: Any  # a value of `type`, or FromVehicle
    description: str
    range: tuple[float, float] | None = None  # inclusive
    choices: tuple[str, ...] = ()
    dynamic: bool = False  # may change at run time (else read-only)
    required: bool = False  # '' is refused (str only)

    def default_for(self, vehicle: Any) -> Any:
        if isinstance(self.default, FromVehicle):
            return self.type(self.default.resolve(vehicle))
        return list(self.default) if self.type is list else self.default

    def constraint(self) -> str:
        """The allowed values in words ('' if any value of the type is)."""
        if self.choices:
            return " | ".join(self.choices)
        if self.range is not None:
            return f"{_num(self.range[0])}..{_num(self.range[1])}"
        return "required" if self.required else ""

    def default_text(self) -> str:
        if isinstance(self.default, FromVehicle):
            return f"the vehicle's {self.default.path}"
        return _yaml_value(self.default)

    def help_line(self) -> str:
        extra = (self.constraint(), "settable at run time" if self.dynamic else "")
        notes = "; ".join(x for x in extra if x)
        head = f"  {self.name} ({self.type.__name__}, default {self.default_text()})"
        pad = " " * 6
        body = textwrap.fill(self.description, 88, initial_indent=pad, subsequent_indent=pad)
        return f"{head}{': ' + notes if notes else ''}\n{body}"


@dataclass(frozen=True)
class ParamTable:
    """The parameters of one node, in declaration order."""

    node: str
    summary: str  # one paragraph: what the node does
    params: tuple[Param, ...]

    def __getitem__(self, name: str) -> Param:
        return next(p for p in self.params if p.name == name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def dynamic(self) -> frozenset[str]:
        return frozenset(p.name for p in self.params if p.dynamic)

    def help_text(self) -> str:
        """The parameter list of --help and of the node's docstring."""
        lines = [p.help_line() for p in self.params]
        return (
            "Parameters (--ros-args -p name:=value, or --params-file "
            f"config/{self.node}.yaml; read-only unless settable at run time):\n" + "\n".join(lines)
        )

    def docstring(self, head: str | None) -> str:
        """A module docstring: `head`, then the parameter list."""
        return f"{(head or '').rstrip()}\n\n{self.help_text()}\n"

    def yaml(self, vehicle: Any) -> str:
        """The node's ROS 2 parameter file, every parameter at its default; those taken from
        the vehicle are commented out (unset, each vehicle's own applies)."""
        out = [
            f"# {self.node} parameters (ROS 2 parameter file), generated from the node's",
            "# parameter table by `python -m hev_em_sim.node_files`: do not edit by hand.",
            f"#   {self.node} --ros-args --params-file config/{self.node}.yaml",
            "# Every value is checked at start; a bad one stops the node with a one-line error"
            " (exit code 2).",
            f"{self.node}:",
            "  ros__parameters:",
        ]
        for p in self.params:
            note = p.description
            if p.constraint():
                note += f"; {p.constraint()}"
            if p.dynamic:
                note += "; settable at run time"
            if isinstance(p.default, FromVehicle):
                # No value here: a value in this file would override every vehicle's own.
                out.append(f"    # {p.name + ':':<28}# {note}")
                out.append(f"    #   unset: {p.default_text()}; set it to override the vehicle")
                continue
            value = f"{p.name}: {_yaml_value(p.default_for(vehicle))}"
            out.append(f"    {value:<30}# {note}")
        return "\n".join(out) + "\n"

    def markdown(self) -> str:
        """The table as Markdown (docs/nodes.md)."""
        rows = [
            f"### {self.node}",
            "",
            self.summary,
            "",
            "| parameter | type | default | allowed | run time | description |",
            "|---|---|---|---|---|---|",
        ]
        for p in self.params:
            rows.append(
                f"| `{p.name}` | {p.type.__name__} | `{p.default_text()}` | {p.constraint()} | "
                f"{'settable' if p.dynamic else 'read-only'} | {p.description} |"
            )
        return "\n".join(rows)


def _num(x: float) -> str:
    return f"{x:g}"


def _yaml_value(value: Any) -> str:
    """A YAML scalar (or flow list) that reads back as the same value and type."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"no YAML for {value!r}")
        text = repr(value)
        mant, e, exp = text.partition("e")
        if e:  # 7e-05 -> 7.0e-5: a float to YAML 1.1 too, and the exponent as written
            mant = mant if "." in mant else mant + ".0"
            sign = "-" if exp.startswith("-") else ""
            text = f"{mant}e{sign}{exp.lstrip('+-').lstrip('0') or '0'}"
        return text
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, Sequence):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    raise TypeError(f"no YAML for {value!r}")


#: Parameters that more than one node declares the same way.
VEHICLE = Param("vehicle", str, "", "vehicle YAML file; '' = the bundled config/p_hev_midsize.yaml")
DIAGNOSTICS_PERIOD = Param(
    "diagnostics_period_s", float, 1.0, "period of /diagnostics [s]", (0.01, 60.0)
)


def parser(prog: str, summary: str, table: ParamTable | None = None) -> argparse.ArgumentParser:
    """The argument parser of an executable: its summary and, for a node, its parameters
    (ROS arguments pass through; the nodes use it only for --help)."""
    return argparse.ArgumentParser(
        prog=prog,
        description=textwrap.fill(summary, 88),
        epilog=table.help_text() if table is not None else None,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
