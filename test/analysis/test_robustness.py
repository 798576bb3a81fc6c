"""The robustness study: its rows are issue 16's perturbations, its cells compare the
nominal controller on the perturbed car with the controller that knows it and with DP."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from hev_em.analysis.robustness import Study, combine, markdown, perturbations
from hev_em.cli import main
from hev_em.model.params import load_vehicle

CONFIG = Path(__file__).resolve().parents[2] / "config"


@pytest.mark.parametrize(
    ("file", "n_eta"), [("p_hev_midsize.yaml", 3), ("s_hev.yaml", 5), ("sp_hev.yaml", 5)]
)
def test_rows_are_the_issues_perturbations(file: str, n_eta: int) -> None:
    v = load_vehicle(CONFIG / file)
    rows = perturbations(v)
    labels = [p.label for p in rows]
    assert labels[:2] == ["mass -15 %", "mass +20 %"]
    assert sum("-5 points" in x for x in labels) == n_eta  # every efficiency of the car
    for label in ("battery capacity -20 %", "P_L +200 W", "P_L -200 W", "SOE bias +0.02"):
        assert label in labels
    assert {"fuel-map slopes +5 %", "fuel-map slopes -5 %", "SOE noise sigma 0.005"} <= set(labels)
    combo = combine("all", rows)
    assert combo.sensor.sigma == 0.005 and combo.sensor.bias == 0.0  # +0.02 and -0.02
    assert combo.overrides["chassis.mass_kg"] == pytest.approx(1.2 * v.chassis.mass_kg)


def _short_cycle(tmp_path: Path) -> Path:
    speeds = (
        [0.0] * 3
        + [2.0 * k for k in range(1, 8)]
        + [14.0] * 40
        + [14.0 - 2.0 * k for k in range(1, 8)]
        + [0.0] * 5
    )
    path = tmp_path / "short.csv"
    rows = "\n".join(f"{t}.0,{v!r}" for t, v in enumerate(speeds))
    path.write_text("time_s,speed_mps\n" + rows + "\n", encoding="utf-8")
    return path


def test_a_cell_compares_with_the_known_car_and_dp(tmp_path: Path) -> None:
    v = load_vehicle(CONFIG / "p_hev_midsize.yaml")
    study = Study(v, [str(_short_cycle(tmp_path))])
    heavy = next(p for p in perturbations(v) if p.label == "mass +20 %")
    (cell,) = study.cells(heavy)
    assert cell.fuel_g > 0.0 and cell.known_corrected_g > 0.0
    assert cell.gap_known == pytest.approx(cell.corrected_g / cell.known_corrected_g - 1.0)
    assert cell.dp_fuel_g is not None and math.isfinite(cell.gap_dp)
    nominal = next(p for p in perturbations(v) if p.label == "SOE noise sigma 0.005")
    (noisy,) = study.cells(nominal)
    text = markdown(v.name, [(heavy, [cell]), (nominal, [noisy])])
    assert "| mass +20 % |" in text and "| SOE noise sigma 0.005 |" in text


def test_cli_prints_every_row(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cycle = _short_cycle(tmp_path)
    assert (
        main(
            ["robustness", "--cycle", str(cycle), "--no-dp", "--json", "--out", str(tmp_path / "o")]
        )
        == 0
    )
    obj = json.loads(capsys.readouterr().out)
    assert [r["perturbation"] for r in obj["rows"]][-1] == "worst combination"
    assert len(obj["rows"]) == len(perturbations(load_vehicle(CONFIG / "p_hev_midsize.yaml"))) + 1
    assert (tmp_path / "o" / "robustness.md").is_file()
    assert main(["robustness", "--vehicle", str(tmp_path / "missing.yaml")]) == 2
