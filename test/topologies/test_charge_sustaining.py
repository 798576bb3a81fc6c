"""Every car on the bundled cycles: the baseline keeps the battery idle, the PI lambda (71)
sustains the charge."""

from __future__ import annotations

import numpy as np
import pytest
from topologies.cases import CS_BAND, CYCLES, Profile, car_demand, car_model, car_run


def test_baseline_is_battery_idle_and_in_a_plausible_band(car: str, profile: Profile) -> None:
    r = car_run(car, "nedc", "baseline")
    s = r.summary()
    soe_ref = car_model(car).vehicle.strategy.soe_ref
    if profile.baseline_idle:
        assert s["soe_end"] == soe_ref
        assert s["time_per_mode_s"]["BL"] == 1180.0
    else:  # P2 at rest (P5): the MG stands, the battery feeds P_L, elsewhere it is idle
        at_rest = car_demand(car, "nedc").gear == 0
        assert np.all(r["p_em_w"][at_rest] == 0.0) and np.all(r["p_s_w"][at_rest] < 0.0)
        assert np.all(r["p_s_w"][~at_rest] == 0.0) and s["soe_end"] < soe_ref
    lo, hi = profile.baseline_l_per_100km  # engine always on, no recovery
    assert lo <= s["fuel_l_per_100km"] <= hi


@pytest.mark.parametrize("cycle", CYCLES)
def test_pi_lambda_is_charge_sustaining(car: str, profile: Profile, cycle: str) -> None:
    r = car_run(car, cycle, "ecms-pi")
    s = r.summary()
    soe_ref = car_model(car).vehicle.strategy.soe_ref
    assert abs(s["soe_end"] - soe_ref) <= profile.cs_band, s["soe_end"]
    assert np.max(np.abs(r["soe"] - soe_ref)) <= profile.pi_wander  # it wanders, near SOE_ref
    assert s["fallback_steps"] == 0 and s["clamped_steps"] == 0


#: ecms-api's end-SOE band per car on the two in-sample cycles below, as tuned
#: (bench/results/tune_lambda_round4.md): the P-HEV, S-HEV and S/P-HEV hold CS_BAND on both
#: (the P-HEV's NEDC at 0.006 with the band term (A8), 0.028 without it). The cars beyond
#: the idealisations share the paper car's setting, not tuned for them: p2_hev ends 0.005
#: off on both; p1_losses (engine drag while off) 0.044 low on NEDC, where (A8) costs it
#: 0.023 (0.021 without), a measured limit stated in docs/lambda_adaptation.md.
API_BAND = {
    "p_hev": CS_BAND,
    "s_hev": CS_BAND,
    "sp_hev": CS_BAND,
    "p1_losses": 0.05,
    "p2_hev": CS_BAND,
}


@pytest.mark.parametrize("cycle", ["nedc", "udds"])
def test_adaptive_pi_lambda_is_charge_sustaining(car: str, cycle: str) -> None:
    """ecms-api (docs/lambda_adaptation.md): near SOE_ref at the end, inside the window."""
    r = car_run(car, cycle, "ecms-api")
    model = car_model(car)
    assert abs(r["soe"][-1] - model.vehicle.strategy.soe_ref) <= API_BAND[car]
    assert model.battery.soe_min <= r["soe"].min() and r["soe"].max() <= model.battery.soe_max
    assert r.summary()["fallback_steps"] == 0
