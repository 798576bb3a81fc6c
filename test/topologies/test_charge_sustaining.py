"""Every car on the bundled cycles: the baseline keeps the battery idle, the PI lambda (71)
sustains the charge."""

from __future__ import annotations

import numpy as np
import pytest
from topologies.cases import CS_BAND, CYCLES, Profile, car_model, car_run


def test_baseline_is_battery_idle_and_in_a_plausible_band(car: str, profile: Profile) -> None:
    s = car_run(car, "nedc", "baseline").summary()
    assert s["soe_end"] == car_model(car).vehicle.strategy.soe_ref
    assert s["time_per_mode_s"]["BL"] == 1180.0
    lo, hi = profile.baseline_l_per_100km  # engine always on, no recovery
    assert lo <= s["fuel_l_per_100km"] <= hi


@pytest.mark.parametrize("cycle", CYCLES)
def test_pi_lambda_is_charge_sustaining(car: str, profile: Profile, cycle: str) -> None:
    r = car_run(car, cycle, "ecms-pi")
    s = r.summary()
    soe_ref = car_model(car).vehicle.strategy.soe_ref
    assert abs(s["soe_end"] - soe_ref) <= CS_BAND, s["soe_end"]
    assert np.max(np.abs(r["soe"] - soe_ref)) <= profile.pi_wander  # it wanders, near SOE_ref
    assert s["fallback_steps"] == 0 and s["clamped_steps"] == 0
