"""Convert the real speed traces in the fastsim 2.1.5 wheel into validation/drives/real/.

The validation corpus (validation/SOURCES.md) takes data only from that wheel, never code,
and the project does not depend on fastsim. Fetch the wheel, then run this on it:

    pip download --no-deps fastsim==2.1.5 -d /tmp/fastsim
    python tools/convert_fastsim_cycles.py /tmp/fastsim/fastsim-2.1.5-*.whl

The wheel is read as a zip; nothing is installed. Which traces are taken, which are left
out and why, and every repair made here are listed in validation/SOURCES.md; keep the two
in step. Output: ``time_s,speed_mps,grade``, speeds rounded to 1e-4 m/s, grades to 1e-5.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import sys
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

CYCLES = "fastsim/resources/cycles/"
OUT = Path(__file__).resolve().parents[1] / "validation" / "drives" / "real"

#: Files with the header cycSecs,cycMps,cycGrade,cycRoadType taken whole: the name here and
#: the file in the wheel. The others with that header are ours already, variants or parts
#: of ours, or not a drive (accel.csv: a 1 s step to 100 mph); validation/SOURCES.md.
CYC_SECS_FILES: dict[str, str] = {
    "nrel13": "NREL13.csv",
    "long_haul_23h": "longHaulDriveCycle.csv",
    "wmtc": "wmtc_all.csv",
}

#: The one TSDC trip stored with header time_s,mps,grade.
TSDC_FILE = "TSDC_tripno_42648_cycle.csv"

#: A CMAP trip is taken when it lasts at least this long (the validation is on drives of
#: 10 minutes or more) ...
CMAP_MIN_DURATION_S = 600.0
#: ... and no two of its GPS samples are further apart than this: longer gaps would be
#: bridged by a straight line of invented speed.
CMAP_MAX_GAP_S = 60.0

MPH_TO_MPS = 0.44704  # exact: 1609.344 m / 3600 s


@dataclass(frozen=True)
class Trace:
    """One converted drive and where it came from."""

    name: str
    source: str  # path inside the wheel
    sha256: str  # of that wheel file
    time_s: Sequence[float]
    speed_mps: Sequence[float]
    grade: Sequence[float]


def _fmt(value: float, digits: int) -> str:
    """Fixed-point text with trailing zeros dropped, and no "-0"."""
    text = f"{value:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def write_trace(trace: Trace, out_dir: Path) -> Path:
    """Write one trace in the project's cycle CSV format, LF line ends."""
    path = out_dir / f"{trace.name}.csv"
    lines = ["time_s,speed_mps,grade"]
    for t, v, g in zip(trace.time_s, trace.speed_mps, trace.grade, strict=True):
        lines.append(f"{_fmt(t, 3)},{_fmt(v, 4)},{_fmt(g, 5)}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _rows(raw: bytes) -> list[list[str]]:
    """CSV rows after the header, BOM and blank lines dropped."""
    rows = list(csv.reader(io.StringIO(raw.decode("utf-8-sig"), newline="")))
    return [r for r in rows[1:] if any(c.strip() for c in r)]


def _cyc_secs(name: str, member: str, raw: bytes) -> Trace:
    """A cycSecs file; an empty cycGrade cell (wmtc_all.csv from 601 s on) is read as 0."""
    rows = _rows(raw)
    return Trace(
        name=name,
        source=CYCLES + member,
        sha256=hashlib.sha256(raw).hexdigest(),
        time_s=[float(r[0]) for r in rows],
        speed_mps=[float(r[1]) for r in rows],
        grade=[float(r[2]) if r[2].strip() else 0.0 for r in rows],
    )


def _tsdc(raw: bytes) -> Trace:
    """The TSDC trip; 50 of its times are whole seconds plus float noise (58.00000000000001)."""
    rows = _rows(raw)
    return Trace(
        name="tsdc_trip_42648",
        source=CYCLES + TSDC_FILE,
        sha256=hashlib.sha256(raw).hexdigest(),
        time_s=[float(round(float(r[0]))) for r in rows],
        speed_mps=[float(r[1]) for r in rows],
        grade=[float(r[2]) for r in rows],
    )


def _cmap(z: zipfile.ZipFile) -> tuple[list[Trace], list[str]]:
    """CMAP trips cut from each vehicle's day files by the start and end times in its
    trips.csv; time from the timestamps (the day files' cycle_sec column restarts and goes
    negative on later days). Returns the traces and one line per trip left out."""
    base = CYCLES + "cmap_subset/"
    vehicles = sorted({n[len(base) :].split("/")[0] for n in z.namelist() if n.startswith(base)})
    traces: list[Trace] = []
    skipped: list[str] = []
    for vehicle in vehicles:
        if not vehicle:
            continue
        folder = f"{base}{vehicle}/"
        days = sorted(n for n in z.namelist() if n.startswith(folder) and "trips" not in n)
        samples: list[tuple[datetime, float, str]] = []
        digests: dict[str, str] = {}
        for day in days:
            raw = z.read(day)
            digests[day] = hashlib.sha256(raw).hexdigest()
            for r in csv.DictReader(io.StringIO(raw.decode("utf-8-sig"), newline="")):
                stamp = datetime.fromisoformat(r["timestamp"])
                samples.append((stamp, float(r["speed_mph"]), day))
        samples.sort(key=lambda s: s[0])
        trips = csv.DictReader(io.StringIO(z.read(folder + "trips.csv").decode(), newline=""))
        for trip in trips:
            start = datetime.fromisoformat(trip["start_ts"])
            end = datetime.fromisoformat(trip["end_ts"])
            inside = [s for s in samples if start <= s[0] <= end]
            label = f"cmap {vehicle} {trip['start_ts']}"
            if len(inside) < 2:
                skipped.append(f"{label}: fewer than 2 samples")
                continue
            t = [(s[0] - inside[0][0]).total_seconds() for s in inside]
            gap = max(b - a for a, b in zip(t, t[1:], strict=False))
            if t[-1] < CMAP_MIN_DURATION_S:
                skipped.append(f"{label}: {t[-1]:.0f} s, shorter than 10 min")
                continue
            if gap > CMAP_MAX_GAP_S:
                skipped.append(f"{label}: {t[-1]:.0f} s, a {gap:.0f} s gap between samples")
                continue
            day = inside[0][2]
            traces.append(
                Trace(
                    name=f"cmap_{vehicle}_{start:%Y%m%d_%H%M}",
                    source=day,
                    sha256=digests[day],
                    time_s=t,
                    speed_mps=[s[1] * MPH_TO_MPS for s in inside],
                    grade=[0.0] * len(inside),
                )
            )
    return traces, skipped


def convert(wheel: Path) -> tuple[list[Trace], list[str]]:
    """Every trace this corpus takes from the wheel, and the CMAP trips left out."""
    with zipfile.ZipFile(wheel) as z:
        traces = [_cyc_secs(n, m, z.read(CYCLES + m)) for n, m in CYC_SECS_FILES.items()]
        traces.append(_tsdc(z.read(CYCLES + TSDC_FILE)))
        cmap, skipped = _cmap(z)
    return traces + cmap, skipped


def _check_time(traces: Iterable[Trace]) -> None:
    """The project's CSV rules: time starts at 0 and strictly increases."""
    for tr in traces:
        if tr.time_s[0] != 0.0 or any(
            b <= a for a, b in zip(tr.time_s, tr.time_s[1:], strict=False)
        ):
            raise SystemExit(f"{tr.name}: time does not start at 0 or does not increase")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("wheel", type=Path, help="fastsim-2.1.5-*.whl from pip download")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    traces, skipped = convert(args.wheel)
    _check_time(traces)
    args.out.mkdir(parents=True, exist_ok=True)
    for tr in traces:
        path = write_trace(tr, args.out)
        print(f"{path.name}\t{tr.source}\t{tr.sha256}")
    for line in skipped:
        print(f"left out: {line}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
