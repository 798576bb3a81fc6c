"""The S-HEV over whole cycles: its engine on the e-line fit at every step.

Balances, energy books, charge sustaining and the DP benchmark on every car: test/topologies.
"""

from __future__ import annotations

import numpy as np
import pytest
from topologies.cases import car_model, car_run

from hev_em.model.series_hybrid import SeriesHybrid


@pytest.fixture(scope="module")
def s_model() -> SeriesHybrid:
    m = car_model("s_hev")
    assert isinstance(m, SeriesHybrid)
    return m


@pytest.mark.parametrize("strategy", ["baseline", "ecms", "ecms-pi"])
def test_engine_runs_on_the_eline_fit_every_step(strategy: str, s_model: SeriesHybrid) -> None:
    """No clutch; the engine at P_m >= 0 within the generator, burning the e-line fit."""
    r = car_run("s_hev", "nedc", strategy)
    scale = 1e-9 * 1e5  # W: 1e-9 of the largest powers involved
    assert np.all(r["p_slip_w"] == 0.0)
    on = r["engine_on"] == 1
    assert np.all(r["p_m_w"][on] >= -scale)
    assert np.all(r["p_m_w"][on] <= s_model.p_gm_max_w + 1e-6)
    fit = np.array([s_model.fuel_rate_gps(float(p)) for p in r["p_m_w"][on]])
    np.testing.assert_allclose(r["fuel_rate_gps"][on], fit, rtol=1e-12)
