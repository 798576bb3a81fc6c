"""The Cycle type: its checks, its derived figures, and the bundled cycles' headline data."""

from __future__ import annotations

import re

import numpy as np
import pytest

from hev_em.cycles import Cycle, CycleError, bundled_cycle_names, load_cycle

#: The published figures (hev_em/cycles/data/SOURCES.md): duration s, distance km, top km/h or None.
PUBLISHED_FIGURES: dict[str, tuple[float, float, float | None]] = {
    "nedc": (1180.0, 11.01, 120.0),
    "wltc3b": (1800.0, 23.27, 131.3),
    "udds": (1369.0, 11.99, None),
    "ftp75": (1874.0, 17.77, None),
    "hwfet": (765.0, 16.51, None),
    "us06": (600.0, 12.89, None),
}


def _cycle(speeds: list[float], **kwargs: object) -> Cycle:
    """A cycle on the 1 s grid; keyword arguments override any field."""
    n = len(speeds)
    fields: dict[str, object] = {
        "name": "t",
        "time_s": np.arange(n, dtype=np.float64),
        "speed_mps": np.array(speeds),
        "grade": np.zeros(n),
    }
    fields.update(kwargs)
    return Cycle(**fields)  # type: ignore[arg-type]


def test_bundled_names_are_the_cli_convention() -> None:
    assert bundled_cycle_names() == ("nedc", "wltc3b", "udds", "ftp75", "hwfet", "us06")


@pytest.mark.parametrize("name", sorted(PUBLISHED_FIGURES))
def test_bundled_cycle_matches_design(name: str) -> None:
    duration_s, distance_km, top_kmh = PUBLISHED_FIGURES[name]
    cycle = load_cycle(name)
    assert cycle.name == name
    assert cycle.duration_s == duration_s
    assert cycle.n_steps == int(duration_s)
    assert cycle.time_s.size == int(duration_s) + 1
    tolerance = 0.01 if name == "nedc" else 0.005
    assert cycle.distance_m / 1000.0 == pytest.approx(distance_km, rel=tolerance)
    if top_kmh is not None:
        assert cycle.max_speed_mps * 3.6 == pytest.approx(top_kmh, abs=0.05)
    assert cycle.speed_mps[0] == 0.0 and cycle.speed_mps[-1] == 0.0
    assert np.all(cycle.grade == 0.0)
    assert (cycle.gear is not None) == (name == "nedc")


def test_bundled_names_case_insensitive() -> None:
    assert load_cycle("NEDC") == load_cycle("nedc")
    assert load_cycle(" Udds ") == load_cycle("udds")


def test_ftp75_is_udds_plus_hot_start() -> None:
    udds, ftp = load_cycle("udds"), load_cycle("ftp75")
    np.testing.assert_array_equal(ftp.speed_mps[: udds.time_s.size], udds.speed_mps)
    np.testing.assert_array_equal(ftp.speed_mps[1369:], udds.speed_mps[:506])
    hot_m = float(np.sum(udds.mean_speed_mps()[:505]))
    assert ftp.distance_m == pytest.approx(udds.distance_m + hot_m)


def test_derived_figures() -> None:
    c = _cycle([0.0, 2.0, 4.0, 4.0, 0.0])
    assert c.dt_s == 1.0
    assert c.n_steps == 4
    assert c.duration_s == 4.0
    assert c.max_speed_mps == 4.0
    np.testing.assert_array_equal(c.accel_mps2(), [2.0, 2.0, 0.0, -4.0])
    np.testing.assert_array_equal(c.mean_speed_mps(), [1.0, 3.0, 4.0, 2.0])
    assert c.distance_m == pytest.approx(10.0)
    assert c.summary() == {
        "name": "t",
        "duration_s": 4.0,
        "distance_m": 10.0,
        "max_speed_kmh": pytest.approx(14.4),
        "has_gear": False,
        "n_steps": 4,
    }


def test_arrays_are_coerced_and_read_only() -> None:
    c = _cycle([0.0, 1.0], gear=[0, 1])
    assert c.time_s.dtype == np.float64 and c.gear is not None and c.gear.dtype == np.int64
    with pytest.raises(ValueError):
        c.speed_mps[0] = 3.0
    with pytest.raises(AttributeError):
        c.name = "other"  # type: ignore[misc]


def test_input_arrays_are_copied() -> None:
    speed = np.array([0.0, 1.0])
    c = _cycle([0.0, 1.0], speed_mps=speed)
    speed[1] = 5.0
    assert c.speed_mps[1] == 1.0


def test_equality_by_value() -> None:
    a = _cycle([0.0, 1.0, 0.0])
    assert a == _cycle([0.0, 1.0, 0.0])
    assert a != _cycle([0.0, 1.5, 0.0])
    assert a != _cycle([0.0, 1.0, 0.0], name="u")
    assert a != _cycle([0.0, 1.0, 0.0], gear=[1, 1, 0])
    assert _cycle([0.0, 1.0, 0.0], gear=[1, 1, 0]) != _cycle([0.0, 1.0, 0.0], gear=[1, 2, 0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_mps": np.array([0.0])}, "speed_mps has 1 samples"),
        ({"grade": np.zeros(2)}, "grade has 2 samples"),
        ({"gear": np.zeros(4, dtype=np.int64)}, "gear has 4 samples"),
        ({"speed_mps": np.array([0.0, np.nan, 0.0])}, "speed_mps is NaN or inf at sample 1"),
        ({"grade": np.array([0.0, 0.0, np.inf])}, "grade is NaN or inf at sample 2"),
        ({"speed_mps": np.array([0.0, -1.0, 0.0])}, "negative speed -1.0 m/s at sample 1"),
        ({"time_s": np.array([1.0, 2.0, 3.0])}, "must start at 0"),
        ({"time_s": np.array([0.0, 1.0, 1.0])}, "not strictly increasing at sample 2"),
        ({"time_s": np.array([0.0, 0.5, 1.0])}, "uniform 1.0 s grid"),
        ({"gear": np.array([0, -1, 0])}, "negative gear"),
        ({"gear": np.array([0.0, 1.5, 0.0])}, "non-integer"),
        ({"time_s": np.zeros((3, 1))}, "1-D"),
    ],
)
def test_invalid_arrays_raise(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(CycleError, match=re.escape(message)):
        _cycle([0.0, 1.0, 0.0], **kwargs)


def test_too_short() -> None:
    with pytest.raises(CycleError, match="at least 2 samples"):
        _cycle([0.0])


def test_cycle_error_is_a_value_error() -> None:
    assert issubclass(CycleError, ValueError)
