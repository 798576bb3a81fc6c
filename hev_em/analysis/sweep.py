"""A sweep: the product of cycles x vehicles x strategies x ``--set`` values, one offline run
(``hev-em simulate``) per combination.

Everything a task needs is checked and loaded here, in the caller's process, before any task
starts: every cycle and vehicle file is read once, every override combination is applied and
validated (ConfigError names the key), so a bad input is one error and no half-done sweep.
A task carries the loaded cycle and the overridden vehicle itself, not their paths, so a
worker (a local process or a Ray node) reads no file. The engines (sweep_engines.py) run
the tasks; ``run_task`` is what each of them runs.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hev_em.analysis.simulate_report import reported_run
from hev_em.cycles import Cycle, load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.overrides import with_overrides
from hev_em.model.params import ConfigError, VehicleParams, load_vehicle
from hev_em.strategy.factory import STRATEGIES

#: The fields a row has besides simulate's: what the task was, and what went wrong.
LABELS = ("cycle", "vehicle_path", "strategy")
ERROR = "error"


class SweepError(ValueError):
    """A sweep that cannot start: an unknown key, a bad value, an empty product, no file."""


@dataclass(frozen=True)
class SweepTask:
    """One run of a sweep: the labels of its row and what the worker needs to run it."""

    index: int  # position in the product (rows come back in this order)
    cycle_label: str  # --cycle as given
    vehicle_path: str  # --vehicle as given (or the default vehicle's path)
    strategy: str
    settings: tuple[tuple[str, Any], ...]  # (--set key, value), in the order given
    cycle: Cycle
    vehicle: VehicleParams  # the file's vehicle with `settings` applied, validated

    def labels(self) -> dict[str, Any]:
        """The row's first fields: cycle, vehicle_path, strategy, then each --set key."""
        return {
            "cycle": self.cycle_label,
            "vehicle_path": self.vehicle_path,
            "strategy": self.strategy,
            **dict(self.settings),
        }


def parse_set(text: str) -> tuple[str, list[Any]]:
    """``key=v1,v2,...`` -> (key, values). A value is read as JSON where it is JSON (numbers
    such as 1e-4, true, [1, 2]), else kept as text; commas inside [...] do not split."""
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SweepError(f"--set {text!r}: expected key=value[,value...]")
    items = _split_top_level(rest) if rest.strip() else []
    if any(not item.strip() for item in items):
        raise SweepError(f"--set {text!r}: an empty value between commas")
    return key, [_value(item.strip()) for item in items]


def _split_top_level(text: str) -> list[str]:
    items, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += {"[": 1, "]": -1}.get(ch, 0)
        if ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return items


def _value(text: str) -> Any:
    try:
        value = json.loads(text)
    except ValueError:
        return text
    if isinstance(value, float) and not math.isfinite(value):
        return text  # NaN / Infinity: left to the vehicle's validation, as text
    return value


def sweep_tasks(
    cycles: Sequence[str],
    vehicle_paths: Sequence[str],
    strategies: Sequence[str],
    sets: Sequence[tuple[str, Sequence[Any]]] = (),
) -> list[SweepTask]:
    """The product's tasks, every input checked first (SweepError: one line naming it)."""
    keys = [key for key, _ in sets]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--set: a key given twice among {', '.join(keys)}")
    empty = [
        name
        for name, values in (
            ("--cycle", cycles),
            ("--vehicle", vehicle_paths),
            ("--strategy", strategies),
            *((f"--set {key}", values) for key, values in sets),
        )
        if not values
    ]
    if empty:
        raise SweepError(f"empty product: no values for {', '.join(empty)}")
    for name in strategies:
        if name not in STRATEGIES:
            raise SweepError(f"unknown strategy '{name}': choose one of {', '.join(STRATEGIES)}")
    loaded_cycles = {c: load_cycle(c) for c in dict.fromkeys(cycles)}
    combos = list(itertools.product(*(values for _, values in sets)))
    variants: dict[tuple[str, int], VehicleParams] = {}
    for path in dict.fromkeys(vehicle_paths):
        base = load_vehicle(path)
        for i, combo in enumerate(combos):
            variants[path, i] = _variant(base, dict(zip(keys, combo, strict=True)))
    tasks: list[SweepTask] = []
    for c, path, strategy, (i, combo) in itertools.product(
        dict.fromkeys(cycles), dict.fromkeys(vehicle_paths), strategies, enumerate(combos)
    ):
        tasks.append(
            SweepTask(
                index=len(tasks),
                cycle_label=c,
                vehicle_path=path,
                strategy=strategy,
                settings=tuple(zip(keys, combo, strict=True)),
                cycle=loaded_cycles[c],
                vehicle=variants[path, i],
            )
        )
    return tasks


def _variant(base: VehicleParams, overrides: Mapping[str, Any]) -> VehicleParams:
    """The vehicle with the overrides, validated and buildable (no override: the file's)."""
    if not overrides:
        return base
    shown = ", ".join(f"{k}={v}" for k, v in overrides.items())
    try:
        vehicle = with_overrides(base, overrides)
        make_topology(vehicle)  # a car that validates but cannot be built fails here, too
    except (ConfigError, ValueError) as exc:
        text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise SweepError(f"--set {shown}: {text}") from None
    return vehicle


def run_task(task: SweepTask) -> dict[str, Any]:
    """simulate's JSON fields of one task (what ``hev-em simulate --json`` prints for it)."""
    model = make_topology(task.vehicle)
    demand = demand_series(task.vehicle, task.cycle)
    return reported_run(model, demand, task.strategy).summary()


def task_row(
    task: SweepTask, fields: Mapping[str, Any] | None, error: str | None
) -> dict[str, Any]:
    """A row: the task's labels, then simulate's fields (those the labels do not name), then
    ``error`` (None when the run finished)."""
    row = task.labels()
    if fields is not None:
        row.update({k: v for k, v in fields.items() if k not in row})
    row[ERROR] = error
    return row
