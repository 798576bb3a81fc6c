"""Vehicle files: the default loads, bad keys are named."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from hev_em.model.params import ConfigError, load_vehicle, vehicle_from_dict
from hev_em.share import default_vehicle_path


def _data() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(default_vehicle_path().read_text())
    return data


def test_default_vehicle_matches_the_paper() -> None:
    v = load_vehicle(default_vehicle_path())
    assert v.motor_generator.eta_mm == v.motor_generator.eta_gm == 0.8
    assert v.battery.e_cap_j == 2.0e6 and v.battery.eta_bat == 0.85
    assert v.battery.soe0 == 0.75 and v.chassis.r_b == 0.6


@pytest.mark.parametrize(
    ("mutate", "key"),
    [
        (lambda d: d["battery"].pop("e_cap_j"), "battery.e_cap_j"),
        (lambda d: d["chassis"].__setitem__("mass_kg", "heavy"), "chassis.mass_kg"),
        (lambda d: d["chassis"].__setitem__("c_r", -0.1), "chassis.c_r"),
        (lambda d: d["engine"].__setitem__("alpha1_hf", [5.0] * 12), "alpha1_hf"),
        (lambda d: d["battery"].__setitem__("soe0", 0.95), "soe0"),
        (lambda d: d["engine"].__setitem__("f1_gps", [0.1] * 3), "f1_gps"),
        (lambda d: d.__setitem__("colour", "red"), "colour"),
        (lambda d: d["strategy"].__setitem__("k_p_gpj", float("nan")), "strategy.k_p_gpj"),
        *(
            (lambda d, k=k, x=x: d["engine"].__setitem__(k, x), f"engine.{k}")
            for k in ("start_fuel_g", "min_on_s", "min_off_s")
            for x in (-1.0, float("nan"), float("inf"))
        ),
    ],
)
def test_bad_key_is_named(mutate: Any, key: str) -> None:
    d = _data()
    mutate(d)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        vehicle_from_dict(d, "test.yaml")


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_vehicle(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_vehicle(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_vehicle(bad)
