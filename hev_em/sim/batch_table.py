"""What a batch of runs of one drive shares: the per-step candidate table of each vehicle.

A run's step depends on its state (E_s, lambda, the engine's state) only through

* lambda, in the costs phi(P_s) - lambda P_s (51) and -lambda P_s (59), and the engine
  state, in the start rules (E4)-(E6) and the plant's hold rules;
* E_s, through the SOE window of Battery.p_s_limits_w alone: every topology (P-HEV,
  P2, S-HEV, S/P-HEV) builds its limits_w, engine_off_limits_w and apply from that one
  pair of bounds, and the rest of them (MG, engine, split) does not read E_s.

So while the window does not bind (p_s_limits_w returns the battery's own terminal
bounds, (40)), the law's candidates and the plant's realised flow at each of them are
the same at every E_s: they are computed here once per step, by the model's and the law's
own scalar functions at a reference E_s where the window does not bind
(docs/batch.md; test/sim/test_batch.py checks the structure). hev_em.sim.batch reads
them; where a run's step lies outside what the table answers, it runs the scalar code.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hev_em.model.demand import Demand, DemandSeries
from hev_em.model.topology import Actuators, Topology
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import ModeSet

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class StepTable:
    """One step, for M vehicles: C engine-on candidates (padded: P_s 0, fuel inf, not ok)
    and the two ends of the engine-off interval, each with the plant's realised flow."""

    on_p_s_w: FloatArray  # (M, C) candidate P_s, in the law's order [lo, hi, kinks inside]
    on_fuel_gps: FloatArray  # (M, C) phi at the candidate (inf: padding)
    on_valid: BoolArray  # (M, C) a real candidate
    on_flow_p_s_w: FloatArray  # (M, C) P_s the plant realises for that command
    on_flow_fuel_gps: FloatArray  # (M, C) fuel rate it books
    on_flow_ok: BoolArray  # (M, C) the plant applies it as it is (no projection, fallback)
    on_ok: BoolArray  # (M,) S = 1 feasible
    off_p_s_w: FloatArray  # (M, 2) engine-off interval ends (lo, hi)
    off_flow_p_s_w: FloatArray  # (M, 2)
    off_flow_fuel_gps: FloatArray  # (M, 2)
    off_flow_ok: BoolArray  # (M, 2)
    off_ok: BoolArray  # (M,) S = 0 feasible
    shared: BoolArray  # (M,) the window is free at the row's E_s: it holds for any such E_s

    def arrays(self) -> tuple[npt.NDArray[Any], ...]:
        """The fields the batch kernel reads, in field order (shared left out)."""
        return (
            self.on_p_s_w, self.on_fuel_gps, self.on_valid, self.on_flow_p_s_w,
            self.on_flow_fuel_gps, self.on_flow_ok, self.on_ok, self.off_p_s_w,
            self.off_flow_p_s_w, self.off_flow_fuel_gps, self.off_flow_ok, self.off_ok,
        )  # fmt: skip


def unknown_flows(row: StepTable) -> None:
    """Mark every realised flow of a row prepared without flows as not yet known (NaN)."""
    row.on_flow_p_s_w.fill(np.nan)
    row.off_flow_p_s_w.fill(np.nan)


def extend_row(
    row: StepTable, models: Sequence[Topology], laws: Sequence[EcmsLaw], d: Demand,
    points: Sequence[tuple[int, float]],
) -> tuple[npt.NDArray[Any], ...]:  # fmt: skip
    """The arrays() of `row` with one row more for each (vehicle, E_s) of `points`: the
    law's candidates and engine-off ends at that E_s, their flows not yet known (NaN)."""
    per = [_own_step(models[m], laws[m], d, e, row, m) for m, e in points]
    m0, c0 = row.on_p_s_w.shape
    c = max([c0] + [len(p[0]) for p in per])
    n = m0 + len(per)
    pads = (0.0, np.inf, False, np.nan, 0.0, False, False, 0.0, np.nan, 0.0, False, False)
    out = []
    for f, a in enumerate(row.arrays()):
        shape = (n, c) if f < 6 else (n, *a.shape[1:])
        full = np.full(shape, pads[f], dtype=a.dtype)
        if f < 6:
            full[:m0, :c0] = a
        else:
            full[:m0] = a
        out.append(full)
    on_p, on_f, on_v, on_ok, off_p, off_ok = out[0], out[1], out[2], out[6], out[7], out[11]
    for i, (cands, fuels, ends) in enumerate(per, start=m0):
        k = len(cands)
        on_p[i, :k], on_f[i, :k], on_v[i, :k], on_ok[i] = cands, fuels, True, k > 0
        if ends:
            off_ok[i] = True
            off_p[i] = [p for p, *_ in ends]
    return tuple(out)


@dataclass(frozen=True)
class DriveTable:
    """The table of every step of one drive, and the vehicles' constants the batch uses."""

    models: tuple[Topology, ...]
    laws: tuple[EcmsLaw, ...]  # the law of each vehicle (its mode set)
    modes: ModeSet | None
    demand: DemandSeries
    steps: tuple[Demand, ...]
    rows: tuple[StepTable, ...]
    p_s_lo_w: FloatArray  # (M,) battery's own P_s bounds (40): the window binds beyond them
    p_s_hi_w: FloatArray
    e_min_j: FloatArray  # (M,)
    e_max_j: FloatArray
    reference_e_s_j: FloatArray  # (M,) the E_s the table was computed at

    @property
    def n_models(self) -> int:
        return len(self.models)


def battery_bounds_w(model: Topology) -> tuple[float, float]:
    """The battery's P_s bounds without the SOE window: terminal limits (40) through (24)."""
    b = model.battery
    return b.internal_from_terminal(b.p_b_min_w), b.internal_from_terminal(b.p_b_max_w)


def window_free(model: Topology, e_s_j: float, dt_s: float) -> bool:
    """Does the SOE window leave p_s_limits_w at the battery's own bounds at E_s?"""
    return model.battery.p_s_limits_w(e_s_j, dt_s) == battery_bounds_w(model)


def _finite(act: Actuators) -> bool:
    return all(math.isfinite(x) for x in act)


def realised_flow(
    model: Topology, d: Demand, e_s_j: float, engine_on: bool, act: Actuators
) -> tuple[float, float, bool]:
    """(P_s, fuel) of the flow the plant applies for a command the rules allow; not ok
    when Plant.step would go further (no flow in that state: projection or fallback)."""
    if not _finite(act):
        return 0.0, 0.0, False
    applied = model.apply(d, e_s_j, engine_on, act)
    if applied is None:
        return 0.0, 0.0, False
    flow = applied[0]
    return flow.p_s_w, flow.fuel_rate_gps, True


def _own_step(
    model: Topology, law: EcmsLaw, d: Demand, e_s_j: float, row: StepTable, m: int
) -> tuple[list[float], list[float], list[tuple[float, float, float, bool]]]:
    """The law's candidates, phi at each and the engine-off ends at a run's own E_s, from
    the step's reference row where that is exact: when the law's interval there lies inside
    the reference's, the kinks strictly inside it are the reference's kinks strictly inside
    it, in the law's order (53); phi at a P_s the reference holds is its value there
    (fuel_gps reads no E_s). Otherwise the candidates come from the law itself."""
    interval = law.engine_on_interval_w(d, e_s_j)
    off = law.engine_off_interval_w(d, e_s_j)
    ends = [] if off is None else [(p, 0.0, 0.0, False) for p in off]
    if interval is None:
        return [], [], ends
    lo, hi = interval
    ref = row.on_p_s_w[m, row.on_valid[m]].tolist()
    if len(ref) >= 2 and ref[0] <= lo and hi <= ref[1]:
        cands = [lo, hi, *(k for k in ref[2:] if lo < k < hi)]
    else:
        cands = law.engine_on_candidates(d, lo, hi)
    known = dict(zip((p.hex() for p in ref), row.on_fuel_gps[m, : len(ref)].tolist(), strict=True))
    tick = None
    fuels = []
    for p in cands:
        if p.hex() in known:
            fuels.append(known[p.hex()])
        else:
            tick = tick or model.engine_on_context(d)
            fuels.append(tick.fuel_gps(p))
    return cands, fuels, ends


def _model_step(
    model: Topology, law: EcmsLaw, d: Demand, e_ref: float, with_flows: bool
) -> tuple[list[float], list[float], list[tuple[float, float, bool]], list, bool]:
    """One vehicle, one step at E_s: the law's candidates and fuel, the realised flows
    (without with_flows: none, each one not ok), the engine-off ends, and whether the
    window is free there."""
    shared = window_free(model, e_ref, d.dt_s)
    tick = model.engine_on_context(d)
    interval = law.engine_on_interval_w(d, e_ref)
    cands: list[float] = []
    fuels: list[float] = []
    flows: list[tuple[float, float, bool]] = []
    if interval is not None:
        cands = law.engine_on_candidates(d, interval[0], interval[1])
        fuels = [tick.fuel_gps(p) for p in cands]
        if with_flows:
            flows = [
                realised_flow(model, d, e_ref, True, model.actuators(d, True, p)) for p in cands
            ]
    off = law.engine_off_interval_w(d, e_ref)
    ends = []
    if off is not None and not with_flows:
        ends = [(p, 0.0, 0.0, False) for p in off]
    elif off is not None:
        ends = [
            (p, *realised_flow(model, d, e_ref, False, model.actuators(d, False, p))) for p in off
        ]
    return cands, fuels, flows, ends, shared


def step_row(
    models: Sequence[Topology],
    laws: Sequence[EcmsLaw],
    d: Demand,
    e_s_j: Sequence[float],
    with_flows: bool = True,
) -> StepTable:
    """The table of one step for each vehicle at its E_s (the reference, or a run's own;
    without with_flows the caller fills the flows it needs with realised_flow)."""
    per = [
        _model_step(m, law, d, e, with_flows) for m, law, e in zip(models, laws, e_s_j, strict=True)
    ]
    n, c = len(per), max([2] + [len(p[0]) for p in per])
    on_p, on_f = np.zeros((n, c)), np.full((n, c), np.inf)
    on_v = np.zeros((n, c), dtype=np.bool_)
    fl_p, fl_f = np.zeros((n, c)), np.zeros((n, c))
    fl_ok = np.zeros((n, c), dtype=np.bool_)
    off_p, off_fp, off_ff = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    off_fok = np.zeros((n, 2), dtype=np.bool_)
    off_ok, shared = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
    for i, (cands, fuels, flows, ends, ok) in enumerate(per):
        k = len(cands)
        on_p[i, :k], on_f[i, :k], on_v[i, :k] = cands, fuels, True
        for j, (p_s, fuel, good) in enumerate(flows):
            fl_p[i, j], fl_f[i, j], fl_ok[i, j] = p_s, fuel, good
        if ends:
            off_ok[i] = True
            for j, (p, p_s, fuel, good) in enumerate(ends):
                off_p[i, j], off_fp[i, j], off_ff[i, j], off_fok[i, j] = p, p_s, fuel, good
        shared[i] = ok
    return StepTable(
        on_p, on_f, on_v, fl_p, fl_f, fl_ok, on_v[:, 0].copy(),
        off_p, off_fp, off_ff, off_fok, off_ok, shared,
    )  # fmt: skip


def prepare(
    models: Topology | Sequence[Topology], demand: DemandSeries, modes: ModeSet | None = None
) -> DriveTable:
    """The table of `demand` for each vehicle, by the law's and the model's own functions."""
    ms = (models,) if not isinstance(models, Sequence) else tuple(models)
    if not ms:
        raise ValueError("a batch needs at least one vehicle")
    laws = tuple(EcmsLaw(m, modes) for m in ms)
    e_ref = [0.5 * (m.battery.e_min_j + m.battery.e_max_j) for m in ms]
    steps = tuple(demand.steps())
    rows = tuple(step_row(ms, laws, d, e_ref, with_flows=False) for d in steps)
    for row in rows:
        unknown_flows(row)  # filled by the batch as its runs choose them
    bounds = np.array([battery_bounds_w(m) for m in ms], dtype=np.float64).reshape(-1, 2)
    return DriveTable(
        ms,
        laws,
        modes,
        demand,
        steps,
        rows,
        bounds[:, 0].copy(),
        bounds[:, 1].copy(),
        np.array([m.battery.e_min_j for m in ms]),
        np.array([m.battery.e_max_j for m in ms]),
        np.array(e_ref),
    )


def shared_points(
    mid: npt.NDArray[np.intp], idx: npt.NDArray[np.intp], e_s: FloatArray
) -> list[tuple[tuple[int, float], npt.NDArray[np.intp]]]:
    """The (vehicle, E_s) that two or more of the runs `idx` (window binding) share, with
    those runs: a run held at the window's end (E_s = E_min or E_max exactly), runs of the
    same trajectory. A row at that E_s answers them all exactly."""
    out = []
    for m in np.unique(mid[idx]).tolist():
        runs_m = idx[mid[idx] == m]
        values, inverse, counts = np.unique(e_s[runs_m], return_inverse=True, return_counts=True)
        for g in np.flatnonzero(counts >= 2).tolist():
            out.append(((m, float(values[g])), runs_m[inverse == g]))
    return out


def fill_flows(
    table: DriveTable,
    d: Demand,
    row: StepTable,
    arrays: tuple[npt.NDArray[Any], ...],
    sources: list[tuple[int, float]],
    ri: npt.NDArray[np.intp],
    choice: tuple[npt.NDArray[Any], ...],
) -> None:
    """The realised flow of each command chosen this step and not yet known (NaN), by
    realised_flow at its row's E_s (sources[i]: vehicle and E_s of row i of `arrays`); a
    reference row (of `row`) keeps it for the steps of later runs."""
    eng, cand, side, _, unknown = choice
    c = arrays[0].shape[1]
    need = np.flatnonzero(unknown)
    slot = np.where(eng[need], cand[need], c + side[need])
    on_p, off_p = arrays[0], arrays[7]
    for code in np.unique(ri[need] * (c + 2) + slot).tolist():
        i, j = divmod(code, c + 2)
        m, e_s = sources[i]
        model = table.models[m]
        on = j < c
        p = on_p[i, j] if on else off_p[i, j - c]
        got = realised_flow(model, d, e_s, on, model.actuators(d, on, float(p)))
        targets = [arrays, row.arrays()] if i < table.n_models else [arrays]
        for t in targets:
            if on:
                t[3][i, j], t[4][i, j], t[5][i, j] = got
            else:
                t[8][i, j - c], t[9][i, j - c], t[10][i, j - c] = got
