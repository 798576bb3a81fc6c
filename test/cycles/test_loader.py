"""The cycle CSV loader: good files, each kind of bad file, and a write/read round trip."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hev_em.cycles import Cycle, CycleError, cycle_from_csv, cycle_to_csv, load_cycle


def _write(tmp_path: Path, text: str, name: str = "trip.csv", bom: bool = False) -> Path:
    path = tmp_path / name
    data = text.encode("utf-8")
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + data)
    return path


def _error(path: Path) -> str:
    with pytest.raises(CycleError) as info:
        cycle_from_csv(path)
    return str(info.value)


# --- good files ---------------------------------------------------------------------------


def test_minimal_file(tmp_path: Path) -> None:
    c = cycle_from_csv(_write(tmp_path, "time_s,speed_mps\n0,0\n1,2.5\n2,0\n"))
    assert c.name == "trip"
    np.testing.assert_array_equal(c.time_s, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(c.speed_mps, [0.0, 2.5, 0.0])
    np.testing.assert_array_equal(c.grade, [0.0, 0.0, 0.0])
    assert c.gear is None


def test_grade_and_gear_any_order_with_bom_crlf_and_spaces(tmp_path: Path) -> None:
    text = " Gear , grade,speed_mps ,TIME_S\r\n0,0.01,0,0\r\n1,-0.02,3,1\r\n\r\n2.0,0,5,2\r\n"
    c = cycle_from_csv(_write(tmp_path, text, bom=True))
    np.testing.assert_array_equal(c.speed_mps, [0.0, 3.0, 5.0])
    np.testing.assert_array_equal(c.grade, [0.01, -0.02, 0.0])
    assert c.gear is not None
    assert c.gear.tolist() == [0, 1, 2]


def test_name_override(tmp_path: Path) -> None:
    path = _write(tmp_path, "time_s,speed_mps\n0,0\n1,1\n")
    assert cycle_from_csv(path, name="mine").name == "mine"


def test_load_cycle_accepts_paths(tmp_path: Path) -> None:
    path = _write(tmp_path, "time_s,speed_mps\n0,0\n1,1\n")
    assert load_cycle(path) == load_cycle(str(path))


def test_bundled_name_wins_over_file_of_same_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _write(tmp_path, "time_s,speed_mps\n0,0\n1,1\n", name="nedc")
    monkeypatch.chdir(tmp_path)
    assert load_cycle("nedc").n_steps == 1180
    assert load_cycle(Path("nedc")).n_steps == 1


def test_non_uniform_grid_is_resampled(tmp_path: Path) -> None:
    text = "time_s,speed_mps,grade,gear\n0,0,0,0\n0.5,1,0.02,1\n2,4,0.02,2\n3.7,0,0,0\n"
    c = cycle_from_csv(_write(tmp_path, text))
    np.testing.assert_array_equal(c.time_s, [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(c.speed_mps, [0.0, 2.0, 4.0, 4.0 * (1 - 1 / 1.7)])
    np.testing.assert_allclose(c.grade, [0.0, 0.02, 0.02, 0.02 * (1 - 1 / 1.7)])
    assert c.gear is not None
    assert c.gear.tolist() == [0, 1, 2, 2]  # held from the last row at or before each second


def test_coarse_grid_is_resampled(tmp_path: Path) -> None:
    c = cycle_from_csv(_write(tmp_path, "time_s,speed_mps\n0,0\n4,8\n"))
    np.testing.assert_allclose(c.speed_mps, [0.0, 2.0, 4.0, 6.0, 8.0])
    assert c.distance_m == pytest.approx(16.0)


# --- bad files ----------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    message = _error(tmp_path / "nope.csv")
    assert "nope.csv" in message and "no such file" in message


def test_unknown_name_without_suffix() -> None:
    with pytest.raises(CycleError, match="neither a bundled cycle"):
        load_cycle("nedcc")


def test_directory(tmp_path: Path) -> None:
    assert "is a directory" in _error(tmp_path)


@pytest.mark.parametrize("text", ["", "\n\n", "   \r\n"])
def test_empty_file(tmp_path: Path, text: str) -> None:
    message = _error(_write(tmp_path, text))
    assert "trip.csv" in message and "empty file" in message


def test_empty_file_with_only_bom(tmp_path: Path) -> None:
    assert "empty file" in _error(_write(tmp_path, "", bom=True))


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "trip.csv"
    path.write_bytes(b"time_s,speed_mps\n0,\xff\n")
    assert "not UTF-8" in _error(path)


#: (a file, what the one-line error names): problems of the file as a whole and its header.
BAD_FILES = {
    "header_only": ("time_s,speed_mps,grade\n", "no data rows"),
    "single_row": ("time_s,speed_mps\n0,0\n", "only 1 data row"),
    "blank_lines_then_header": ("\n\nspeed_mps\n0\n", "trip.csv:3: missing column 'time_s'"),
    "unknown_column": (
        "time_s,speed_mps,grde\n0,0,0\n1,0,0\n",
        "trip.csv:1: unknown column 'grde'",
    ),
    "repeated_column": (
        "time_s,speed_mps,time_s\n0,0,0\n1,0,1\n",
        "trip.csv:1: column 'time_s' appears twice",
    ),
    "values_per_row": (
        "time_s,speed_mps\n0,0\n1,2,3\n",
        "trip.csv:3: expected 2 values (time_s,speed_mps), got 3",
    ),
    "shorter_than_one_step": ("time_s,speed_mps\n0,0\n0.5,1\n", "shorter than one"),
}


@pytest.mark.parametrize(("text", "expected"), BAD_FILES.values(), ids=BAD_FILES)
def test_bad_file_says_what_is_wrong(tmp_path: Path, text: str, expected: str) -> None:
    assert expected in _error(_write(tmp_path, text))


@pytest.mark.parametrize(
    ("header", "missing"), [("speed_mps,grade", "time_s"), ("time_s,grade", "speed_mps")]
)
def test_missing_column(tmp_path: Path, header: str, missing: str) -> None:
    message = _error(_write(tmp_path, f"{header}\n0,0\n1,0\n"))
    assert f"trip.csv:1: missing column {missing!r}" in message


@pytest.mark.parametrize(
    ("row", "column", "problem"),
    [
        ("abc,0", "time_s", "is not a number"),
        ("1,fast", "speed_mps", "is not a number"),
        ("1,", "speed_mps", "is not a number"),
        ("1,nan", "speed_mps", "is NaN or infinite"),
        ("1,inf", "speed_mps", "is NaN or infinite"),
        ("1,-inf", "speed_mps", "is NaN or infinite"),
        ("nan,1", "time_s", "is NaN or infinite"),
    ],
)
def test_bad_number_names_line_and_column(
    tmp_path: Path, row: str, column: str, problem: str
) -> None:
    message = _error(_write(tmp_path, f"time_s,speed_mps\n0,0\n{row}\n"))
    assert message.startswith(f"{tmp_path / 'trip.csv'}:3: {column} value")
    assert problem in message


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "time_s,speed_mps,grade\n0,0,0\n1,1,steep\n",
            "trip.csv:3: grade value 'steep' is not a number",
        ),
        ("time_s,speed_mps\n0,0\n1,1\n2,-0.5\n", "trip.csv:4: speed_mps value -0.5 is negative"),
        ("time_s,speed_mps\n0,0\n1,1\n1,2\n", "trip.csv:4: time_s '1' is repeated"),
        ("time_s,speed_mps\n0,0\n2,1\n1,2\n", "trip.csv:4: time_s '1' is decreasing"),
        ("time_s,speed_mps\n5,0\n6,1\n", "trip.csv:2: time_s must start at 0"),
    ],
    ids=["bad_grade", "negative_speed", "repeated_time", "decreasing_time", "late_start"],
)
def test_bad_row_names_file_and_line(tmp_path: Path, text: str, expected: str) -> None:
    assert expected in _error(_write(tmp_path, text))


@pytest.mark.parametrize(
    ("gear", "problem"),
    [("1.5", "is not an integer"), ("-1", "is negative"), ("second", "is not a number")],
)
def test_bad_gear(tmp_path: Path, gear: str, problem: str) -> None:
    message = _error(_write(tmp_path, f"time_s,speed_mps,gear\n0,0,0\n1,1,{gear}\n"))
    assert f"trip.csv:3: gear value '{gear}' {problem}" in message


@pytest.mark.parametrize("row", ['1,"1', '1,"1"x'])
def test_malformed_quoting(tmp_path: Path, row: str) -> None:
    message = _error(_write(tmp_path, f"time_s,speed_mps\n0,0\n{row}\n"))
    assert "trip.csv:3: malformed CSV" in message


def test_quoted_values_are_fine(tmp_path: Path) -> None:
    c = cycle_from_csv(_write(tmp_path, '"time_s","speed_mps"\n"0","0"\n"1","1.5"\n'))
    assert c.speed_mps.tolist() == [0.0, 1.5]


# --- round trip ---------------------------------------------------------------------------

_speed = st.floats(min_value=0.0, max_value=70.0, allow_nan=False, allow_infinity=False)
_grade = st.floats(min_value=-0.3, max_value=0.3, allow_nan=False, allow_infinity=False)


@st.composite
def cycles(draw: st.DrawFn) -> Cycle:
    """Any valid cycle: 2..60 samples, arbitrary speeds and grades, with or without gear."""
    n = draw(st.integers(min_value=2, max_value=60))
    speeds = draw(st.lists(_speed, min_size=n, max_size=n))
    grades = draw(st.lists(_grade, min_size=n, max_size=n))
    gears = draw(st.none() | st.lists(st.integers(0, 8), min_size=n, max_size=n))
    name = draw(st.from_regex(r"[a-z][a-z0-9_]{0,11}", fullmatch=True))
    return Cycle(
        name=name,
        time_s=np.arange(n, dtype=np.float64),
        speed_mps=np.array(speeds),
        grade=np.array(grades),
        gear=None if gears is None else np.array(gears, dtype=np.int64),
    )


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(cycle=cycles())
def test_csv_round_trip_is_exact(tmp_path: Path, cycle: Cycle) -> None:
    path = tmp_path / f"{cycle.name}.csv"
    cycle_to_csv(cycle, path)
    back = cycle_from_csv(path)
    assert back == cycle
    assert math.isclose(back.distance_m, cycle.distance_m)


def test_bundled_cycles_round_trip(tmp_path: Path) -> None:
    for name in ("nedc", "us06"):
        cycle = load_cycle(name)
        path = tmp_path / f"{name}.csv"
        cycle_to_csv(cycle, path)
        assert cycle_from_csv(path) == cycle
