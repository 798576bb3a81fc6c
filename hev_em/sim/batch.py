"""Many runs of one drive at once: lambda or PI-gain sweeps over one or several vehicles.

Each run is what simulate() gives for the strategy single_strategy() builds (`ecms`, a
constant lambda; `ecms-pi`, the PI law (71) with its own lambda_0, K_P, K_I), the plant
starting at the same SOE, the BMS reading exact and the controller's model the car. The
step loop goes over the drive once; inside a step three compiled loops over the runs
(numba, written as the scalar code they stand for) do, for every run at once:

* lambda: constant, or (71) with its saturation and anti-windup, the integrator per run;
* the engine-on branch (51)-(53): the costs of the step's candidates from the drive table
  (hev_em.sim.batch_table), the least of them with the law's tie rule;
* the engine-off branch (59), the choice (61) or (E4)-(E6) on the tick's own advantage,
  the plant's hold rules, and the plant's realised flow from the table; E_s
  (25), fuel and start fuel, the engine state.

A (run, step) the table does not answer exactly (the SOE window binds at the run's E_s,
the command is one the plant projects or falls back from, the law falls back, the command
breaks a minimum time) takes a row at the run's own
E_s (shared with the runs at the same E_s) or the scalar code itself (the run's
EcmsStrategy.step and Plant.step on its state), so every run equals its single run bit for
bit (docs/batch.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cache
from typing import Any

import numpy as np
import numpy.typing as npt

from hev_em.model.compiled import jit
from hev_em.model.demand import DemandSeries
from hev_em.model.engine_state import TIME_TOL_S, EngineState, StartRules
from hev_em.model.topology import Topology
from hev_em.sim.batch_table import (
    DriveTable,
    extend_row,
    fill_flows,
    prepare,
    shared_points,
)
from hev_em.sim.plant import Plant
from hev_em.strategy.controller import EcmsStrategy, pi_lambda_from_config
from hev_em.strategy.ecms import TIE_TOL_GPS
from hev_em.strategy.lambda_control import ConstantLambda, PiLambda
from hev_em.strategy.modes import ModeSet

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
IntpArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]
Arrays = tuple[npt.NDArray[Any], ...]  # the kernels' grouped arguments

BATCH_STRATEGIES = ("ecms", "ecms-pi")


@dataclass(frozen=True)
class BatchRun:
    """One run: a vehicle (index into the batch's models) and its lambda law. None takes
    the vehicle file's value (lambda0, K_P, K_I of its strategy section)."""

    strategy: str = "ecms"
    lambda_gpj: float | None = None  # ecms: the constant lambda; ecms-pi: lambda_0 of (71)
    k_p_gpj: float | None = None  # ecms-pi only
    k_i_gpjs: float | None = None  # ecms-pi only
    vehicle: int = 0


@dataclass(frozen=True)
class BatchResult:
    """Every run's totals and its per-step P_s, engine state, fuel rate and lambda."""

    fuel_g: FloatArray  # (R,) start fuel included, as Run.fuel_g
    e_s_end_j: FloatArray  # (R,)
    soe_end: FloatArray  # (R,)
    engine_starts: IntArray  # (R,)
    p_s_w: FloatArray  # (R, K) realised internal battery power
    engine_on: npt.NDArray[np.bool_]  # (R, K)
    fuel_rate_gps: FloatArray  # (R, K)
    lambda_gpj: FloatArray  # (R, K)
    scalar_steps: IntArray  # (R,) steps the scalar code did
    held_steps: IntArray  # (R,) commands the plant held for a minimum time
    broken_steps: IntArray  # (R,) minimum times broken (held state infeasible)
    simulated_s: float  # drive duration times the number of runs

    @property
    def n_runs(self) -> int:
        return int(self.fuel_g.size)


def lambda_sweep(lambdas_gpj: Sequence[float], vehicle: int = 0) -> list[BatchRun]:
    """`ecms` runs, one per constant lambda."""
    return [BatchRun("ecms", float(lam), vehicle=vehicle) for lam in lambdas_gpj]


def single_strategy(model: Topology, run: BatchRun, modes: ModeSet | None = None) -> EcmsStrategy:
    """The strategy whose simulate() the batch run equals."""
    st = model.vehicle.strategy
    given = [x for x in (run.lambda_gpj, run.k_p_gpj, run.k_i_gpjs) if x is not None]
    if not all(math.isfinite(x) for x in given):
        raise ValueError(f"batch run {run}: lambda and gains must be finite")
    if run.strategy == "ecms":
        lam = st.lambda0_gpj if run.lambda_gpj is None else run.lambda_gpj
        return EcmsStrategy(model, ConstantLambda(lam), modes)
    if run.strategy == "ecms-pi":
        pi = pi_lambda_from_config(model)
        pi = replace(
            pi,
            lambda0_gpj=pi.lambda0_gpj if run.lambda_gpj is None else run.lambda_gpj,
            k_p_gpj=pi.k_p_gpj if run.k_p_gpj is None else run.k_p_gpj,
            k_i_gpjs=pi.k_i_gpjs if run.k_i_gpjs is None else run.k_i_gpjs,
        )
        return EcmsStrategy(model, pi, modes)
    raise ValueError(
        f"batch strategy '{run.strategy}': choose one of {', '.join(BATCH_STRATEGIES)}"
    )


class _Runs:
    """Per-run constants, gathered from each run's vehicle and lambda law."""

    def __init__(self, table: DriveTable, runs: Sequence[BatchRun], soe0: float | None) -> None:
        ms = table.models
        for r in runs:
            if not 0 <= r.vehicle < len(ms):
                raise ValueError(f"batch run vehicle {r.vehicle}: the batch has {len(ms)}")
        self.mid = np.array([r.vehicle for r in runs], dtype=np.intp)
        self.strategies = [single_strategy(ms[r.vehicle], r, table.modes) for r in runs]
        lams = [s.lam for s in self.strategies]
        self.is_pi = np.array([isinstance(x, PiLambda) for x in lams])
        pis = [x if isinstance(x, PiLambda) else None for x in lams]

        def pi_field(name: str, default: float = 0.0) -> FloatArray:
            return np.array(
                [default if p is None else getattr(p, name) for p in pis], dtype=np.float64
            )

        self.lam0 = np.array(
            [x.lambda0_gpj if isinstance(x, PiLambda) else x.lambda_gpj for x in lams]
        )
        self.k_p, self.k_i = pi_field("k_p_gpj"), pi_field("k_i_gpjs")
        self.soe_ref, self.kin = pi_field("soe_ref"), pi_field("kinetic_soe_per_v2")
        self.lam_min = pi_field("lambda_min_gpj", -np.inf)
        self.lam_max = pi_field("lambda_max_gpj", np.inf)
        rules = [StartRules.of(m.vehicle.engine) for m in ms]
        laws = [single_strategy(m, BatchRun(), table.modes).starts for m in ms]

        def per_model(values: Sequence[float]) -> FloatArray:
            return np.asarray(values, dtype=np.float64)[self.mid]

        self.e_cap = per_model([m.battery.e_cap_j for m in ms])
        self.e_min, self.e_max = table.e_min_j[self.mid], table.e_max_j[self.mid]
        self.p_s_lo, self.p_s_hi = table.p_s_lo_w[self.mid], table.p_s_hi_w[self.mid]
        self.start_fuel = per_model([r.start_fuel_g for r in rules])
        self.stop_after = per_model([r.min_on_s - TIME_TOL_S for r in rules])  # may_stop
        self.start_after = per_model([r.min_off_s - TIME_TOL_S for r in rules])  # may_start
        self.free = np.array([r.free for r in rules])[self.mid]
        self.pen_stop = per_model([a.penalty_gps(EngineState(True, 0.0)) for a in laws])
        self.pen_start = per_model([a.penalty_gps(EngineState(False, 0.0)) for a in laws])
        self.plants = [Plant(m, soe0) for m in ms]
        self.e_s0 = per_model([p.e_s_j for p in self.plants])
        self.for_s0 = per_model([p.engine.for_s for p in self.plants])
        self.on0 = np.array([p.engine.on for p in self.plants])[self.mid]


def _prelude(
    ri: IntpArray,
    pi: Arrays,
    window: Arrays,
    mid: IntpArray,
    shared: BoolArray,
    e_s: FloatArray,
    integ: FloatArray,
    v_mps: float,
    dt: float,
    out: Arrays,
) -> int:
    """lambda_k of every run, constant or PiLambda.update (71) (saturation, anti-windup) as
    the scalar code computes it, and I_{k+1}; ri[r] = -1 where the SOE window binds at the
    run's E_s ((B2) of docs/batch.md fails), else its vehicle's row. Returns how many bind."""
    is_pi, lam0, k_p, k_i, soe_ref, kin, lam_min, lam_max, e_cap = pi
    e_min, e_max, p_s_lo, p_s_hi = window
    lam_out, integ_out = out
    n_bind = 0
    for r in range(ri.size):
        lam, i_next = lam0[r], integ[r]
        if is_pi[r]:
            err = soe_ref[r] - kin[r] * v_mps * v_mps - e_s[r] / e_cap[r]
            raw = lam0[r] + k_p[r] * err + k_i[r] * integ[r]
            lam = lam_min[r] if lam_min[r] > raw else raw  # min(max(raw, lo), hi), as Python
            lam = lam_max[r] if lam_max[r] < lam else lam
            winding_up = (raw > lam_max[r] and err > 0.0) or (raw < lam_min[r] and err < 0.0)
            if not winding_up:
                i_next = integ[r] + err * dt
        lam_out[r], integ_out[r] = lam, i_next
        binds = (e_min[r] - e_s[r]) / dt > p_s_lo[r] or (e_max[r] - e_s[r]) / dt < p_s_hi[r]
        if binds or not shared[mid[r]]:
            ri[r] = -1
            n_bind += 1
        else:
            ri[r] = mid[r]
    return n_bind


def _choose(
    ri: IntpArray,
    lam: FloatArray,
    on: BoolArray,
    for_s: FloatArray,
    row: Arrays,
    rc: Arrays,
    out: Arrays,
) -> int:
    """The law's decision for every run whose row index ri >= 0, as the scalar code does it:
    EcmsLaw.solve_engine_on's pass (51)-(53) with its tie rule, solve_engine_off (59), then
    (61) or StartAwareLaw.decide (E4)-(E6). rule_ok False: the law falls back, the command
    switches inside a minimum time, or a run's own row asks it. Returns how many chosen
    commands have no known flow yet (NaN in `unknown`)."""
    on_p, on_f, on_v, fl_p, _, _, on_ok, off_p, off_fp, _, _, off_ok = row
    free, stop_after, start_after, pen_stop, pen_start = rc
    eng_out, cand_out, side_out, rule_ok, unknown = out
    n_unknown = 0
    for r in range(ri.size):
        i = ri[r]
        unknown[r] = False
        if i < 0:
            eng_out[r], cand_out[r], side_out[r], rule_ok[r] = False, 0, 0, False
            continue
        lam_r, prev = lam[r], on[r]
        has_on, has_off = on_ok[i], off_ok[i]
        best_c, best_p, bj = 0.0, 0.0, 0
        if has_on:
            for c in range(on_p.shape[1]):
                if not on_v[i, c]:
                    break  # padding
                p = on_p[i, c]
                cost = on_f[i, c] - lam_r * p
                better = cost < best_c - TIE_TOL_GPS
                tie = cost <= best_c + TIE_TOL_GPS and (
                    abs(p) < abs(best_p) or (abs(p) == abs(best_p) and p < best_p)
                )
                if c == 0 or better or tie:
                    best_c, best_p, bj = cost, p, c
        side = 1 if lam_r >= 0.0 else 0
        cost_off = -lam_r * off_p[i, side]
        may = for_s[r] >= (stop_after[r] if prev else start_after[r])
        if free[r]:
            eng = not (has_off and (not has_on or cost_off < best_c))
        elif not may:
            eng = prev if (has_on if prev else has_off) else not prev
        elif has_on and has_off:
            g = cost_off - best_c  # H_0 - H_1 of the tick
            eng = not g < -pen_stop[r] if prev else g > pen_start[r]  # (E5), (E4)
        else:
            eng = not has_off
        eng_out[r], cand_out[r], side_out[r] = eng, bj, side
        rule_ok[r] = (has_on or has_off) and (eng == prev or may)
        if rule_ok[r] and np.isnan(fl_p[i, bj] if eng else off_fp[i, side]):
            unknown[r] = True
            n_unknown += 1
    return n_unknown


def _advance(
    ri: IntpArray,
    choice: Arrays,
    dt: float,
    state: Arrays,
    row: Arrays,
    start_fuel: FloatArray,
    out: Arrays,
) -> None:
    """Plant.step for the chosen commands, from the row's realised flows: (25), fuel and
    start fuel, StartRules.advance. ok False: the scalar code does the run's step."""
    eng_in, cand, side_in, rule_ok, _ = choice
    on, for_s, e_s, fuel, starts = state
    _, _, _, fl_p, fl_f, fl_ok, _, _, off_fp, off_ff, off_fok, _ = row
    new_on, new_for, new_e_s, new_fuel, new_starts, p_s_out, rate_out, ok_out = out
    for r in range(ri.size):
        i = ri[r]
        if i < 0 or not rule_ok[r]:
            ok_out[r] = False
            continue
        eng, prev = eng_in[r], on[r]
        if eng:
            j = cand[r]
            p_s, rate, good = fl_p[i, j], fl_f[i, j], fl_ok[i, j]
        else:
            j = side_in[r]
            p_s, rate, good = off_fp[i, j], off_ff[i, j], off_fok[i, j]
        ok_out[r] = good
        start = eng and not prev
        f = fuel[r] + rate * dt
        if start and start_fuel[r] != 0.0:
            f = f + start_fuel[r]
        new_on[r], new_fuel[r], new_e_s[r] = eng, f, e_s[r] + p_s * dt
        new_for[r] = for_s[r] + dt if eng == prev else dt
        new_starts[r] = starts[r] + 1 if start else starts[r]
        p_s_out[r], rate_out[r] = p_s, rate


@cache
def _kernels() -> tuple[Callable[..., Any], ...]:
    """_prelude, _choose and _advance compiled by numba on first use (importing this module does not
    load numba), cached as hev_em.model.compiled says."""
    return tuple(jit()(f) for f in (_prelude, _choose, _advance))


def simulate_batch(
    models: Topology | Sequence[Topology],
    demand: DemandSeries,
    runs: Sequence[BatchRun],
    soe0: float | None = None,
    modes: ModeSet | None = None,
    table: DriveTable | None = None,
) -> BatchResult:
    """Every run of `runs` over `demand`, each equal to simulate() with single_strategy().

    `table` is a prepare()d drive table of the same models, drive and modes (to share it
    between sweeps); without it the table is prepared here.
    """
    if not runs:
        raise ValueError("a batch needs at least one run")
    if table is None:
        table = prepare(models, demand, modes)
    elif table.demand is not demand or table.modes != modes:
        raise ValueError("the drive table was prepared for another drive or mode set")
    rc = _Runs(table, runs, soe0)
    return _loop(table, rc)


def _loop(table: DriveTable, rc: _Runs) -> BatchResult:
    """The step loop (module doc)."""
    n, k_steps = rc.mid.size, len(table.steps)
    mid = rc.mid
    state: Arrays = (
        rc.on0.copy(),
        rc.for_s0.copy(),
        rc.e_s0.copy(),
        np.zeros(n),
        np.zeros(n, np.int64),
    )
    spare: Arrays = tuple(a.copy() for a in state)
    integ, integ_next = np.zeros(n), np.zeros(n)
    scalar, held, broken = (np.zeros(n, dtype=np.int64) for _ in range(3))
    rec_p, rec_f, rec_lam = np.empty((k_steps, n)), np.empty((k_steps, n)), np.empty((k_steps, n))
    rec_on = np.empty((k_steps, n), dtype=np.bool_)
    ok, ri = np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.intp)
    choice: Arrays = tuple(np.empty(n, t) for t in (np.bool_, np.intp, np.intp, np.bool_, np.bool_))
    consts = (rc.free, rc.stop_after, rc.start_after, rc.pen_stop, rc.pen_start)
    pi = (rc.is_pi, rc.lam0, rc.k_p, rc.k_i, rc.soe_ref, rc.kin, rc.lam_min, rc.lam_max, rc.e_cap)
    window = (rc.e_min, rc.e_max, rc.p_s_lo, rc.p_s_hi)
    ref_sources = [(m, float(e)) for m, e in enumerate(table.reference_e_s_j)]
    prelude, choose, advance = _kernels()
    for k, (d, row) in enumerate(zip(table.steps, table.rows, strict=True)):
        dt = d.dt_s
        on, for_s, e_s, fuel, starts = state
        lam = rec_lam[k]
        n_bind = prelude(
            ri, pi, window, mid, row.shared, e_s, integ, d.speed_mps, dt, (lam, integ_next)
        )
        arrays, sources = row.arrays(), ref_sources
        if n_bind:
            own = shared_points(mid, np.flatnonzero(ri < 0), e_s)
            if own:
                points = [pt for pt, _ in own]
                arrays = extend_row(row, table.models, table.laws, d, points)
                sources = ref_sources + points
                for g, (_, sel) in enumerate(own):
                    ri[sel] = table.n_models + g
        if choose(ri, lam, on, for_s, arrays, consts, choice):
            fill_flows(table, d, row, arrays, sources, ri, choice)
        nxt = spare
        advance(ri, choice, dt, state, arrays, rc.start_fuel, (*nxt, rec_p[k], rec_f[k], ok))
        new_on, new_for, new_e_s, new_fuel, new_starts = nxt
        for r in np.flatnonzero(~ok).tolist():
            st, plant = rc.strategies[r], rc.plants[mid[r]]
            plant.e_s_j, plant.fuel_total_g = float(e_s[r]), float(fuel[r])
            plant.engine = EngineState(bool(on[r]), float(for_s[r]))
            plant.engine_starts, plant.held_steps, plant.broken_steps = int(starts[r]), 0, 0
            if isinstance(st.lam, PiLambda):
                st.lam.integral_s = float(integ[r])
            cmd = st.step(d, plant.e_s_j, plant.engine)
            if cmd.lambda_gpj != lam[r]:
                raise RuntimeError(f"batch run {r}: lambda {lam[r]} != scalar {cmd.lambda_gpj}")
            s = plant.step(d, cmd.engine_on, cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w)
            new_e_s[r], new_fuel[r] = plant.e_s_j, plant.fuel_total_g
            new_on[r], new_for[r] = plant.engine.on, plant.engine.for_s
            new_starts[r] = plant.engine_starts
            rec_p[k, r], rec_f[k, r] = s.flow.p_s_w, s.flow.fuel_rate_gps
            scalar[r] += 1
            held[r] += plant.held_steps
            broken[r] += plant.broken_steps
        spare, state = state, nxt
        integ, integ_next = integ_next, integ
        rec_on[k] = new_on
    on, for_s, e_s, fuel, starts = state
    return BatchResult(
        fuel.copy(),
        e_s.copy(),
        e_s / rc.e_cap,
        starts.copy(),
        np.ascontiguousarray(rec_p.T),
        np.ascontiguousarray(rec_on.T),
        np.ascontiguousarray(rec_f.T),
        np.ascontiguousarray(rec_lam.T),
        scalar,
        held,
        broken,
        float(np.sum(table.demand.dt_s)) * n,
    )
