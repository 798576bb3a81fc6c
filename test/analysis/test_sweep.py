"""The sweep's product, its input checks, and the local engine: each row equals its single
run bit for bit, and a task whose worker raises or dies is a row with its error."""

from __future__ import annotations

import os
from typing import Any

import pytest

import hev_em
from hev_em.analysis.sweep import LABELS, SweepError, SweepTask, parse_set, run_task, sweep_tasks
from hev_em.analysis.sweep_engines import run_sweep
from hev_em.model.overrides import with_overrides
from hev_em.share import default_vehicle_path

VEHICLE = str(default_vehicle_path())
K_P = "strategy.k_p_gpj"
K_I = "strategy.k_i_gpjs"


def single_run(task: SweepTask) -> hev_em.Run:
    """The task as one ``hev_em.simulate`` of the vehicle file with the overrides applied."""
    vehicle = hev_em.load_vehicle(task.vehicle_path)
    if task.settings:
        vehicle = with_overrides(vehicle, dict(task.settings))
    return hev_em.simulate(vehicle, hev_em.load_cycle(task.cycle_label), task.strategy)


def assert_rows_equal_single_runs(tasks: list[SweepTask], rows: list[dict[str, Any]]) -> None:
    """Every row: its task's labels and, bit for bit, the single run's summary (but wall_s)."""
    assert len(rows) == len(tasks)
    for task, row in zip(tasks, rows, strict=True):
        assert row["error"] is None, row["error"]
        assert {k: row[k] for k in task.labels()} == task.labels()
        single = single_run(task).summary()
        for key, value in single.items():
            if key not in ("wall_s", *LABELS):
                assert row[key] == value, (task.labels(), key)
        assert row["wall_s"] > 0.0


def raises_on_us06(task: SweepTask) -> dict[str, Any]:
    """A worker that fails for one cycle (a bug in a worker, as a test sees it)."""
    if task.cycle_label == "us06":
        raise RuntimeError("the worker broke on us06")
    return run_task(task)


def dies(task: SweepTask) -> dict[str, Any]:
    """A worker whose process ends without a word (out of memory, killed)."""
    os._exit(3)


# -- the product and its checks ------------------------------------------------------------------
def test_parse_set_reads_numbers_lists_and_text() -> None:
    assert parse_set("strategy.k_p_gpj=1e-4,2e-4") == (K_P, [1e-4, 2e-4])
    assert parse_set("engine.alpha1_hf=[1, 2],[3, 4]") == ("engine.alpha1_hf", [[1, 2], [3, 4]])
    assert parse_set("name=a,b") == ("name", ["a", "b"])
    assert parse_set(f"{K_P}=") == (K_P, [])
    for bad in ("strategy.k_p_gpj", "=1", f"{K_P}=1,,2"):
        with pytest.raises(SweepError, match="--set"):
            parse_set(bad)


def test_the_product_in_order_with_each_vehicle_overridden() -> None:
    tasks = sweep_tasks(
        ["us06", "hwfet"], [VEHICLE], ["ecms-pi", "ecms"], [(K_P, [1e-4, 2e-4]), (K_I, [1e-7])]
    )
    assert len(tasks) == 2 * 1 * 2 * 2 * 1
    assert [t.index for t in tasks] == list(range(8))
    first, last = tasks[0].labels(), tasks[-1].labels()
    assert first == {"cycle": "us06", "vehicle_path": VEHICLE, "strategy": "ecms-pi"} | {
        K_P: 1e-4,
        K_I: 1e-7,
    }
    assert (last["cycle"], last["strategy"], last[K_P]) == ("hwfet", "ecms", 2e-4)
    assert tasks[1].vehicle.strategy.k_p_gpj == 2e-4
    assert tasks[1].vehicle.strategy.k_i_gpjs == 1e-7


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        ([("strategy.k_p_gpjx", [1e-4])], "has no key 'k_p_gpjx'"),
        ([("nosuchsection.x", [1])], "no section 'nosuchsection'"),
        ([(K_P, ["abc"])], "unable to parse string as a number"),
        ([(K_P, [-1.0])], "greater than or equal to 0"),
        ([(K_P, [])], "empty product: no values for --set strategy.k_p_gpj"),
        ([(K_P, [1e-4]), (K_P, [2e-4])], "a key given twice"),
    ],
)
def test_a_bad_set_is_refused_before_any_task(sets: Any, message: str) -> None:
    with pytest.raises(SweepError, match=message):
        sweep_tasks(["us06"], [VEHICLE], ["ecms-pi"], sets)


def test_missing_files_and_empty_lists_are_refused(tmp_path: Any) -> None:
    from hev_em.cycles import CycleError
    from hev_em.model.params import ConfigError

    with pytest.raises(CycleError):
        sweep_tasks([str(tmp_path / "none.csv")], [VEHICLE], ["ecms-pi"])
    with pytest.raises(ConfigError, match="none.yaml"):
        sweep_tasks(["us06"], [str(tmp_path / "none.yaml")], ["ecms-pi"])
    with pytest.raises(SweepError, match="empty product: no values for --cycle"):
        sweep_tasks([], [VEHICLE], ["ecms-pi"])
    with pytest.raises(SweepError, match="unknown strategy 'greedy'"):
        sweep_tasks(["us06"], [VEHICLE], ["greedy"])


# -- the local engine ----------------------------------------------------------------------------
def test_local_rows_equal_the_single_runs() -> None:
    tasks = sweep_tasks(["us06", "hwfet"], [VEHICLE], ["ecms-pi"], [(K_P, [1e-4, 3e-4])])
    rows = run_sweep(tasks, "local", workers=2, progress=False)
    assert_rows_equal_single_runs(tasks, rows)
    assert rows[0]["fuel_g"] != rows[1]["fuel_g"]  # the gain reached the controller


def test_local_a_worker_that_raises_is_its_rows_error() -> None:
    tasks = sweep_tasks(["hwfet", "us06"], [VEHICLE], ["ecms-pi", "baseline"])
    rows = run_sweep(tasks, "local", workers=2, progress=False, worker=raises_on_us06)
    assert [r["cycle"] for r in rows] == ["hwfet", "hwfet", "us06", "us06"]
    assert_rows_equal_single_runs(tasks[:2], rows[:2])
    for row in rows[2:]:
        assert row["error"] == "RuntimeError: the worker broke on us06"
        assert "fuel_g" not in row
        assert row["strategy"] in ("ecms-pi", "baseline")


def test_local_a_worker_that_dies_loses_no_row() -> None:
    tasks = sweep_tasks(["us06"], [VEHICLE], ["ecms-pi", "baseline", "ecms"])
    rows = run_sweep(tasks, "local", workers=2, progress=False, worker=dies)
    assert [r["strategy"] for r in rows] == ["ecms-pi", "baseline", "ecms"]
    assert all(r["error"].startswith("BrokenProcessPool") for r in rows)


def test_the_progress_bar_counts_every_task(capsys: pytest.CaptureFixture[str]) -> None:
    tasks = sweep_tasks(["us06"], [VEHICLE], ["baseline"])
    run_sweep(tasks, "local", workers=1, progress=True)
    err = capsys.readouterr().err
    assert "sweep: 100%" in err and "1/1" in err


def test_address_belongs_to_ray() -> None:
    tasks = sweep_tasks(["us06"], [VEHICLE], ["baseline"])
    with pytest.raises(SweepError, match="--address applies to --engine ray only"):
        run_sweep(tasks, "local", address="10.0.0.1:6379", progress=False)
