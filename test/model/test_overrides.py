"""with_overrides: a changed copy of a vehicle, validated as a file is; the original stays."""

from __future__ import annotations

from typing import Any

import pytest

from hev_em.model.overrides import get_value, with_overrides
from hev_em.model.params import ConfigError


def test_overrides_change_a_copy(vehicle: Any) -> None:
    heavy = with_overrides(vehicle, {"chassis.mass_kg": 1700.0, "p_aux_w": 500.0}, "heavy")
    assert heavy.chassis.mass_kg == 1700.0 and heavy.p_aux_w == 500.0 and heavy.name == "heavy"
    assert vehicle.chassis.mass_kg == 1450.0 and vehicle.name == "p_hev_midsize"
    assert heavy.battery == vehicle.battery
    assert get_value(heavy, "chassis.mass_kg") == 1700.0


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        ({"chassis.mas_kg": 1.0}, "chassis.mas_kg"),
        ({"chassy.mass_kg": 1.0}, "chassy"),
        ({"battery.eta_bat": 1.5}, "battery.eta_bat"),
        ({"generator.eta_mm": 0.9}, "generator"),  # a P-HEV has no generator section
    ],
)
def test_a_bad_override_is_named(vehicle: Any, overrides: dict[str, Any], named: str) -> None:
    with pytest.raises(ConfigError, match=named.replace(".", r"\.")):
        with_overrides(vehicle, overrides)
