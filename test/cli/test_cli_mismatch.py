"""simulate with a controller model that is not the car, and a noisy, biased SOE reading."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from hev_em.cli import main

CONFIG = Path(__file__).resolve().parents[2] / "config"
NOISY = ("--soe-noise", "0.005", "--soe-noise-seed", "3", "--soe-bias", "0.01")


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    assert main(["simulate", "--json", *argv]) == 0
    return dict(json.loads(capsys.readouterr().out))


def test_result_says_which_vehicle_is_which(capsys: pytest.CaptureFixture[str]) -> None:
    same = _json(capsys)
    assert same["controller_vehicle"]["same_as_car"] is True
    assert same["car_vehicle"]["sha256"] == same["controller_vehicle"]["sha256"]
    assert same["soe_sensor"] == {"bias": 0.0, "sigma": 0.0, "seed": 0}
    assert same["clamp_moved_energy_j"] == 0.0
    other = _json(capsys, "--controller-vehicle", str(CONFIG / "p_hev_midsize.yaml"))
    assert other["fuel_g"] == same["fuel_g"]  # the same file: the same run


def test_a_seeded_noisy_reading_repeats(capsys: pytest.CaptureFixture[str]) -> None:
    exact = _json(capsys)
    noisy, again = _json(capsys, *NOISY), _json(capsys, *NOISY)
    assert noisy["soe_sensor"] == {"bias": 0.01, "sigma": 0.005, "seed": 3}
    assert noisy["fuel_g"] != exact["fuel_g"]
    assert (noisy["fuel_g"], noisy["soe_end"]) == (again["fuel_g"], again["soe_end"])


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--controller-vehicle", str(CONFIG / "s_hev.yaml")], "--controller-vehicle"),
        (["--soe-bias", "0.5"], "--soe-bias"),
        (["--soe-noise", "-1"], "--soe-noise"),
    ],
)
def test_bad_mismatch_options_are_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], named: str
) -> None:
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hev-em: error:") and named in err[0]


def test_a_non_number_is_refused_by_the_parser(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--soe-noise", "nan"])
    assert exc.value.code == 2 and "--soe-noise" in capsys.readouterr().err
