"""Core objects <-> message fields, written once as data.

Each `Fields` table lists, for one message type, which message field holds which attribute
of the core object (a dotted path for nested ones, e.g. PlantStep.flow.p_m_w) and its kind.
`values(obj)` gives the message's field values in table order and `make(values, t_s)`
builds the core object back; the header stamp is the object's `stamp` attribute (simulation
time). Floats cross unchanged (float64 in, float64 out), so a ROS closed loop computes on
the very numbers the offline runner does. The nodes set these values on ROS messages
(hev_em.nodes.convert); the offline recorder writes them as bag dicts (`message_dict`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from operator import attrgetter
from typing import Any

from hev_em.messages import topics
from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState
from hev_em.model.topology import PowerFlow
from hev_em.sim.plant import PlantStep
from hev_em.strategy.controller import Command
from hev_em.strategy.modes import Mode

_NS_PER_S = 1_000_000_000


def stamp_parts(t_s: float) -> tuple[int, int]:
    """Simulation time [s] as (sec, nanosec), nearest ns; negative or non-finite -> (0, 0)."""
    if not math.isfinite(t_s) or t_s <= 0.0:
        return 0, 0
    ns = round(t_s * _NS_PER_S)
    return ns // _NS_PER_S, ns % _NS_PER_S


def seconds(sec: int, nanosec: int) -> float:
    """A stamp as seconds (exact for whole seconds, the bundled cycles' grid)."""
    return sec + nanosec / _NS_PER_S


def mode_of(value: int) -> Mode:
    """The Mode of a message's mode number; an unknown number reads as FALLBACK."""
    try:
        return Mode(value)
    except ValueError:
        return Mode.FALLBACK


@dataclass(frozen=True)
class Storage:
    """A StorageState in core form: the battery, and the engine, at the start of step k."""

    step: int
    t_s: float
    e_s_j: float
    soe: float
    e_cap_j: float
    p_b_min_w: float
    p_b_max_w: float
    soe_min: float
    soe_max: float
    engine_state_valid: bool = False  # False: the engine state is unknown (older recordings)
    engine_running: bool = False
    engine_state_s: float = 0.0

    @classmethod
    def of(
        cls, step: int, t_s: float, e_s_j: float, battery: Battery, engine: EngineState | None
    ) -> Storage:
        return cls(
            step,
            t_s,
            e_s_j,
            battery.soe(e_s_j),
            battery.e_cap_j,
            battery.p_b_min_w,
            battery.p_b_max_w,
            battery.soe_min,
            battery.soe_max,
            engine is not None,
            engine is not None and engine.on,
            0.0 if engine is None else engine.for_s,
        )

    @property
    def engine(self) -> EngineState | None:
        """The engine state the plant sent, or None if it sent none."""
        if not self.engine_state_valid:
            return None
        return EngineState(self.engine_running, self.engine_state_s)


@dataclass(frozen=True)
class Kind:
    """How a value crosses: `out` core -> message, `back` message -> core."""

    name: str
    out: Callable[[Any], Any]
    back: Callable[[Any], Any]


FLOAT = Kind("float", float, float)
INT = Kind("int", int, int)
BOOL = Kind("bool", bool, bool)
STR = Kind("str", str, str)
MODE = Kind("mode", int, mode_of)


@dataclass(frozen=True)
class Fields:
    """The field table of one message type."""

    topic: str
    core: type
    #: (message field, core attribute path, kind), in message order.
    table: tuple[tuple[str, str, Kind], ...]
    #: Core attribute that is the header stamp; None: the caller gives the stamp.
    stamp: str | None = "t_s"
    #: Nested core objects: path -> (type, attributes the message does not carry).
    nested: tuple[tuple[str, type, tuple[tuple[str, Any], ...]], ...] = ()
    #: Core attributes the message does not carry, with the value they get.
    missing: tuple[tuple[str, Any], ...] = ()

    @cached_property
    def names(self) -> tuple[str, ...]:
        """The message fields, in table order."""
        return tuple(m for m, _, _ in self.table)

    def names_of(self, kind: Kind) -> tuple[str, ...]:
        return tuple(m for m, _, k in self.table if k is kind)

    def core_name(self, field: str) -> str:
        """The core attribute (last part of its path) that a message field holds."""
        return next(c for m, c, _ in self.table if m == field).rpartition(".")[2]

    def values(self, obj: Any) -> list[Any]:
        """The message's field values of `obj`, in table order."""
        return [k.out(v) for v, k in zip(self._get(obj), self._kinds, strict=True)]

    def make(self, values: Sequence[Any], t_s: float | None = None) -> Any:
        """The core object of a message's field values (in table order). A stamp attribute
        the message does not carry as a field is `t_s` (the header stamp in seconds)."""
        kw = {leaf: back(values[i]) for i, leaf, back in self._flat}
        if self.missing:
            kw.update(self.missing)
        if self._stamp_from_header:
            kw[self.stamp] = t_s  # type: ignore[index]
        for path, cls, extra, plan in self._nested:
            kw[path] = cls(**{leaf: back(values[i]) for i, leaf, back in plan}, **dict(extra))
        return self.core(**kw)

    def stamp_s(self, obj: Any) -> float:
        assert self.stamp is not None
        return float(getattr(obj, self.stamp))

    @cached_property
    def _get(self) -> Callable[[Any], tuple[Any, ...]]:
        return attrgetter(*(c for _, c, _ in self.table))

    @cached_property
    def _flat(self) -> tuple[tuple[int, str, Callable[[Any], Any]], ...]:
        return tuple((i, p, k.back) for i, (_, p, k) in enumerate(self.table) if "." not in p)

    @cached_property
    def _nested(self) -> tuple[tuple[str, type, Any, Any], ...]:
        return tuple(
            (
                path,
                cls,
                extra,
                tuple(
                    (i, p.rpartition(".")[2], k.back)
                    for i, (_, p, k) in enumerate(self.table)
                    if p.rpartition(".")[0] == path
                ),
            )
            for path, cls, extra in self.nested
        )

    @cached_property
    def _stamp_from_header(self) -> bool:
        return self.stamp is not None and self.stamp not in {p for _, p, _ in self.table}

    @cached_property
    def read(self) -> Callable[[Any], tuple[Any, ...]]:
        """The message's field values, in table order, from an object with them as
        attributes (a ROS message)."""
        return attrgetter(*self.names)

    @cached_property
    def _kinds(self) -> tuple[Kind, ...]:
        return tuple(k for _, _, k in self.table)


def _same(kind: Kind, *names: str) -> tuple[tuple[str, str, Kind], ...]:
    """Fields whose message and core names are the same."""
    return tuple((n, n, kind) for n in names)


DEMAND = Fields(
    topics.DRIVE_DEMAND,
    Demand,
    (
        ("step", "step", INT),
        *_same(FLOAT, "speed_mps", "accel_mps2", "grade"),
        ("gear", "gear", INT),
        *_same(FLOAT, "omega_d_radps", "tau_d_nm", "p_d_w", "p_l_w", "omega_ice_radps", "dt_s"),
        ("clutch_slipping", "clutch_slipping", BOOL),
    ),
)
STORAGE = Fields(
    topics.BATTERY,
    Storage,
    (
        ("step", "step", INT),
        *_same(FLOAT, "e_s_j", "soe", "e_cap_j", "p_b_min_w", "p_b_max_w", "soe_min", "soe_max"),
        *_same(BOOL, "engine_state_valid", "engine_running"),
        ("engine_state_s", "engine_state_s", FLOAT),
    ),
)
COMMAND = Fields(
    topics.EM_COMMAND,
    Command,
    (
        ("step", "step", INT),
        ("p_em_w", "p_em_w", FLOAT),
        ("engine_on", "engine_on", BOOL),
        ("p_s_w", "p_s_w", FLOAT),
        ("lambda_gpj", "lambda_gpj", FLOAT),
        ("mode", "mode", MODE),
        *_same(FLOAT, "cost_gps", "p_em1_w", "p_em2_w"),
    ),
    stamp=None,  # an EmCommand carries the stamp of the demand it answers
)
_FLOW = "flow."
PLANT = Fields(
    topics.PLANT_STATE,
    PlantStep,
    (
        ("step", "step", INT),
        ("t_s", "t_s", FLOAT),
        ("fuel_rate_gps", _FLOW + "fuel_rate_gps", FLOAT),
        ("fuel_total_g", "fuel_total_g", FLOAT),
        *((n, _FLOW + n, FLOAT) for n in ("p_m_w", "p_em_w", "p_e_w", "p_b_w", "p_s_w")),
        ("p_brake_w", _FLOW + "p_brake_w", FLOAT),
        ("soe", "soe", FLOAT),
        ("e_s_j", "e_s_j", FLOAT),
        ("omega_ice_radps", _FLOW + "omega_ice_radps", FLOAT),
        ("engine_on", _FLOW + "engine_on", BOOL),
        ("mode", "mode", MODE),
        ("command_clamped", "clamped", BOOL),
        ("fallback_used", "fallback", BOOL),
        ("fallback_reason", "reason", STR),
        ("distance_m", "distance_m", FLOAT),
        ("engine_held", "engine_held", BOOL),
        ("engine_starts", "engine_starts", INT),
    ),
    # PlantState has no slip power: a PlantStep read back has flow.p_slip_w NaN.
    nested=(("flow", PowerFlow, (("p_slip_w", math.nan),)),),
)

#: PlantState fields that recordings made before engine starts were modelled lack.
PLANT_ENGINE_FIELDS = ("engine_held", "engine_starts")

#: The field table of each closed-loop topic.
BY_TOPIC: dict[str, Fields] = {f.topic: f for f in (DEMAND, STORAGE, COMMAND, PLANT)}


def header(t_s: float) -> dict[str, Any]:
    """A std_msgs/Header as a bag dict."""
    sec, nanosec = stamp_parts(t_s)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": ""}


def message_dict(fields: Fields, obj: Any, t_s: float | None = None) -> dict[str, Any]:
    """The whole message of `obj` as a bag dict; `t_s` is the stamp where the object has
    none (EmCommand)."""
    stamp = fields.stamp_s(obj) if t_s is None else t_s
    return {"header": header(stamp), **dict(zip(fields.names, fields.values(obj), strict=True))}
