"""The engine-state DP under a memory budget (hev_em.dp.checkpoint): a table over the budget
is served from checkpoints with every value, and so every result, bit for bit the same."""

from __future__ import annotations

import numpy as np
import pytest
from topologies.cases import car_demand, car_model

import hev_em.dp.engine_dp as engine_dp
from hev_em.cycles import Cycle, load_cycle
from hev_em.dp import DpResult, solve_dp
from hev_em.dp.checkpoint import CheckpointedRows, segment_rows, stored_bytes
from hev_em.dp.result import Store
from hev_em.model.demand import DemandSeries, demand_series

#: Small enough that the test problems are checkpointed, large enough for sqrt(N) segments.
TINY_BUDGET_BYTES = 4 * 2**20


def _head(cycle: Cycle, n_steps: int) -> Cycle:
    """The first n_steps of a cycle (a short cycle that still ends at standstill)."""
    sl = slice(0, n_steps + 1)
    gear = None if cycle.gear is None else cycle.gear[sl]
    return Cycle(
        f"{cycle.name}-{n_steps}", cycle.time_s[sl], cycle.speed_mps[sl], cycle.grade[sl], gear
    )


def _pair(
    monkeypatch: pytest.MonkeyPatch, car: str, demand: DemandSeries, res: float, store: Store
) -> tuple[DpResult, DpResult]:
    """The DP unbounded, then under TINY_BUDGET_BYTES (set as the module's budget)."""
    model = car_model(car)
    full = solve_dp(model, demand, res, store=store, keep_backward=True)
    monkeypatch.setattr(engine_dp, "ROWS_BUDGET_BYTES", TINY_BUDGET_BYTES)
    bounded = solve_dp(model, demand, res, store=store, keep_backward=True)
    return full, bounded


def _assert_same(full: DpResult, bounded: DpResult) -> None:
    assert full.backward is not None and bounded.backward is not None
    table = full.backward.rows
    rows = bounded.backward.rows
    assert isinstance(table, np.ndarray)
    assert isinstance(rows, CheckpointedRows)
    assert table.nbytes > TINY_BUDGET_BYTES  # the budget did bind
    assert rows.nbytes <= TINY_BUDGET_BYTES
    segments = -(-len(full.run["t_s"]) // rows.k_rows)
    assert segments >= 2 and rows.recomputed == segments - 1  # each once, but the kept one
    assert bounded.value_g == full.value_g
    assert bounded.fuel_g == full.fuel_g
    a, b = full.run.signals, bounded.run.signals
    assert a.keys() == b.keys()
    for key in a:  # SOE, engine state, costate (lambda_gpj), fuel, ... at every step
        assert np.array_equal(a[key], b[key], equal_nan=True), key
    assert np.array_equal(full.backward.base_g, bounded.backward.base_g)
    assert np.array_equal(table, np.asarray(rows))
    assert np.array_equal(table[7, 1], rows[7, 1]) and np.array_equal(table[-1], rows[-1])


@pytest.mark.parametrize("store", ["float32", "float64"])
def test_nedc_p_hev_bounded_equals_unbounded(monkeypatch: pytest.MonkeyPatch, store: Store) -> None:
    """The default P-HEV with its file's start costs on NEDC: float32 rows with per-stage
    bases, and float64 rows, are recomputed to the same bits."""
    full, bounded = _pair(monkeypatch, "p_hev", car_demand("p_hev", "nedc"), 1e-3, store)
    _assert_same(full, bounded)


def test_short_cycle_s_hev_bounded_equals_unbounded(monkeypatch: pytest.MonkeyPatch) -> None:
    model = car_model("s_hev")
    demand = demand_series(model.vehicle, _head(load_cycle("nedc"), 400))
    full, bounded = _pair(monkeypatch, "s_hev", demand, 1e-3, "float32")
    _assert_same(full, bounded)


def test_under_the_budget_the_table_is_kept_whole() -> None:
    r = solve_dp(car_model("p_hev"), car_demand("p_hev", "nedc"), 1e-3, keep_backward=True)
    assert r.backward is not None and isinstance(r.backward.rows, np.ndarray)


@pytest.mark.parametrize("n", [1, 2, 17, 1180, 86_400])
def test_segments_fit_the_budget(n: int) -> None:
    row_b, ckpt_b = 7 * 1001 * 4, 7 * 1031 * 8
    k_min = segment_rows(n, row_b, ckpt_b, 0)  # no budget met: the least memory
    least = min(stored_bytes(n, k, row_b, ckpt_b) for k in range(1, n + 1))
    assert stored_bytes(n, k_min, row_b, ckpt_b) <= least
    budget = 2 * stored_bytes(n, k_min, row_b, ckpt_b)
    k = segment_rows(n, row_b, ckpt_b, budget)
    assert k >= k_min and stored_bytes(n, k, row_b, ckpt_b) <= budget
    assert k == n or stored_bytes(n, k + 1, row_b, ckpt_b) > budget
