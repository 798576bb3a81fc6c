"""The batch path (hev_em.sim.batch): every run equals its single run bit for bit, on all
three topologies; the structure the drive table relies on holds; bad batches are refused."""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest

from hev_em.cycles import load_cycle
from hev_em.model.demand import DemandSeries, demand_series
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.model.params import load_vehicle
from hev_em.model.topology import Topology
from hev_em.share import share_dir
from hev_em.sim.batch import BatchResult, BatchRun, lambda_sweep, simulate_batch, single_strategy
from hev_em.sim.batch_table import battery_bounds_w, prepare, window_free
from hev_em.sim.simulate import simulate
from hev_em.strategy.ecms import EcmsLaw

VEHICLES = ("p_hev_midsize.yaml", "s_hev.yaml", "sp_hev.yaml")


@cache
def _model(file: str) -> Topology:
    return make_topology(load_vehicle(share_dir() / "config" / file))


def _cut(demand: DemandSeries, start: int, stop: int) -> DemandSeries:
    """Steps start..stop-1 of a drive (a short drive for a fast test)."""
    arrays = {
        f.name: getattr(demand, f.name)[start:stop]
        for f in dataclasses.fields(demand)
        if isinstance(getattr(demand, f.name), np.ndarray)
    }
    return dataclasses.replace(demand, **arrays)


@cache
def _drive(file: str, cycle: str, start: int, stop: int) -> DemandSeries:
    return _cut(demand_series(_model(file).vehicle, load_cycle(cycle)), start, stop)


def _sweep(model: Topology, n: int, spread: float) -> list[BatchRun]:
    """n constant lambdas around lambda0, the config's PI and a PI of other settings."""
    st = model.vehicle.strategy
    lam = st.lambda0_gpj * np.linspace(1.0 - spread, 1.0 + spread, n)
    return lambda_sweep(lam) + [
        BatchRun("ecms-pi"),
        BatchRun("ecms-pi", 0.9 * st.lambda0_gpj, 3.0 * st.k_p_gpj, 2.0 * st.k_i_gpjs),
    ]


def assert_runs_equal(
    models: list[Topology],
    demand: DemandSeries,
    runs: list[BatchRun],
    res: BatchResult,
    which: list[int],
    soe0: float | None = None,
) -> None:
    """Runs `which` of a batch equal simulate() with their single strategy, bit for bit."""
    for i in which:
        model = models[runs[i].vehicle]
        run = simulate(model, demand, single_strategy(model, runs[i]), soe0)
        where = f"run {i} ({runs[i]})"
        assert res.fuel_g[i] == run.fuel_g, where
        assert res.e_s_end_j[i] == run.e_s_end_j, where
        assert np.array_equal(res.p_s_w[i], run["p_s_w"]), where
        assert np.array_equal(res.engine_on[i], run["engine_on"] != 0.0), where
        assert np.array_equal(res.fuel_rate_gps[i], run["fuel_rate_gps"]), where
        assert np.array_equal(res.lambda_gpj[i], run["lambda_gpj"]), where
        assert res.engine_starts[i] == run.engine_periods()["engine_starts"], where
        assert res.held_steps[i] == int(run["engine_held"].sum()), where
        assert res.broken_steps[i] == run.extra["engine_min_time_breaks"], where


@pytest.mark.parametrize(
    ("file", "cycle", "stop", "n", "soe0"),
    [
        ("p_hev_midsize.yaml", "wltc3b", 500, 10, 0.42),
        ("s_hev.yaml", "nedc", 400, 8, 0.6),
        ("sp_hev.yaml", "nedc", 160, 4, 0.6),
    ],
)
def test_each_batch_run_equals_its_single_run(
    file: str, cycle: str, stop: int, n: int, soe0: float
) -> None:
    """The file's car with its start costs and its free-start twin: the compiled loops do
    most steps of both."""
    costs = _model(file)
    demand = _drive(file, cycle, 0, stop)
    for model in (costs, make_topology(paper_vehicle(costs.vehicle))):
        runs = _sweep(model, n, 0.5)
        res = simulate_batch(model, demand, runs, soe0=soe0)
        assert res.n_runs == len(runs) and res.p_s_w.shape == (len(runs), demand.n_steps)
        assert_runs_equal([model], demand, runs, res, list(range(len(runs))), soe0)
        # the sweep reaches the SOE window, where the table alone cannot answer
        assert res.scalar_steps.sum() > 0
        assert res.scalar_steps.sum() < 0.2 * len(runs) * demand.n_steps


def test_a_start_cost_run_with_broken_minimum_times_equals_the_single_run() -> None:
    """P-HEV FTP-75 with its start costs: the law stops the engine in one-second dips inside
    an acceleration and the plant breaks min_off_s (docs/engine_starts.md); those steps go to
    the scalar code, the rest is the compiled loops', and each run equals its single run."""
    model = _model("p_hev_midsize.yaml")
    demand = demand_series(model.vehicle, load_cycle("ftp75"))
    runs = [BatchRun("ecms-pi"), BatchRun("ecms", 1.1 * model.vehicle.strategy.lambda0_gpj)]
    res = simulate_batch(model, demand, runs)
    assert_runs_equal([model], demand, runs, res, [0, 1])
    assert res.broken_steps[0] > 0  # the held state infeasible: the plant switched
    assert 0 < res.scalar_steps[0] < 0.1 * demand.n_steps


def test_a_256_lambda_nedc_sweep_equals_its_single_runs() -> None:
    model = _model("p_hev_midsize.yaml")
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    lam0 = model.vehicle.strategy.lambda0_gpj
    runs = lambda_sweep(lam0 * np.linspace(0.7, 1.3, 256))
    res = simulate_batch(model, demand, runs)
    assert_runs_equal([model], demand, runs, res, [0, 51, 127, 128, 200, 255])
    assert len(set(res.fuel_g.tolist())) > 10  # the sweep is not one run 256 times
    assert res.engine_starts.min() > 0


def test_several_vehicles_of_one_topology_in_one_batch() -> None:
    """The file's car, its free-start twin (the law (61) and no hold rules) and one with a
    narrower SOE window, each run as its own vehicle."""
    base = _model("p_hev_midsize.yaml").vehicle
    bat = base.battery.model_copy(update={"soe_min": 0.5, "soe_max": 0.7})
    models = [
        _model("p_hev_midsize.yaml"),
        make_topology(paper_vehicle(base)),
        make_topology(base.model_copy(update={"battery": bat})),
    ]
    demand = _drive("p_hev_midsize.yaml", "nedc", 0, 400)
    lam0 = base.strategy.lambda0_gpj
    runs = [BatchRun("ecms", lam0 * f, vehicle=v) for v in range(3) for f in (0.8, 1.0, 1.2)] + [
        BatchRun("ecms-pi", vehicle=v) for v in range(3)
    ]
    res = simulate_batch(models, demand, runs)
    assert_runs_equal(models, demand, runs, res, list(range(len(runs))))
    assert res.fuel_g[1] != res.fuel_g[4]  # start costs change the run


def test_a_prepared_table_is_shared_between_sweeps() -> None:
    model = _model("s_hev.yaml")
    demand = _drive("s_hev.yaml", "hwfet", 0, 200)
    table = prepare(model, demand)
    runs = _sweep(model, 3, 0.3)
    first = simulate_batch(model, demand, runs, table=table)
    again = simulate_batch(model, demand, runs, table=table)
    assert np.array_equal(first.fuel_g, again.fuel_g)
    assert np.array_equal(first.p_s_w, again.p_s_w)
    assert_runs_equal([model], demand, runs, again, [0, len(runs) - 1])


@pytest.mark.parametrize("file", VEHICLES)
def test_the_window_is_the_only_way_e_s_enters_limits_and_flows(file: str) -> None:
    """What the table relies on: wherever the SOE window leaves the battery's own P_s
    bounds, the law's intervals and the plant's applied flows are the same at every E_s."""
    model = _model(file)
    law = EcmsLaw(model)
    bat = model.battery
    e_lo, e_hi = bat.e_min_j, bat.e_max_j
    e_values = [e_lo + f * (e_hi - e_lo) for f in (0.1, 0.37, 0.5, 0.81, 0.9)]
    demand = _drive(file, "wltc3b", 0, 1800)
    checked = 0
    for k in range(0, demand.n_steps, 97):
        d = demand.at(k)
        free = [e for e in e_values if window_free(model, e, d.dt_s)]
        assert len(free) >= 2
        ref = free[0]
        on = law.engine_on_interval_w(d, ref)
        off = law.engine_off_interval_w(d, ref)
        cands = [] if on is None else law.engine_on_candidates(d, *on)
        commands = [(True, model.actuators(d, True, p)) for p in cands]
        commands += [(False, model.actuators(d, False, p)) for p in off or ()]
        applied = [model.apply(d, ref, s, a) for s, a in commands]
        for e in free[1:]:
            assert law.engine_on_interval_w(d, e) == on
            assert law.engine_off_interval_w(d, e) == off
            assert [model.apply(d, e, s, a) for s, a in commands] == applied
            checked += 1
    assert checked > 10
    # next to the window's ends it binds, and the bounds differ from the battery's own
    assert not window_free(model, e_hi - 1.0, 1.0)
    assert not window_free(model, e_lo, 1.0)
    assert bat.p_s_limits_w(0.5 * (e_lo + e_hi), 1.0) == battery_bounds_w(model)


@pytest.mark.parametrize(
    ("runs", "message"),
    [
        ([], "at least one run"),
        ([BatchRun("baseline")], "batch strategy 'baseline'"),
        ([BatchRun("ecms", vehicle=1)], "vehicle 1: the batch has 1"),
        ([BatchRun("ecms-pi", k_p_gpj=float("nan"))], "must be finite"),
    ],
)
def test_a_bad_batch_is_refused_in_one_line(runs: list[BatchRun], message: str) -> None:
    model = _model("p_hev_midsize.yaml")
    with pytest.raises(ValueError, match=message):
        simulate_batch(model, _drive("p_hev_midsize.yaml", "nedc", 0, 20), runs)


def test_a_table_of_another_drive_is_refused() -> None:
    model = _model("p_hev_midsize.yaml")
    table = prepare(model, _drive("p_hev_midsize.yaml", "nedc", 0, 20))
    with pytest.raises(ValueError, match="another drive"):
        simulate_batch(
            model, _drive("p_hev_midsize.yaml", "nedc", 0, 30), [BatchRun()], table=table
        )


def test_without_a_writable_cache_the_kernels_compile_in_the_process(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A read-only install whose user has no home: numba finds no cache directory."""
    from numba.core import caching

    from hev_em.sim import batch

    monkeypatch.setattr(caching.CacheImpl, "_locator_classes", [])
    batch._kernels.cache_clear()
    try:
        model = _model("p_hev_midsize.yaml")
        demand = _drive("p_hev_midsize.yaml", "nedc", 0, 120)
        runs = _sweep(model, 2, 0.2)
        res = simulate_batch(model, demand, runs)
        assert_runs_equal([model], demand, runs, res, [0, 2])
    finally:
        batch._kernels.cache_clear()
