"""Forward pass: the DP policy replayed from the true state through the plant.

The DP value is that of the discretised problem; the reported fuel must be
physical. So the policy is a Strategy that the offline runner drives with the
true model: at the plant's E_s (a node up to rounding, or above one after a
rounded-down step) it minimises the exact stage fuel plus V_{k+1} of the node
each landing rounds down to, over the same decisions as the backward pass,
with the bounds (and the SOE window) evaluated at that true E_s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from types import ModuleType

import numpy as np
import numpy.typing as npt

from hev_em.dp.backward import Backward
from hev_em.dp.grid import SNAP_TOL
from hev_em.dp.stages import Stage
from hev_em.model.compiled import Deferred
from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState
from hev_em.model.topology import Topology
from hev_em.strategy.controller import Command
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import Mode, ModeSet, classify

FloatArray = npt.NDArray[np.float64]

#: Relative cost slack under which two decisions tie (then the smaller |P_s| wins).
TIE_REL = 1e-12


#: A decision as _fold keeps it: (value, |P_s| tie key, engine on, P_s, node).
Best = tuple[float, float, bool, float, int]
#: The engine-off branch's stage fuel: none (branch_best reads no breakpoints).
_NO_FUEL = np.empty(0)
#: No start fuel added to a branch (free starts: the stage fuel plus V_{k+1}, nothing else).
_NO_START = math.nan
#: Why a forward step has no decision: the true state left what the backward pass solved.
_LEFT = "(the true state left the region the backward pass solved)"


def _forward_kernel() -> ModuleType:
    from hev_em.dp import forward_kernel  # compiled: load numba on first use

    return forward_kernel


_fk = Deferred(_forward_kernel)


class DpPolicy:
    """Strategy protocol (hev_em.strategy.controller.Strategy) over a solved DP."""

    name = "dp"

    def __init__(
        self,
        model: Topology,
        stages: Sequence[Stage],
        backward: Backward,
        modes: ModeSet | None = None,
        on_step: Callable[[int], None] | None = None,
        serve_beyond: bool = False,
    ) -> None:
        self.model = model
        self.modes = ModeSet() if modes is None else modes
        self.law = EcmsLaw(model, self.modes)
        self.stages = stages
        self.bw = backward
        self.on_step = on_step
        #: serve_beyond: a step with no finite decision gets the plant's fallback (counted
        #: in left_region) instead of an error.
        self.serve_beyond = serve_beyond
        self.left_region: list[int] = []

    def reset(self) -> None:
        """Stateless: the step index comes with the demand."""

    def _grid_at(self, k1: int) -> tuple[float, float, int, int, float, float]:
        """Boundary k1 of the grid as forward_kernel.landings reads it."""
        g = self.bw.grid
        return g.e_ref_j, g.de_j, g.n_lo, g.n_nodes, g.e_max_j, float(g.offset[k1])

    def _landings(
        self, k: int, e_s_j: float, dt: float, interval: tuple[float, float]
    ) -> tuple[int, int, FloatArray] | None:
        """Nodes a..b of stage k+1 reachable with P_s in `interval`, and the P_s landing on each
        (one compiled call: forward_kernel.landings, the grid's own arithmetic)."""
        lo, hi = interval
        a, b, p = _fk.landings(self._grid_at(k + 1), e_s_j, dt, lo, hi, SNAP_TOL)
        return None if a > b else (a, b, p)

    def step(self, d: Demand, e_s_j: float, engine: EngineState | None = None) -> Command:
        """Best decision at the true E_s: exact stage fuel + V_{k+1} (rounded-down landing)."""
        k = d.step
        st = self.stages[k]
        if st.forced:
            return self._served_as_plant(d, e_s_j)
        dt = st.dt_s
        g = self.bw.grid
        rows, base = self.bw.rows[k + 1], float(self.bw.base_g[k + 1])
        best: Best | None = None
        interval = self.law.engine_on_interval_w(d, e_s_j) if st.on_p_s_w is not None else None
        if interval is not None and (cand := self._landings(k, e_s_j, dt, interval)) is not None:
            a, _, p = cand
            assert st.on_fuel_gps is not None
            i, vmin = _fk.branch_best(
                p, st.on_p_s_w, st.on_fuel_gps, dt, _NO_START, rows, a, base, TIE_REL
            )
            best = _fold(vmin, p, i, True, a, best)
        off = self._engine_off_interval(d, e_s_j) if st.off_p_s_w is not None else None
        if off is not None and (cand := self._landings(k, e_s_j, dt, off)) is not None:
            a, _, p = cand
            i, vmin = _fk.branch_best(p, _NO_FUEL, _NO_FUEL, dt, _NO_START, rows, a, base, TIE_REL)
            best = _fold(vmin, p, i, False, a, best)
        chosen = self._chosen(k, e_s_j, best, _LEFT)
        if chosen is None:
            return self._served_as_plant(d, e_s_j)
        engine_on, p_s, node = chosen
        fuel = _fk.interp_one(p_s, st.on_p_s_w, st.on_fuel_gps) if engine_on else 0.0  # np.interp
        act = self.model.actuators(d, engine_on, p_s)  # MO driving: the MG's own point
        lam = _costate_gpj(rows, node, g.de_j)
        mode = classify(engine_on, d.p_d_w, p_s, fuel)
        return Command(k, engine_on, act.p_em_w, p_s, lam, mode, fuel, act.p_em1_w, act.p_em2_w)

    def _chosen(
        self, k: int, e_s_j: float, best: Best | None, where: str
    ) -> tuple[bool, float, int] | None:
        """(engine on, P_s, node) of the best decision of step k; None when there is none and
        serve_beyond (the step is served as the plant serves it); else a RuntimeError."""
        if best is not None and math.isfinite(best[0]):
            if self.on_step is not None:
                self.on_step(k)
            _, _, engine_on, p_s, node = best
            return engine_on, p_s, node
        if self.serve_beyond:
            self.left_region.append(k)
            return None
        raise RuntimeError(
            f"DP forward pass: no feasible decision at step {k} from E_s = {e_s_j:.3f} J {where}"
        )

    def _served_as_plant(self, d: Demand, e_s_j: float) -> Command:
        """The plant's fallback (engine on, safe_actuators): what the plant serves a step
        beyond the drive train with, so the run books it as the backward pass did."""
        if self.on_step is not None:
            self.on_step(d.step)
        act, _ = self.model.safe_actuators(d, e_s_j)
        flow = self.model.flow_of(d, True, act)
        return Command(
            d.step,
            True,
            act.p_em_w,
            flow.p_s_w,
            0.0,
            Mode.FALLBACK,
            flow.fuel_rate_gps,
            act.p_em1_w,
            act.p_em2_w,
        )

    def _engine_off_interval(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        """(P_s lo, hi) with the engine off at the true E_s, as in stage_of."""
        return self.law.engine_off_interval_w(d, e_s_j)


def _fold(
    vmin: float, p: np.ndarray, i: int, engine_on: bool, first_node: int, best: Best | None
) -> Best | None:
    """The running best after a branch whose choice is node first_node + i at value vmin
    (i < 0: the branch has none): a lower value by more than TIE_REL wins, an equal one
    (within TIE_REL) only with a smaller |P_s|, so on an exact tie the first branch (engine
    on) stays."""
    if i < 0:
        return best
    cand = (vmin, abs(float(p[i])), engine_on, float(p[i]), first_node + i)
    if best is None or cand[0] < best[0] - TIE_REL * max(1.0, abs(cand[0])):
        return cand
    if cand[0] <= best[0] + TIE_REL * max(1.0, abs(cand[0])) and cand[1] < best[1]:
        return cand
    return best


def _costate_gpj(v: np.ndarray, j: int, de_j: float) -> float:
    """-dV/dE at node j (g/J): DP's counterpart of lambda, 0 where V is one-sided inf."""
    n = v.size
    up = float(v[j + 1]) if j + 1 < n else math.inf
    down = float(v[j - 1]) if j >= 1 else math.inf
    here = float(v[j])
    if math.isfinite(up) and math.isfinite(down):
        return (down - up) / (2.0 * de_j)
    if math.isfinite(up) and math.isfinite(here):
        return (here - up) / de_j
    if math.isfinite(down) and math.isfinite(here):
        return (down - here) / de_j
    return 0.0
