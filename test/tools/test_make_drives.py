"""The synthetic validation drives (tools/make_drives.py) and the corpus table.

The committed files must be exactly what the generator writes with the documented seed,
so the drives cannot drift from the code that says how they were made.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from hev_em.cycles import load_cycle

ROOT = Path(__file__).resolve().parents[2]
DRIVES = ROOT / "validation" / "drives"


def _tool(name: str) -> ModuleType:
    """Import a script from tools/ (not a package) by path."""
    sys.path.insert(0, str(ROOT / "tools"))
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


make_drives = _tool("make_drives")
profiles = _tool("drive_profiles")
corpus_table = _tool("corpus_table")


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("drives")
    assert make_drives.main(["--seed", str(make_drives.SEED), "--out", str(out / "synthetic")]) == 0
    return out


def _read(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1], data[:, 2]


def test_committed_files_are_what_the_seed_gives(generated: Path) -> None:
    for kind in ("synthetic", "extreme"):
        made = sorted(p.name for p in (generated / kind).glob("*.csv"))
        committed = sorted(p.name for p in (DRIVES / kind).glob("*.csv"))
        assert made == committed, f"{kind}: files differ; rerun tools/make_drives.py"
        for name in made:
            assert (generated / kind / name).read_bytes() == (DRIVES / kind / name).read_bytes(), (
                f"{kind}/{name} drifted from the generator; rerun tools/make_drives.py"
            )


def test_same_seed_same_bytes_other_seed_other_drive() -> None:
    drive = next(d for d in make_drives.DRIVES if d.name == "hilly_city_irregular")
    index = make_drives.DRIVES.index(drive)
    first = make_drives.render(drive, 7, index)
    assert make_drives.render(drive, 7, index) == first
    assert make_drives.render(drive, 8, index) != first


def test_enough_drives_most_of_them_long(generated: Path) -> None:
    synthetic = list((generated / "synthetic").glob("*.csv"))
    long = [p for p in synthetic if _read(p)[0][-1] >= 600.0]
    assert len(synthetic) >= 25
    assert len(long) >= 0.8 * len(synthetic)
    assert len(list((generated / "extreme").glob("*.csv"))) >= 2


@pytest.mark.parametrize("drive", [d.name for d in make_drives.DRIVES])
def test_drive_loads_and_keeps_its_limits(generated: Path, drive: str) -> None:
    spec = next(d for d in make_drives.DRIVES if d.name == drive)
    path = generated / ("extreme" if spec.extreme else "synthetic") / f"{drive}.csv"
    cycle = load_cycle(path)  # the project's CSV rules: time from 0, increasing, ...
    assert cycle.time_s[-1] > 60.0
    if spec.extreme:
        return
    t, v, g = _read(path)
    assert v[0] == 0.0 and v[-1] == 0.0, "a drive starts and ends at rest"
    accel = np.diff(v) / np.diff(t)
    assert np.abs(accel).max() <= profiles.A_MAX + 1e-3
    assert np.abs(g).max() <= profiles.GRADE_MAX
    assert v.max() <= 140.0 / 3.6
    step = {"1": 1.0, "0.5": 0.5, "0.1": 0.1}.get(spec.step)
    dt = np.diff(t)
    if step is None:
        assert dt.min() >= 0.2 and dt.max() <= 1.8 and np.ptp(dt) > 0.5
    else:
        assert np.allclose(dt, step)


def test_fine_drive_is_jerk_limited_and_not_hours_long(generated: Path) -> None:
    for name in ("urban_0p1s", "suburban_0p1s"):
        t, v, _ = _read(generated / "synthetic" / f"{name}.csv")
        assert t[-1] < 3600.0
        # Second differences over 0.5 s smooth out the 1e-4 m/s rounding of the speed.
        a = (v[5:] - v[:-5]) / 0.5
        jerk = np.diff(a[::5]) / 0.5
        assert np.abs(jerk).max() <= profiles.JERK_MAX + 0.05


def test_long_climbs_and_long_drives(generated: Path) -> None:
    def climb_m(name: str, lo: float, hi: float) -> float:
        t, v, g = _read(generated / "synthetic" / f"{name}.csv")
        ds = np.diff(t) * (v[1:] + v[:-1]) / 2
        return float(ds[(g[1:] >= lo) & (g[1:] <= hi)].sum())

    assert climb_m("mountain_pass", 0.05, 0.08) >= 10_000.0
    assert climb_m("mountain_pass", -0.08, -0.05) >= 10_000.0
    assert climb_m("motorway_130_climb", 0.04, 0.08) >= 7_000.0
    assert _read(generated / "synthetic" / "delivery_day_3h30.csv")[0][-1] == 12_600.0
    assert _read(generated / "synthetic" / "long_haul_motorway_5h30.csv")[0][-1] >= 5 * 3600


def test_extreme_drives_are_beyond_any_car(generated: Path) -> None:
    _, v, _ = _read(generated / "extreme" / "speed_300kmh.csv")
    _, _, g = _read(generated / "extreme" / "grade_40pct.csv")
    assert v.max() >= 300.0 / 3.6 and g.max() >= 0.4


def test_corpus_table_is_current() -> None:
    readme = (ROOT / "validation" / "README.md").read_text(encoding="utf-8")
    assert corpus_table.render(readme) == readme, "run python tools/corpus_table.py"


def test_corpus_is_lean() -> None:
    size = sum(p.stat().st_size for p in DRIVES.rglob("*.csv"))
    assert size < 15e6


def test_every_real_drive_loads() -> None:
    """The converted wheel traces keep the CSV rules (tools/convert_fastsim_cycles.py)."""
    real = sorted((DRIVES / "real").glob("*.csv"))
    assert len(real) >= 40
    for path in real:
        cycle = load_cycle(path)
        assert cycle.time_s[-1] >= 300.0, path.name
