"""The DP's view of one step: what P_s each engine state allows and what it costs.

The DP grid carries the SOE window, so the bounds here are the pure power
bounds (38)-(40), taken at a stored energy in the middle of the window where
the window does not bind. With the engine on (S = 1) the fuel rate is convex
and piecewise linear in P_s between the law's candidate points (the bounds
and the kinks of (24), (7), (33)), so a stage is fully described by those
points and their fuel. With the engine off (S = 0) the fuel is zero and P_s
is one point when propelling (MO, eq. (56)-(57)) or an interval when braking
(R: any regen share up to r_b, the brakes take the rest).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from operator import attrgetter
from types import ModuleType

import numpy as np
import numpy.typing as npt

from hev_em.model.compiled import Deferred
from hev_em.model.demand import Demand, DemandSeries
from hev_em.model.topology import Topology
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import ModeSet

FloatArray = npt.NDArray[np.float64]

#: Relative slack when checking that the engine-on fuel is convex in P_s.
CONVEX_TOL = 1e-9

#: Candidate points closer than this (W) are one breakpoint: no ill-conditioned slopes.
MERGE_W = 1e-6


def _stage_kernel() -> ModuleType:
    from hev_em.dp import stage_kernel  # compiled: load numba on first use

    return stage_kernel


_sk = Deferred(_stage_kernel)


@dataclass(frozen=True)
class Stage:
    """One step of the DP: the S = 1 fuel as breakpoints, the S = 0 P_s interval."""

    dt_s: float
    #: S = 1: P_s breakpoints, ascending, first and last are the bounds (None: infeasible).
    on_p_s_w: FloatArray | None
    #: S = 1: fuel rate at the breakpoints (g/s); linear in between, convex overall.
    on_fuel_gps: FloatArray | None
    #: S = 0: feasible P_s interval, lo == hi when propelling (None: infeasible).
    off_p_s_w: tuple[float, float] | None
    #: True: beyond the drive train, served by the plant's fallback (one engine-on point).
    forced: bool = False

    def __post_init__(self) -> None:
        if (self.on_p_s_w is None) != (self.on_fuel_gps is None):
            raise ValueError("on_p_s_w and on_fuel_gps must both be given or both be None")
        if self.on_p_s_w is not None and self.on_fuel_gps is not None:
            p, f = self.on_p_s_w, self.on_fuel_gps
            if p.ndim != 1 or p.shape != f.shape or p.size == 0:
                raise ValueError("on_p_s_w and on_fuel_gps must be 1-D and of equal length")
            # Nondecreasing: the DP's rounded-down landings cost the fuel at the cell's
            # lowest P_s. Convex: the law's candidates are then all the kinks.
            failed = _sk.check_on_breakpoints(
                np.asarray(p, dtype=np.float64), np.asarray(f, dtype=np.float64), CONVEX_TOL
            )
            if failed:
                raise ValueError(_sk.FAILURES[failed])
        if self.off_p_s_w is not None:
            lo, hi = self.off_p_s_w
            if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
                raise ValueError("off_p_s_w must be a finite interval lo <= hi")
        if not self.dt_s > 0.0:
            raise ValueError("dt_s must be positive")

    def on_fuel_at(self, p_s_w: FloatArray) -> FloatArray:
        """S = 1 fuel rate (g/s) at P_s inside the bounds: the exact PWL interpolation."""
        assert self.on_p_s_w is not None and self.on_fuel_gps is not None
        return np.interp(p_s_w, self.on_p_s_w, self.on_fuel_gps)


def _mid_window_j(model: Topology) -> float:
    bat = model.battery
    return 0.5 * (bat.e_min_j + bat.e_max_j)


def _check_window_not_binding(model: Topology, d: Demand, e_mid_j: float) -> None:
    """The mid-window trick only holds if a step cannot cross half the window."""
    bat = model.battery
    lo, hi = bat.p_s_limits_w(e_mid_j, d.dt_s)
    if lo > bat.internal_from_terminal(bat.p_b_min_w) or hi < bat.internal_from_terminal(
        bat.p_b_max_w
    ):
        raise ValueError(
            f"step {d.step}: dt {d.dt_s} s is so long that the SOE window limits P_s "
            "from mid-window; the DP needs steps that cannot cross half the window"
        )


def forced_stage(model: Topology, d: Demand, e_s_j: float) -> Stage:
    """A step beyond the drive train, served as the plant serves it: its fallback
    (safe_actuators, engine on, sim/plant.py), one P_s at that flow's fuel."""
    act, _ = model.safe_actuators(d, e_s_j)
    flow = model.flow_of(d, True, act)
    return Stage(
        float(d.dt_s),
        np.array([flow.p_s_w], dtype=np.float64),
        np.array([flow.fuel_rate_gps], dtype=np.float64),
        None,
        forced=True,
    )


def stage_of(
    model: Topology, law: EcmsLaw, d: Demand, modes: ModeSet, serve_beyond: bool = False
) -> Stage:
    """The Stage of one demand, from the model's own bounds, kinks and fuel.

    serve_beyond: a step where neither engine state is feasible becomes the plant's
    fallback (forced_stage) instead of a stage without decisions."""
    e_mid = _mid_window_j(model)
    _check_window_not_binding(model, d, e_mid)
    on_p: FloatArray | None = None
    on_f: FloatArray | None = None
    interval = law.engine_on_interval_w(d, e_mid)  # eq. (52), mode exclusion included
    if interval is not None:
        lo, hi = interval
        pts = [lo]
        if hi > lo:
            for p in sorted(law.engine_on_candidates(d, lo, hi)):
                if p - pts[-1] > MERGE_W:  # a kink on a bound adds no piece
                    pts.append(p)
            if len(pts) > 1 and pts[-1] != hi:  # hi merged into a kink: keep the bound
                pts[-1] = hi
        on_p = np.array(pts, dtype=np.float64)
        fuel_gps = model.engine_on_context(d).fuel_gps  # law.engine_on_cost's fuel, one tick
        on_f = np.array([fuel_gps(p) for p in pts], dtype=np.float64)
    off = law.engine_off_interval_w(d, e_mid)  # (54)-(58), mode exclusion included
    if serve_beyond and on_p is None and off is None:
        return forced_stage(model, d, e_mid)
    return Stage(float(d.dt_s), on_p, on_f, off)


#: The physical fields of a Demand: a stage depends on these only (not on step, t_s).
_PHYSICS = attrgetter(*(f.name for f in fields(Demand) if f.name not in ("step", "t_s")))


def build_stages(
    model: Topology,
    demand: DemandSeries | Sequence[Demand],
    modes: ModeSet | None = None,
    serve_beyond: bool = False,
) -> list[Stage]:
    """One Stage per step of the cycle; equal demands (idling, repeated phases) share one.

    serve_beyond: steps beyond the drive train become forced stages (stage_of)."""
    modes = ModeSet() if modes is None else modes
    law = EcmsLaw(model, modes)
    steps = demand.steps() if isinstance(demand, DemandSeries) else list(demand)
    cache: dict[tuple[object, ...], Stage] = {}
    out = []
    for d in steps:
        key = _PHYSICS(d)
        st = cache.get(key)
        if st is None:
            st = cache[key] = stage_of(model, law, d, modes, serve_beyond)
        out.append(st)
    return out
