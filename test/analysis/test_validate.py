"""hev-em validate: rows per drive x vehicle, a summary, a bad file in its row."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hev_em.analysis.validate import (
    DEFAULT_STRATEGY,
    collect_drives,
    default_vehicle_paths,
    markdown,
    run_validation,
    validate_one,
)
from hev_em.cli import main

P_HEV = str(default_vehicle_paths()[0])
EXTREME = Path(__file__).resolve().parents[2] / "validation" / "drives" / "extreme"


def _write_drive(path: Path, duration_s: int, v_max_mps: float, seed: int) -> Path:
    """Micro-trips: accelerate, cruise, brake, stand; a seeded, short, valid drive."""
    rng = np.random.default_rng(seed)
    speeds: list[float] = []
    while len(speeds) < duration_s:
        v = float(rng.uniform(0.4, 1.0) * v_max_mps)
        n_acc, n_cru = int(v / 1.2) + 1, int(rng.integers(10, 40))
        speeds += list(np.linspace(0.0, v, n_acc)) + [v] * n_cru
        speeds += list(np.linspace(v, 0.0, n_acc)) + [0.0] * int(rng.integers(3, 15))
    speeds = speeds[:duration_s] + [0.0]
    lines = ["time_s,speed_mps"] + [f"{k},{s:.3f}" for k, s in enumerate(speeds)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def corpus(tmp_path: Path) -> Path:
    d = tmp_path / "drives"
    (d / "sub").mkdir(parents=True)
    _write_drive(d / "b_long.csv", 660, 18.0, 1)
    _write_drive(d / "sub" / "a_short.csv", 200, 14.0, 2)
    (d / "c_bad.csv").write_text("this,is\nnot,a cycle\n")
    return d


def test_collect_is_recursive_and_sorted(corpus: Path) -> None:
    names = [p.name for p in collect_drives([corpus])]
    assert names == ["b_long.csv", "c_bad.csv", "a_short.csv"]


def test_rows_summary_and_a_bad_file(corpus: Path) -> None:
    val = run_validation(
        collect_drives([corpus]), [Path(P_HEV)], roots=[corpus], dp_soe_res=2e-3, jobs=1
    )
    rows = {r["drive"]: r for r in val.rows}
    assert set(rows) == {"b_long.csv", "c_bad.csv", "sub/a_short.csv"}
    assert rows["c_bad.csv"]["error"] and "Cycle" in rows["c_bad.csv"]["error"]
    good = rows["b_long.csv"]
    assert good["error"] is None and good["duration_s"] == pytest.approx(660.0)
    assert good["em_soe_err"] == pytest.approx(abs(good["em_soe_end"] - good["soe_ref"]))
    lam = good["em_lambda_mean_gpj"]
    assert good["dp_fuel_corrected_g"] > 0.0 and lam > 0.0
    expected_gap = 100.0 * (good["em_fuel_corrected_g"] / good["dp_fuel_corrected_g"] - 1.0)
    assert good["gap_pct"] == pytest.approx(expected_gap)
    assert good["dp_at_ref"] and good["shortfall_steps"] == 0
    (summ,) = val.summary.values()
    assert summ["drives"] == 3 and summ["errors"] == 1 and summ["dp_answered"] == 2
    assert summ["judged"] == 1  # the 200-s drive is too short to judge
    assert summ["worst_soe_err"] == good["em_soe_err"]
    md = markdown(val)
    assert "c_bad.csv" in md and "| b_long.csv | p_hev_midsize |" in md


def test_cli_writes_json_markdown_and_figure(
    corpus: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    drive = str(corpus / "sub" / "a_short.csv")
    args = ["validate", drive, str(corpus / "c_bad.csv"), "--vehicle", P_HEV]
    assert main([*args, "--json", "--out", str(out), "--jobs", "2", "--dp-resolution", "2e-3"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert [r["error"] is None for r in obj["rows"]] == [True, False]
    assert (out / "validate.png").stat().st_size > 0
    assert json.loads((out / "result.json").read_text())["summary"] == obj["summary"]
    assert "| vehicle |" in (out / "validate.md").read_text()


@pytest.mark.parametrize(
    "argv",
    [
        ["validate", "/nonexistent/dir"],
        ["validate", ".", "--jobs", "0"],
        ["validate"],
        ["validate", ".", "--strategy", "no-such-law"],
        ["validate", ".", "--strategy", "baseline"],
    ],
)
def test_cli_bad_arguments_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_strategy_is_selectable_and_named_in_rows_and_markdown(corpus: Path) -> None:
    """--strategy: the paper's PI (71) and the default adaptation give their own rows."""
    drive = [corpus / "b_long.csv"]
    runs = {
        name: run_validation(drive, [Path(P_HEV)], dp_soe_res=2e-3, jobs=1, strategy=name)
        for name in ("ecms-pi", DEFAULT_STRATEGY)
    }
    for name, val in runs.items():
        (row,) = val.rows
        assert row["strategy"] == name and val.to_json()["strategy"] == name
        assert f"(EM: {name};" in markdown(val)
    assert DEFAULT_STRATEGY != "ecms-pi"
    a, b = (runs[n].rows[0] for n in ("ecms-pi", DEFAULT_STRATEGY))
    assert a["em_lambda_mean_gpj"] != b["em_lambda_mean_gpj"]
    assert a["dp_fuel_g"] == b["dp_fuel_g"]  # DP does not depend on the strategy


def test_cli_only_bad_files_exit_1(corpus: Path) -> None:
    assert main(["validate", str(corpus / "c_bad.csv"), "--vehicle", P_HEV, "--json"]) == 1


@pytest.mark.parametrize("drive", ["speed_300kmh.csv", "launch_8mps2.csv", "grade_40pct.csv"])
def test_extreme_drives_get_pi_and_dp_answers(drive: str) -> None:
    """No car follows these: every vehicle still gets PI and DP, the shortfall reported."""
    for vehicle in default_vehicle_paths():
        row = validate_one(str(EXTREME / drive), str(vehicle), 2e-3)
        assert row["error"] is None, row["error"]
        assert row["dp_fuel_g"] > 0.0 and row["em_fuel_g"] > 0.0
        if drive != "grade_40pct.csv":  # the grade is slow enough for two of the cars
            assert row["shortfall_steps"] > 0 and row["dp_shortfall_steps"] > 0
            assert row["shortfall_energy_j"] > 0.0
