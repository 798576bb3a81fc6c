"""The hev-em command: JSON output, files written, user mistakes without tracebacks."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hev_em.cli import main
from hev_em.share import default_vehicle_path


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hev_em", *args], capture_output=True, text=True, timeout=300
    )


def test_cycles_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["cycles", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    names = [c["name"] for c in obj["cycles"]]
    assert names == ["nedc", "wltc3b", "udds", "ftp75", "hwfet", "us06"]


def test_simulate_writes_result_and_timeseries(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(
            [
                "simulate",
                "--cycle",
                "nedc",
                "--strategy",
                "baseline",
                "--json",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    obj = json.loads(capsys.readouterr().out)
    for key in (
        "fuel_g",
        "fuel_l_per_100km",
        "distance_m",
        "duration_s",
        "soe_start",
        "soe_end",
        "time_per_mode_s",
    ):
        assert key in obj
    assert obj == json.loads((tmp_path / "result.json").read_text()) | {"wall_s": obj["wall_s"]}
    with (tmp_path / "timeseries.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1180
    for col in (
        "t_s",
        "v_mps",
        "p_d_w",
        "p_em_w",
        "p_m_w",
        "p_b_w",
        "p_s_w",
        "soe",
        "engine_on",
        "mode",
        "fuel_rate_gps",
        "lambda_gpj",
    ):
        assert col in rows[0]
    assert float(rows[-1]["fuel_total_g"]) == pytest.approx(obj["fuel_g"])
    assert (tmp_path / "run.png").stat().st_size > 0


def test_simulate_with_modes_and_lambda(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["simulate", "--strategy", "ecms", "--lambda", "7.7e-5", "--modes", "MO,C", "--json"])
        == 0
    )
    obj = json.loads(capsys.readouterr().out)
    assert obj["time_per_mode_s"]["R"] == 0.0 and obj["modes"] == "C,MO"


def test_user_cycle_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "mine.csv"
    f.write_text("time_s,speed_mps\n0,0\n1,2\n2,4\n3,4\n4,2\n5,0\n")
    assert main(["simulate", "--cycle", str(f), "--strategy", "ecms-pi", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["duration_s"] == 5.0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "--cycle", "nowhere"], "neither a bundled cycle"),
        (["simulate", "--vehicle", "/nonexistent.yaml"], "cannot read vehicle file"),
        (["simulate", "--modes", "XY"], "unknown mode"),
        (["simulate", "--lambda", "-1"], "must be a finite number"),
        (["simulate", "--strategy", "baseline", "--lambda", "1e-5"], "applies to --strategy"),
        (["simulate", "--soe0", "0.99"], "outside the SOE window"),
    ],
)
def test_user_mistakes_are_one_line(args: list[str], message: str) -> None:
    p = run_cli(*args)
    assert p.returncode == 2
    assert message in p.stderr
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize("key", ["start_fuel_g", "min_on_s", "min_off_s"])
def test_bad_engine_start_key_is_refused_at_load(tmp_path: Path, key: str) -> None:
    """A negative start fuel or minimum time: exit 2, the key named, nothing run."""
    text = default_vehicle_path().read_text(encoding="utf-8")
    bad = tmp_path / "bad.yaml"
    bad.write_text(re.sub(rf"^(\s*{key}:).*$", r"\1 -1.0", text, flags=re.M), encoding="utf-8")
    p = run_cli("simulate", "--vehicle", str(bad), "--cycle", "nedc")
    assert p.returncode == 2 and f"engine.{key}" in p.stderr and "Traceback" not in p.stderr


def test_bad_csv_names_the_line(tmp_path: Path) -> None:
    f = tmp_path / "bad.csv"
    f.write_text("time_s,speed_mps\n0,0\n1,-3\n")
    p = run_cli("simulate", "--cycle", str(f))
    assert p.returncode == 2 and ":3" in p.stderr and "Traceback" not in p.stderr


def test_fuelmap_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fuelmap", "--out", str(tmp_path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert all(2.4 <= ln["alpha1_hf"] <= 4.0 for ln in obj["lines"])
    assert (tmp_path / "fuel_map.png").stat().st_size > 10_000
