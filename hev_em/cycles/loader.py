"""Load drive cycles: the bundled ones by name, or the user's from a CSV file.

CSV format (the `hev-em` CLI convention, README.md "Offline use"):

* UTF-8, an optional byte-order mark, a header row, then one row per sample.
* Columns, in any order: ``time_s`` and ``speed_mps`` (required), ``grade`` (rise/run,
  optional, zeros when absent) and ``gear`` (optional integer >= 0, 0 = neutral; the gear
  of the step that starts at that row). Column names are matched ignoring case and
  surrounding spaces. Any other column is rejected, so a misspelt ``grade`` cannot be
  silently dropped.
* Time must start at exactly 0 s (a trace that starts later is rejected rather than
  shifted, so a truncated file is noticed) and be strictly increasing.
* Blank lines are skipped. Every other row must have one value per column.
* A grid other than 1 s is resampled onto 0, 1, 2, ... floor(t_end) s: speed and grade
  linearly, gear by holding the gear of the last row at or before each grid time. A
  fractional tail beyond the last whole second is dropped.

Every problem raises :class:`CycleError` with a message ``<file>:<line>: <what>``.
"""

from __future__ import annotations

import csv
import io
import math
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hev_em.cycles.cycle import DT_S, Cycle, CycleError
from hev_em.cycles.cycle_bag import read_cycle_bag
from hev_em.cycles.nedc import build_nedc

_BUNDLED_NAMES: tuple[str, ...] = ("nedc", "wltc3b", "udds", "ftp75", "hwfet", "us06")

#: Bundled cycles stored as CSV in ``hev_em/cycles/data`` (see data/SOURCES.md).
_CSV_BUNDLED: tuple[str, ...] = ("wltc3b", "udds", "hwfet", "us06")

#: FTP-75: the UDDS cold-start phase ends, and the hot-start phase repeats it, at 505 s.
FTP75_HOT_PHASE_S: int = 505

_REQUIRED = ("time_s", "speed_mps")
_OPTIONAL = ("grade", "gear")

#: Time samples closer than this to a whole second count as on the 1 s grid.
_GRID_TOL_S = 1e-9


def bundled_cycle_names() -> tuple[str, ...]:
    """Names accepted by :func:`load_cycle` besides file paths."""
    return _BUNDLED_NAMES


def load_cycle(name_or_path: str | Path) -> Cycle:
    """Load a bundled cycle by name (case-insensitive), a cycle CSV or a cycle bag (.mcap).

    A ``str`` that names a bundled cycle wins over a file of the same name; pass a
    ``Path`` to force a file.
    """
    if isinstance(name_or_path, str) and name_or_path.strip().lower() in _BUNDLED_NAMES:
        return _bundled(name_or_path.strip().lower())
    path = Path(name_or_path)
    if not path.exists() and isinstance(name_or_path, str) and path.suffix == "":
        names = ", ".join(_BUNDLED_NAMES)
        raise CycleError(f"{name_or_path}: neither a bundled cycle ({names}) nor a file")
    if path.suffix.lower() == ".mcap" or path.is_dir():
        return read_cycle_bag(path)
    return cycle_from_csv(path)


def cycle_from_csv(path: str | Path, name: str | None = None) -> Cycle:
    """Read a cycle CSV (format in the module docstring); the name defaults to the stem."""
    p = Path(path)
    label = str(p)
    if not p.exists():
        raise CycleError(f"{label}: no such file")
    if p.is_dir():
        raise CycleError(f"{label}: is a directory, not a CSV file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise CycleError(f"{label}: cannot read ({exc.strerror or exc})") from exc
    return _parse_bytes(raw, label, p.stem if name is None else name)


def cycle_to_csv(cycle: Cycle, path: str | Path) -> None:
    """Write a cycle in the format :func:`cycle_from_csv` reads, losslessly (repr floats)."""
    columns = ["time_s", "speed_mps", "grade"] + (["gear"] if cycle.gear is not None else [])
    with Path(path).open("w", encoding="utf-8", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(columns)
        for k in range(cycle.time_s.size):
            row = [repr(float(cycle.time_s[k])), repr(float(cycle.speed_mps[k]))]
            row.append(repr(float(cycle.grade[k])))
            if cycle.gear is not None:
                row.append(str(int(cycle.gear[k])))
            writer.writerow(row)


def ftp75_from_udds(udds: Cycle) -> Cycle:
    """FTP-75: the whole UDDS, then its first 505 s again (hot start); the soak is not driven."""
    hot = slice(1, FTP75_HOT_PHASE_S + 1)
    speed = np.concatenate([udds.speed_mps, udds.speed_mps[hot]])
    grade = np.concatenate([udds.grade, udds.grade[hot]])
    gear = None if udds.gear is None else np.concatenate([udds.gear, udds.gear[hot]])
    return Cycle(
        name="ftp75",
        time_s=np.arange(speed.size, dtype=np.float64) * DT_S,
        speed_mps=speed,
        grade=grade,
        gear=gear,
    )


@cache
def _bundled(name: str) -> Cycle:
    """Build or read one bundled cycle; cached because Cycles are immutable."""
    if name == "nedc":
        return build_nedc()
    if name == "ftp75":
        return ftp75_from_udds(_bundled("udds"))
    if name not in _CSV_BUNDLED:
        raise CycleError(f"{name}: not a bundled cycle ({', '.join(_BUNDLED_NAMES)})")
    resource = resources.files("hev_em.cycles").joinpath("data", f"{name}.csv")
    try:
        raw = resource.read_bytes()
    except OSError as exc:
        raise CycleError(f"bundled cycle {name}: data file missing ({exc})") from exc
    return _parse_bytes(raw, f"<bundled {name}.csv>", name)


def _parse_bytes(raw: bytes, label: str, name: str) -> Cycle:
    """Decode (BOM tolerated) and parse; split from file access so bundled data reuses it."""
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise CycleError(f"{label}: not UTF-8 text (byte {exc.start})") from exc
    if not text.strip():
        raise CycleError(f"{label}: empty file (expected a header time_s,speed_mps,...)")
    return _parse_text(text, label, name)


def _header_columns(header: list[str], label: str, line: int) -> dict[str, int]:
    """Map each known column to its index, refusing missing, unknown or repeated ones."""
    names = [h.strip().lower() for h in header]
    columns: dict[str, int] = {}
    for i, column in enumerate(names):
        if column not in _REQUIRED + _OPTIONAL:
            allowed = ", ".join(_REQUIRED + _OPTIONAL)
            raise CycleError(
                f"{label}:{line}: unknown column {header[i].strip()!r} (allowed: {allowed})"
            )
        if column in columns:
            raise CycleError(f"{label}:{line}: column {column!r} appears twice")
        columns[column] = i
    for column in _REQUIRED:
        if column not in columns:
            raise CycleError(
                f"{label}:{line}: missing column {column!r} "
                f"(header must contain time_s,speed_mps; optional grade,gear)"
            )
    return columns


def _number(text: str, column: str, label: str, line: int) -> float:
    """Parse one finite number, naming the cell when it is not one."""
    cell = text.strip()
    try:
        value = float(cell)
    except ValueError:
        raise CycleError(f"{label}:{line}: {column} value {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise CycleError(f"{label}:{line}: {column} value {cell!r} is NaN or infinite")
    return value


def _gear(text: str, label: str, line: int) -> int:
    """Parse a gear: an integer >= 0 (``2`` or ``2.0``, not ``2.5``)."""
    value = _number(text, "gear", label, line)
    if value != math.floor(value):
        raise CycleError(f"{label}:{line}: gear value {text.strip()!r} is not an integer")
    if value < 0:
        raise CycleError(f"{label}:{line}: gear value {text.strip()!r} is negative (0 = neutral)")
    return int(value)


def _parse_text(text: str, label: str, name: str) -> Cycle:
    """Check every row as it comes, so the error names the first bad line."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)

    def line() -> int:
        return reader.line_num

    try:
        header: list[str] | None = None
        for row in reader:
            if any(cell.strip() for cell in row):
                header = row
                break
        if header is None:
            raise CycleError(f"{label}: empty file (expected a header time_s,speed_mps,...)")
        columns = _header_columns(header, label, line())
        i_t, i_v = columns["time_s"], columns["speed_mps"]
        i_grade, i_gear = columns.get("grade"), columns.get("gear")
        times: list[float] = []
        speeds: list[float] = []
        grades: list[float] = []
        gears: list[int] = []
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            n = line()
            if len(row) != len(header):
                raise CycleError(
                    f"{label}:{n}: expected {len(header)} values "
                    f"({','.join(h.strip() for h in header)}), got {len(row)}"
                )
            t = _number(row[i_t], "time_s", label, n)
            v = _number(row[i_v], "speed_mps", label, n)
            if v < 0.0:
                raise CycleError(f"{label}:{n}: speed_mps value {v!r} is negative")
            if not times:
                if t != 0.0:
                    raise CycleError(
                        f"{label}:{n}: time_s must start at 0, got {row[i_t].strip()!r} "
                        f"(shift the trace so its first sample is at 0 s)"
                    )
            elif t <= times[-1]:
                what = "repeated" if t == times[-1] else "decreasing"
                raise CycleError(
                    f"{label}:{n}: time_s {row[i_t].strip()!r} is {what} "
                    f"(previous row {times[-1]!r}); time must be strictly increasing"
                )
            times.append(t)
            speeds.append(v)
            grades.append(0.0 if i_grade is None else _number(row[i_grade], "grade", label, n))
            if i_gear is not None:
                gears.append(_gear(row[i_gear], label, n))
    except csv.Error as exc:
        raise CycleError(f"{label}:{line()}: malformed CSV ({exc})") from exc

    if not times:
        raise CycleError(f"{label}: no data rows after the header")
    if len(times) < 2:
        raise CycleError(f"{label}: only 1 data row; a cycle needs at least 2")
    return _on_grid(
        name,
        label,
        np.array(times),
        np.array(speeds),
        np.array(grades),
        np.array(gears, dtype=np.int64) if i_gear is not None else None,
    )


def _on_grid(
    name: str,
    label: str,
    time_s: npt.NDArray[np.float64],
    speed_mps: npt.NDArray[np.float64],
    grade: npt.NDArray[np.float64],
    gear: npt.NDArray[np.int64] | None,
) -> Cycle:
    """Resample onto the 1 s grid unless the file is already on it."""
    n_grid = int(math.floor(time_s[-1] / DT_S + _GRID_TOL_S)) + 1
    grid = np.arange(n_grid, dtype=np.float64) * DT_S
    if time_s.size == n_grid and np.all(np.abs(time_s - grid) <= _GRID_TOL_S):
        return Cycle(name=name, time_s=grid, speed_mps=speed_mps, grade=grade, gear=gear)
    if n_grid < 2:
        raise CycleError(
            f"{label}: the trace lasts {time_s[-1]!r} s, shorter than one {DT_S} s step"
        )
    new_gear = None
    if gear is not None:
        held = np.searchsorted(time_s, grid + _GRID_TOL_S, side="right") - 1
        new_gear = gear[held]
    return Cycle(
        name=name,
        time_s=grid,
        speed_mps=np.interp(grid, time_s, speed_mps),
        grade=np.interp(grid, time_s, grade),
        gear=new_gear,
    )
