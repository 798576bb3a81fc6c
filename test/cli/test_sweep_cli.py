"""``hev-em sweep`` (local engine) and wall_s: a row is ``hev-em simulate --json`` of its run,
--out writes sweep.json and sweep.csv whole, and each bad input is one line and exit 2
before any task starts."""

from __future__ import annotations

import csv
import json
import sys
import time
from pathlib import Path

import pytest

from hev_em.cli import main

K_P = "strategy.k_p_gpj"


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_a_row_is_simulate_json_of_its_run(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--cycle", "us06", "--strategy", "ecms-pi"]
    rows = _json(capsys, ["sweep", *argv, "--strategy", "baseline", "--json"])["rows"]
    single = _json(capsys, ["simulate", *argv, "--json"])
    assert [r["strategy"] for r in rows] == ["ecms-pi", "baseline"]
    row = rows[0]
    assert row.pop("vehicle_path").endswith("config/p_hev_midsize.yaml")
    assert row.pop("error") is None
    assert row.pop("wall_s") > 0 and single.pop("wall_s") > 0
    assert row == single  # every field, bit for bit through JSON; same order of keys too
    assert list(row) == list(single)


def test_out_writes_rows_as_json_and_csv(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["sweep", "--cycle", "us06", "--set", f"{K_P}=1e-4,2e-4", "--out", str(tmp_path)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "| us06 | p_hev_midsize.yaml | ecms-pi | 0.0001 |" in text and "2 runs, 0 failed" in text
    rows = json.loads((tmp_path / "sweep.json").read_text())["rows"]
    with (tmp_path / "sweep.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert [r[K_P] for r in rows] == [1e-4, 2e-4]
    assert [float(r[K_P]) for r in table] == [1e-4, 2e-4]
    assert [float(r["fuel_g"]) for r in table] == [r["fuel_g"] for r in rows]  # repr: exact
    assert table[0]["time_per_mode_s.BL"] == repr(rows[0]["time_per_mode_s"]["BL"])
    assert table[0]["error"] == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv", "sweep.json"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "strategy.k_p_gpjx=1e-4"], "has no key 'k_p_gpjx'"),
        (["--set", f"{K_P}=abc"], "--set strategy.k_p_gpj=abc: "),
        (["--set", f"{K_P}=-1e-4"], "greater than or equal to 0"),
        (["--set", f"{K_P}="], "empty product"),
        (["--set", f"{K_P}"], "expected key=value"),
        (["--cycle", "nosuchcycle"], "nosuchcycle: neither a bundled cycle"),
        (["--vehicle", "/nonexistent/car.yaml"], "/nonexistent/car.yaml: cannot read"),
        (["--address", "127.0.0.1:1"], "--address applies to --engine ray only"),
        (["--engine", "ray", "--address", "127.0.0.1:1"], "127.0.0.1:1: no Ray head there"),
        (["--engine", "ray", "--address", "nohost"], "expected host:port"),
        (["--engine", "ray", "--workers", "2"], "--workers applies to --engine local only"),
    ],
)
def test_bad_input_is_one_line_and_exit_2_before_any_task(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["sweep", "--cycle", "us06", *args, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.splitlines()  # one line, and no progress bar: nothing ran
    assert line.startswith("hev-em: error: ") and message in line, line
    assert not out.exists() or not any(out.iterdir())


def test_wall_s_is_the_run_itself(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["simulate", "--cycle", "us06", "--json"],
        ["dp", "--cycle", "us06", "--resolution", "1e-3", "--json"],
    ):
        t0 = time.perf_counter()
        obj = _json(capsys, argv)
        elapsed = time.perf_counter() - t0  # loading, building, the run, JSON
        assert 0.0 < obj["wall_s"] < elapsed, argv


def test_ray_engine_without_ray_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    assert main(["sweep", "--cycle", "us06", "--engine", "ray"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "--engine ray needs Ray: pip install -r requirements/ray.txt" in line
