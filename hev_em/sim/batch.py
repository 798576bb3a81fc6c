"""Many runs of one drive at once: lambda or PI-gain sweeps over one or several vehicles.

Each run is what simulate() gives for the strategy single_strategy() builds (`ecms`, a
constant lambda; `ecms-pi`, the PI law (71) with its own lambda_0, K_P, K_I), the plant
starting at the same SOE, the BMS reading exact and the controller's model the car. The
step loop goes over the drive once; inside a step everything is numpy across runs:

* lambda: constant, or (71) with its saturation and anti-windup, the integrator per run;
* the engine-on branch (51)-(53): the costs of the step's candidates from the drive table
  (hev_em.sim.batch_table), the least of them with the law's tie rule;
* the engine-off branch (59), the choice (61) or (E4)-(E6), the plant's hold rules, and
  the plant's realised flow from the table; E_s (25), fuel and start fuel, the engine state.

A (run, step) the table does not answer exactly, because the SOE window binds at the
run's E_s, the chosen command is one the plant projects or falls back from, the law falls
back, or the command breaks a minimum time, is done by the scalar code itself (the run's
EcmsStrategy.step and Plant.step on its state), so every run equals its single run bit for
bit (docs/batch.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from hev_em.model.demand import DemandSeries
from hev_em.model.engine_state import TIME_TOL_S, EngineState, StartRules
from hev_em.model.topology import Topology
from hev_em.sim.batch_table import DriveTable, StepTable, prepare, step_row
from hev_em.sim.plant import Plant
from hev_em.strategy.controller import EcmsStrategy, pi_lambda_from_config
from hev_em.strategy.ecms import TIE_TOL_GPS
from hev_em.strategy.lambda_control import ConstantLambda, PiLambda
from hev_em.strategy.modes import ModeSet

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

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
            return np.array([getattr(p, name) if p else default for p in pis], dtype=np.float64)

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


def _least_cost(
    cost: FloatArray, p_s: FloatArray, valid: npt.NDArray[np.bool_]
) -> tuple[npt.NDArray[np.intp], FloatArray]:
    """The law's pass over the candidates (ecms.EcmsLaw.solve_engine_on), row by row:
    a candidate replaces the best when cheaper by more than TIE_TOL_GPS, or within it and
    of smaller (|P_s|, P_s)."""
    rows = np.arange(cost.shape[0])
    j = np.zeros(cost.shape[0], dtype=np.intp)
    best, bp = cost[:, 0].copy(), p_s[:, 0].copy()
    for c in range(1, cost.shape[1]):
        x, p = cost[:, c], p_s[:, c]
        better = x < best - TIE_TOL_GPS
        a, b = np.abs(p), np.abs(bp)
        smaller = (a < b) | ((a == b) & (p < bp))
        upd = valid[:, c] & (better | ((x <= best + TIE_TOL_GPS) & smaller))
        best, bp, j = np.where(upd, x, best), np.where(upd, p, bp), np.where(upd, c, j)
    return j, cost[rows, j]


def _engine_on(
    row: StepTable, mid: npt.NDArray[np.intp], lam: FloatArray
) -> tuple[npt.NDArray[np.intp], FloatArray]:
    """Index and cost of the law's engine-on candidate of each run (51)-(53).

    Where one candidate is cheaper than every other by more than 2 TIE_TOL_GPS the pass
    of the law ends on it whatever the order, so the argmin is its answer; the other rows
    (ties, an interval of one point) take the law's pass itself."""
    cp, cf = row.on_p_s_w[mid], row.on_fuel_gps[mid]
    cost = cf - lam[:, None] * cp  # phi - lambda * P_s (51); padding: inf
    j = np.argmin(cost, axis=1)
    rows = np.arange(cost.shape[0])
    best = cost[rows, j]
    near = np.count_nonzero(cost <= (best + 2.0 * TIE_TOL_GPS)[:, None], axis=1) > 1
    near &= row.on_ok[mid]
    if near.any():
        jn, bn = _least_cost(cost[near], cp[near], row.on_valid[mid[near]])
        j[near], best[near] = jn, bn
    return j, best


@dataclass(frozen=True)
class _Step:
    """What the table says a step does for some runs."""

    on: npt.NDArray[np.bool_]  # S of the step
    p_s_w: FloatArray  # realised
    fuel_rate_gps: FloatArray
    ok: npt.NDArray[np.bool_]  # False: the scalar code must do it


def _decide(
    row: StepTable,
    mid: npt.NDArray[np.intp],
    lam: FloatArray,
    on: npt.NDArray[np.bool_],
    for_s: FloatArray,
    rc: _Runs,
    sel: npt.NDArray[np.intp] | slice,
) -> _Step:
    """The law (61) or (E4)-(E6) and the plant's flow, for the runs `sel` (row index mid)."""
    j, cost_on = _engine_on(row, mid, lam)
    on_ok, off_ok = row.on_ok[mid], row.off_ok[mid]
    side = (lam >= 0.0).astype(np.intp)  # (59): the end lambda prefers
    cost_off = -lam * row.off_p_s_w[mid, side]
    free_on = ~(off_ok & (~on_ok | (cost_off < cost_on)))  # (61), engine on at a tie
    may_switch = np.where(on, for_s >= rc.stop_after[sel], for_s >= rc.start_after[sel])
    pen = np.where(on, rc.pen_stop[sel], rc.pen_start[sel])
    switch = np.where(on, cost_off + pen < cost_on, cost_on + pen < cost_off)  # (E5), (E4)
    rules_on = np.where(
        ~may_switch,
        np.where(np.where(on, on_ok, off_ok), on, ~on),  # (E6): the held branch if feasible
        np.where(on_ok & off_ok, switch != on, ~off_ok),
    )
    new_on = np.where(rc.free[sel], free_on, rules_on)
    # scalar code: the law's fallback, a switch inside a minimum time, a projected command
    ok = (on_ok | off_ok) & ((new_on == on) | may_switch)
    ok &= np.where(new_on, row.on_flow_ok[mid, j], row.off_flow_ok[mid, side])
    p_s = np.where(new_on, row.on_flow_p_s_w[mid, j], row.off_flow_p_s_w[mid, side])
    rate = np.where(new_on, row.on_flow_fuel_gps[mid, j], row.off_flow_fuel_gps[mid, side])
    return _Step(new_on, p_s, rate, ok)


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


def _own_rows(
    table: DriveTable, k: int, rc: _Runs, idx: npt.NDArray[np.intp], e_s: FloatArray
) -> list[tuple[StepTable, npt.NDArray[np.intp]]]:
    """Rows at the runs' own E_s, for the runs of `idx` (window binding) that share one
    E_s with another (a run held at the window's end: E_s = E_min or E_max exactly)."""
    out = []
    d = table.steps[k]
    for m in np.unique(rc.mid[idx]).tolist():
        runs_m = idx[rc.mid[idx] == m]
        values, inverse, counts = np.unique(
            e_s[runs_m], return_inverse=True, return_counts=True
        )
        for g in np.flatnonzero(counts >= 2).tolist():
            e = float(values[g])
            row = step_row([table.models[m]], [table.laws[m]], d, [e])
            out.append((row, runs_m[inverse == g]))
    return out


def _loop(table: DriveTable, rc: _Runs) -> BatchResult:
    """The step loop (module doc)."""
    n, k_steps = rc.mid.size, len(table.steps)
    mid = rc.mid
    e_s, fuel = rc.e_s0.copy(), np.zeros(n)
    on, for_s = rc.on0.copy(), rc.for_s0.copy()
    starts = np.zeros(n, dtype=np.int64)
    integ = np.zeros(n)
    scalar = np.zeros(n, dtype=np.int64)
    held = np.zeros(n, dtype=np.int64)
    broken = np.zeros(n, dtype=np.int64)
    rec_p = np.empty((k_steps, n))
    rec_f = np.empty((k_steps, n))
    rec_on = np.empty((k_steps, n), dtype=np.bool_)
    rec_lam = np.empty((k_steps, n))
    any_pi = bool(rc.is_pi.any())
    everyone = slice(None)
    for k, (d, row) in enumerate(zip(table.steps, table.rows, strict=True)):
        dt = d.dt_s
        lam = rc.lam0
        integ_before = integ
        if any_pi:  # (71): lambda_k, then I_{k+1} unless winding up
            v = d.speed_mps
            err = rc.soe_ref - rc.kin * v * v - e_s / rc.e_cap
            raw = rc.lam0 + rc.k_p * err + rc.k_i * integ
            lam_pi = np.minimum(np.maximum(raw, rc.lam_min), rc.lam_max)
            wind = ((raw > rc.lam_max) & (err > 0.0)) | ((raw < rc.lam_min) & (err < 0.0))
            integ = np.where(rc.is_pi & ~wind, integ + err * dt, integ)
            lam = np.where(rc.is_pi, lam_pi, rc.lam0)
        step = _decide(row, mid, lam, on, for_s, rc, everyone)
        new_on, p_s, rate, ok = step.on, step.p_s_w, step.fuel_rate_gps, step.ok
        binds = (
            ((rc.e_min - e_s) / dt > rc.p_s_lo)  # the SOE window binds: not the table's row
            | ((rc.e_max - e_s) / dt < rc.p_s_hi)
            | ~row.shared[mid]
        )
        ok &= ~binds
        if binds.any():
            for own, sel in _own_rows(table, k, rc, np.flatnonzero(binds), e_s):
                zero = np.zeros(sel.size, dtype=np.intp)
                got = _decide(own, zero, lam[sel], on[sel], for_s[sel], rc, sel)
                new_on[sel], p_s[sel], rate[sel], ok[sel] = got.on, got.p_s_w, got.fuel_rate_gps, got.ok
        # the plant (25), fuel, start fuel, engine state
        start = new_on & ~on
        new_fuel = fuel + rate * dt
        new_fuel = np.where(start & (rc.start_fuel != 0.0), new_fuel + rc.start_fuel, new_fuel)
        new_for = np.where(new_on == on, for_s + dt, dt)
        new_e_s = e_s + p_s * dt
        new_starts = starts + start
        for r in np.flatnonzero(~ok).tolist():
            st, plant = rc.strategies[r], rc.plants[mid[r]]
            plant.e_s_j, plant.fuel_total_g = float(e_s[r]), float(fuel[r])
            plant.engine = EngineState(bool(on[r]), float(for_s[r]))
            plant.engine_starts, plant.held_steps, plant.broken_steps = int(starts[r]), 0, 0
            if isinstance(st.lam, PiLambda):
                st.lam.integral_s = float(integ_before[r])
            cmd = st.step(d, plant.e_s_j, plant.engine)
            if cmd.lambda_gpj != lam[r]:
                raise RuntimeError(f"batch run {r}: lambda {lam[r]} != scalar {cmd.lambda_gpj}")
            s = plant.step(d, cmd.engine_on, cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w)
            new_e_s[r], new_fuel[r] = plant.e_s_j, plant.fuel_total_g
            new_on[r], new_for[r] = plant.engine.on, plant.engine.for_s
            new_starts[r] = plant.engine_starts
            p_s[r], rate[r] = s.flow.p_s_w, s.flow.fuel_rate_gps
            scalar[r] += 1
            held[r] += plant.held_steps
            broken[r] += plant.broken_steps
        e_s, fuel, on, for_s, starts = new_e_s, new_fuel, new_on, new_for, new_starts
        rec_p[k], rec_f[k], rec_on[k], rec_lam[k] = p_s, rate, on, lam
    return BatchResult(
        fuel,
        e_s,
        e_s / rc.e_cap,
        starts,
        np.ascontiguousarray(rec_p.T),
        np.ascontiguousarray(rec_on.T),
        np.ascontiguousarray(rec_f.T),
        np.ascontiguousarray(rec_lam.T),
        scalar,
        held,
        broken,
        float(np.sum(table.demand.dt_s)) * n,
    )
