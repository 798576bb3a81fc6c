"""`hev-em compare` from a recording alone, and its answers to bad recordings."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hev_em.analysis.compare import compare_bag, demand_from_bag
from hev_em.analysis.recording import record_run
from hev_em.bag import BagReader, BagWriter
from hev_em.dp import solve_dp
from hev_em.model.demand import DemandSeries
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy


@pytest.fixture(scope="module")
def recording(
    tmp_path_factory: pytest.TempPathFactory, model: ParallelHybrid, nedc_demand: DemandSeries
) -> tuple[Path, float, float]:
    run = simulate(model, nedc_demand, make_strategy(model, "ecms-pi"))
    path = tmp_path_factory.mktemp("rec") / "nedc.mcap"
    record_run(path, run, nedc_demand, model)
    return path, run.fuel_g, run.fuel_corrected_g()


def test_demand_round_trips_exactly(
    recording: tuple[Path, float, float], nedc_demand: DemandSeries
) -> None:
    back = demand_from_bag(BagReader(recording[0]), "nedc")
    for name in ("speed_mps", "accel_mps2", "p_d_w", "omega_ice_radps", "tau_d_nm", "dt_s"):
        assert np.array_equal(getattr(back, name), getattr(nedc_demand, name)), name
    assert np.array_equal(back.gear, nedc_demand.gear)


def test_compare_gives_run_and_dp(
    recording: tuple[Path, float, float], model: ParallelHybrid, nedc_demand: DemandSeries
) -> None:
    path, fuel, corrected = recording
    obj, text = compare_bag(path)
    assert obj["fuel_g"] == fuel and obj["fuel_corrected_g"] == pytest.approx(corrected)
    dp = solve_dp(model, nedc_demand, 5e-5, progress=False)
    assert obj["dp_fuel_g"] == pytest.approx(dp.fuel_g, rel=1e-12)
    assert obj["gap_pct"] == pytest.approx(100 * (corrected / dp.fuel_g - 1))
    assert 0.0 <= obj["gap_pct"] < 3.0 and "gap" in text


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hev_em", *args], capture_output=True, text=True, timeout=300
    )


def test_bad_recordings_are_clear_errors(
    tmp_path: Path, recording: tuple[Path, float, float]
) -> None:
    good = recording[0].read_bytes()
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(bytes(range(256)) * 40)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good[:200])  # before the first complete chunk
    other = tmp_path / "other.mcap"
    with BagWriter(other) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.write_dict("/clock", {"clock": {"sec": 1, "nanosec": 0}}, 1)
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json").write_text('{"keep": true}')
    for bag, words in (
        (empty, "empty"),
        (junk, "MCAP"),
        (cut, "truncated"),
        (other, "/hev/drive_demand"),
        (tmp_path / "missing.mcap", "missing"),
    ):
        p = _cli("compare", str(bag), "--out", str(out))
        assert p.returncode == 2, (bag, p.stderr)
        assert "Traceback" not in p.stderr and p.stderr.startswith("hev-em: error:")
        assert words.lower() in p.stderr.lower(), (words, p.stderr)
        assert json.loads((out / "result.json").read_text()) == {"keep": True}


def test_truncated_recording_compares_its_recovered_prefix(
    tmp_path: Path, recording: tuple[Path, float, float]
) -> None:
    good = recording[0].read_bytes()
    half = tmp_path / "half.mcap"
    half.write_bytes(good[: len(good) // 2])
    p = _cli("compare", str(half), "--json")
    assert p.returncode == 0, p.stderr
    assert "truncated" in p.stderr
    obj = json.loads(p.stdout)
    assert obj["truncated"] is True and 0 < obj["steps"] < 1180


@pytest.mark.parametrize("config", ["s_hev.yaml", "sp_hev.yaml"])
def test_compare_other_topologies(tmp_path: Path, config: str) -> None:
    """Recording and compare work for the S-HEV and S/P-HEV as for the P-HEV."""
    from hev_em.cycles import load_cycle
    from hev_em.model.demand import demand_series
    from hev_em.model.factory import make_topology
    from hev_em.model.params import load_vehicle

    path = Path(__file__).resolve().parents[2] / "config" / config
    vehicle = load_vehicle(path)
    model = make_topology(vehicle)
    demand = demand_series(vehicle, load_cycle("nedc"))
    run = simulate(model, demand, make_strategy(model, "ecms-pi"))
    bag = record_run(tmp_path / "run.mcap", run, demand, model)
    obj, _ = compare_bag(bag, vehicle_path=str(path))
    assert obj["fuel_g"] == run.fuel_g
    assert obj["fuel_corrected_g"] == pytest.approx(run.fuel_corrected_g())
    dp = solve_dp(model, demand, 5e-5, progress=False)
    assert obj["dp_fuel_g"] == pytest.approx(dp.fuel_g, rel=1e-12)
