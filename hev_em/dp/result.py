"""What a DP run returns and the settings the strict and the relaxed DP share."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from hev_em.dp.backward import Backward, DpInfeasibleError
from hev_em.dp.engine_dp import EngineBackward
from hev_em.dp.grid import Grid
from hev_em.model.topology import Topology
from hev_em.sim.run import Run

Terminal = Literal["equal", "at_least"]
Store = Literal["auto", "float64", "float32"]

#: Default SOE resolution: 0.005 % of E_cap per grid step.
DEFAULT_SOE_RES = 5e-5

#: "auto" keeps V in float64 up to this size, beyond it float32 relative to each stage's
#: minimum (~1e-5 g resolution; the forward pass re-evaluates every fuel in float64).
AUTO_FLOAT64_MAX_BYTES = 32 * 2**20

#: Problems with more node-stages than this get a progress bar when progress=None.
AUTO_PROGRESS_MIN = 5e7


@dataclass
class DpResult:
    """The DP optimum: the physical run of its policy, and what the DP itself found."""

    run: Run  # the forward run through the true model (all signals)
    value_g: float  # optimum of the discretised problem (backward pass)
    grid: Grid
    soe_res: float  # grid step as a fraction of E_cap
    terminal: Terminal
    wall_s: dict[str, float] = field(default_factory=dict)  # stages, backward, forward, total
    backward: Backward | EngineBackward | None = None  # value function (kept if asked for)
    #: What the run breaks (relax=True only): SOE window, end constraint; [] when none.
    violations: list[dict[str, Any]] = field(default_factory=list)
    #: relax=True: the window and end SOE the returned run was solved for.
    relaxed: dict[str, Any] | None = None

    @property
    def fuel_g(self) -> float:
        """Fuel of the optimal policy run through the true model."""
        return self.run.fuel_g

    @property
    def e_s_end_j(self) -> float:
        return self.run.e_s_end_j

    @property
    def soe_end(self) -> float:
        return self.run.e_s_end_j / self.run.e_cap_j

    @property
    def soe(self) -> np.ndarray:
        """SOE after each step (for the Fig.-5 plot); t_s in run['t_s']."""
        return self.run["soe"]

    def grid_info(self) -> dict[str, Any]:
        g = self.grid
        return {
            "soe_res": self.soe_res,
            "step_j": g.de_j,
            "n_nodes": g.n_nodes,
            "soe_min": g.e_min_j / self.run.e_cap_j,
            "soe_max": g.e_max_j / self.run.e_cap_j,
            "soe_ref": g.e_ref_j / self.run.e_cap_j,
            "n_stages": g.n_stages,
        }

    def extra(self) -> dict[str, Any]:
        """What result.json adds for a DP run (Run.summary merges it)."""
        return {
            "grid": self.grid_info(),
            "terminal": self.terminal,
            "dp_value_g": self.value_g,
            "wall_s": self.wall_s.get("total", float("nan")),
            "wall_s_parts": dict(self.wall_s),
            **({} if self.relaxed is None else {"violations": self.violations}),
            **({} if self.relaxed is None else {"relaxed": self.relaxed}),
        }

    def to_run(self) -> Run:
        """The forward run with the DP's figures in `extra` (result.json, timeseries.csv)."""
        return replace(self.run, extra={**self.run.extra, **self.extra()})

    def summary(self) -> dict[str, Any]:
        """result.json of the DP (fuel_g, soe_end, grid, wall_s, ...)."""
        return self.to_run().summary()


def start_and_reference(
    model: Topology, soe0: float | None, soe_ref: float | None
) -> tuple[float, float]:
    """SOE at the start and at the end (defaults: battery.soe0, strategy.soe_ref), both
    inside the SOE window, or DpInfeasibleError."""
    v, bat = model.vehicle, model.battery
    soe0 = v.battery.soe0 if soe0 is None else soe0
    soe_ref = v.strategy.soe_ref if soe_ref is None else soe_ref
    for name, s in (("soe0", soe0), ("soe_ref", soe_ref)):
        if not bat.soe_min <= s <= bat.soe_max:
            raise DpInfeasibleError(
                f"{name} = {s} lies outside the SOE window [{bat.soe_min}, {bat.soe_max}]"
            )
    return soe0, soe_ref


def wall_parts(t_start: float, t_stages: float, t_back: float, t_end: float) -> dict[str, float]:
    """DpResult.wall_s: the stages, backward and forward passes and their total, s."""
    return {
        "stages": t_stages - t_start,
        "backward": t_back - t_stages,
        "forward": t_end - t_back,
        "total": t_end - t_start,
    }


def value_dtype(store: Store, size: int) -> type[np.floating]:
    """The value function's float type: "auto" keeps float64 up to AUTO_FLOAT64_MAX_BYTES."""
    if store == "auto":
        return np.float64 if size * 8 <= AUTO_FLOAT64_MAX_BYTES else np.float32
    return np.float64 if store == "float64" else np.float32


def show_progress(size: int, progress: bool | None) -> bool:
    """progress=None: a bar for large problems on a terminal."""
    return (size >= AUTO_PROGRESS_MIN and sys.stderr.isatty()) if progress is None else progress


@contextmanager
def progress_bar(total: int, show: bool, desc: str) -> Iterator[Callable[[int], None] | None]:
    """A tqdm bar ticked once per stage (backward, then forward), or nothing."""
    if not show:
        yield None
        return
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is a pinned dependency; a bare checkout still runs
        yield None
        return
    bar = tqdm(total=total, desc=desc, unit="stage", mininterval=0.5, leave=False)
    count = [0]
    chunk = max(1, total // 200)

    def tick(_k: int) -> None:
        count[0] += 1
        if count[0] % chunk == 0:
            bar.update(chunk)

    try:
        yield tick
    finally:
        bar.update(count[0] - bar.n)
        bar.close()
