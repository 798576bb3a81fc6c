"""hev-em dp and simulate on a drive beyond the vehicle: an answer, the shortfall, exit 0."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hev_em.cli import main
from hev_em.share import default_vehicle_path

S_HEV = str(default_vehicle_path().parent / "s_hev.yaml")


@pytest.fixture
def flat_out(tmp_path: Path) -> Path:
    """250 km/h for a minute and a half: beyond the S-HEV's traction motor and battery."""
    t = np.arange(121)
    v = np.minimum(3.0 * t, 70.0)
    v[-10:] = np.linspace(70.0, 0.0, 10)
    path = tmp_path / "flat_out.csv"
    path.write_text(
        "time_s,speed_mps\n" + "".join(f"{a},{b:.3f}\n" for a, b in zip(t, v, strict=True))
    )
    return path


def test_dp_answers_with_violations_and_one_warning_line(
    flat_out: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["dp", "--cycle", str(flat_out), "--vehicle", S_HEV, "--resolution", "2e-3"]
    assert main([*argv, "--json"]) == 0
    cap = capsys.readouterr()
    obj = json.loads(cap.out)
    assert {v["constraint"] for v in obj["violations"]} == {"soe_window", "end"}
    assert obj["shortfall_steps"] > 0 and obj["shortfall_energy_j"] > 0.0
    warn = [ln for ln in cap.err.splitlines() if ln.startswith("hev-em: warning: DP")]
    assert len(warn) == 1 and "step" in warn[0]


def test_simulate_json_reports_the_shortfall(
    flat_out: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", "--cycle", str(flat_out), "--vehicle", S_HEV, "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["shortfall_steps"] > 0
    assert 0.0 < obj["shortfall_max_speed_mps"] <= 70.0
    assert obj["shortfall_max_power_w"] > 1e4
