"""The 2-D map (1), the e-line (2)-(4) and its convex fit, for config/s_hev.yaml."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from topologies.cases import car_run

from hev_em.model.convex import lower_hull
from hev_em.model.engine_map import ELine, EngineMap, convex_fit
from hev_em.model.params import EngineMapParams, load_vehicle
from hev_em.model.series_hybrid import SeriesHybrid, fit_report

VEHICLE = load_vehicle(Path(__file__).resolve().parents[2] / "config" / "s_hev.yaml")
MODEL = SeriesHybrid(VEHICLE)
MAP = MODEL.engine_map
ELINE = MODEL.eline
FIT = MODEL.fit

#: The e-line search is never worse than a 200 001-point speed sweep by more than this, g/s.
ELINE_TOL_GPS = 1e-9
#: Stated error of the convex fit against the e-line (docs/topologies.md), g/s and relative.
FIT_ABS_GPS = 5e-3
FIT_REL = 0.01


def test_bilinear_map_is_exact_at_nodes_and_linear_between() -> None:
    p = VEHICLE.engine_map
    assert p is not None
    w, t, f = np.array(p.speed_radps), np.array(p.torque_nm), np.array(p.fuel_gps)
    got = MAP.fuel_rate_gps(t[None, :], w[:, None])
    assert got.shape == f.shape
    np.testing.assert_allclose(got, f, rtol=0.0, atol=1e-15)
    # Midpoint of a cell is the mean of its corners; beyond the grid the edge value holds.
    mid = MAP.fuel_rate_gps(0.5 * (t[2] + t[3]), 0.5 * (w[4] + w[5]))
    assert mid == pytest.approx(f[4:6, 2:4].mean(), rel=1e-12)
    assert MAP.fuel_rate_gps(-5.0, w[0]) == pytest.approx(f[0, 0], rel=1e-15)
    assert MAP.torque_max_nm(w[3]) == pytest.approx(p.torque_max_nm[3])


def test_eline_meets_the_iso_power_curve_within_full_load() -> None:
    np.testing.assert_allclose(ELINE.tau_nm * ELINE.omega_radps, ELINE.p_m_w, rtol=1e-12)
    assert np.all(ELINE.tau_nm <= MAP.torque_max_nm(ELINE.omega_radps) * (1.0 + 1e-9))
    lo, hi = MAP.speed_range_radps
    assert np.all((ELINE.omega_radps >= lo) & (ELINE.omega_radps <= hi))
    # At P_m = 0 the engine idles: idle speed, zero torque, the map's idle fuel.
    assert ELINE.omega_radps[0] == lo and ELINE.fuel_gps[0] == pytest.approx(0.0880, abs=1e-9)
    assert np.all(np.diff(ELINE.fuel_gps) > 0.0)  # more power never costs less fuel


@settings(max_examples=60, deadline=None)
@given(frac=st.floats(0.0, 0.999))
def test_eline_is_the_least_fuel_on_its_iso_power_curve(frac: float) -> None:
    p_m = frac * ELINE.p_max_w
    sweep = np.linspace(*MAP.speed_range_radps, 200_001)
    best = float(np.min(MAP.iso_power_fuel_gps(p_m, sweep)))
    k = int(np.argmin(np.abs(ELINE.p_m_w - p_m)))
    # Compare at the e-line's own sample power, the point it claims to be optimal for.
    best_k = float(np.min(MAP.iso_power_fuel_gps(float(ELINE.p_m_w[k]), sweep)))
    assert ELINE.fuel_gps[k] <= best_k + ELINE_TOL_GPS
    # ... and it is a real point of the map (its refinement may beat the sweep, not the map).
    assert ELINE.fuel_gps[k] == MAP.fuel_rate_gps(ELINE.tau_nm[k], ELINE.omega_radps[k])
    assert np.isfinite(best)


def test_fit_is_convex_nondecreasing_and_starts_at_idle() -> None:
    s = FIT.slopes_gpj
    assert np.all(s > 0.0) and np.all(np.diff(s) >= 0.0)
    assert FIT.p_m_w[0] == 0.0 and FIT.fuel_gps[0] == ELINE.fuel_gps[0]
    assert FIT.p_max_w == ELINE.p_max_w
    # Breakpoints are e-line samples (hull vertices): the fit passes through them.
    np.testing.assert_allclose(FIT.fuel_gps, ELINE.fuel_at(FIT.p_m_w), rtol=0.0, atol=1e-12)
    # Slopes in the range of the paper's (33): 2.4 <= alpha * h_f up to the generator's limit.
    in_range = FIT.p_m_w[1:] <= MODEL.p_gm_max_w
    assert np.all(s[in_range] * VEHICLE.engine.h_f_jpg >= 2.4)


def test_fit_error_against_the_eline_is_as_stated() -> None:
    diff = FIT.fuel_rate_array_gps(ELINE.p_m_w) - ELINE.fuel_gps
    assert -diff.min() == pytest.approx(FIT.max_below_gps, abs=1e-15)
    assert diff.max() == pytest.approx(FIT.max_above_gps, abs=1e-15)
    assert FIT.max_below_gps <= FIT_ABS_GPS and FIT.max_above_gps <= FIT_ABS_GPS
    rep = fit_report(MODEL)
    assert rep["max_rel_in_generator_range"] <= FIT_REL
    # Thinning lifts the fit above the hull by no more than its tolerance (2e-3 g/s).
    hull = lower_hull(ELINE.p_m_w, ELINE.fuel_gps)
    hull_f = np.interp(ELINE.p_m_w, ELINE.p_m_w[hull], ELINE.fuel_gps[hull])
    lift = FIT.fuel_rate_array_gps(ELINE.p_m_w) - hull_f
    assert lift.min() >= -1e-12 and lift.max() <= 2e-3 + 1e-12
    # The hull itself is below the e-line everywhere (it is its convex minorant).
    assert np.all(hull_f <= ELINE.fuel_gps + 1e-12)


def test_lower_hull_and_thinning_on_a_known_curve() -> None:
    x = np.linspace(0.0, 4.0, 401)
    y = (x - 2.0) ** 2 + 0.05 * np.sin(8.0 * x)  # convex trend with a ripple
    hull = lower_hull(x, y)
    hx, hy = x[hull], y[hull]
    assert np.all(np.diff(np.diff(hy) / np.diff(hx)) >= -1e-12)  # convex
    assert np.all(np.interp(x, hx, hy) <= y + 1e-12)
    line = ELine(x, np.ones_like(x), x.copy(), y)
    for tol in (1e-1, 1e-2, 1e-3):
        fit = convex_fit(line, tol)
        lift = fit.fuel_rate_array_gps(x) - np.interp(x, hx, hy)
        assert lift.max() <= tol + 1e-12
    assert convex_fit(line, 1e-1).p_m_w.size < convex_fit(line, 1e-3).p_m_w.size


def test_map_below_the_grid_torque_holds_the_edge() -> None:
    """A map whose torque grid starts above 0: P_m below its low end burns as at that end."""
    p = EngineMapParams(
        speed_radps=[100.0, 300.0],
        torque_nm=[20.0, 100.0],
        fuel_gps=[[0.3, 1.0], [0.9, 3.0]],
        torque_max_nm=[100.0, 100.0],
    )
    m = EngineMap(p)
    e = m.eline(n_power=201, n_speed=101)
    assert e.fuel_gps[0] == pytest.approx(0.3)  # idle at the e-line's low end
    low = e.p_m_w < 20.0 * 100.0
    assert np.allclose(e.fuel_gps[low], 0.3)
    with pytest.raises(ValueError, match="idle speed"):
        EngineMap(p, idle_speed_radps=50.0)


@pytest.mark.parametrize("strategy", ["baseline", "ecms", "ecms-pi"])
def test_engine_runs_on_the_eline_fit_every_step_of_nedc(strategy: str) -> None:
    """No clutch; the engine at P_m >= 0 within the generator, burning the e-line fit."""
    r = car_run("s_hev", "nedc", strategy)
    scale = 1e-9 * 1e5  # W: 1e-9 of the largest powers involved
    assert np.all(r["p_slip_w"] == 0.0)
    on = r["engine_on"] == 1
    assert np.all(r["p_m_w"][on] >= -scale)
    assert np.all(r["p_m_w"][on] <= MODEL.p_gm_max_w + 1e-6)
    fit = np.array([MODEL.fuel_rate_gps(float(p)) for p in r["p_m_w"][on]])
    np.testing.assert_allclose(r["fuel_rate_gps"][on], fit, rtol=1e-12)
