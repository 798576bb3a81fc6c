"""The vehicle travels with its recording: `hev-em compare` takes the recorded one, refuses
another --vehicle in one line (exit 2), and a recording without one says what it assumed."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest
from file_makers import copy_bag, write_cycle_csv
from mcap.reader import make_reader

from hev_em import cli
from hev_em.bag import BagReader
from hev_em.model import identity
from hev_em.model.identity import VehicleIdentity
from hev_em.model.params import load_vehicle

CONFIG = Path(__file__).resolve().parents[2] / "config"
VEHICLES = ("p_hev_midsize.yaml", "s_hev.yaml", "sp_hev.yaml")
#: Three city trips: launch to 14 m/s, a minute's cruise, brake to a stop (287 s).
_TRIP = [0.0] * 3 + [float(i) for i in range(1, 15)] + [14.0] * 60
SPEEDS_MPS = (_TRIP + [float(v) for v in range(13, -1, -1)] + [0.0] * 5) * 3


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def cycle_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_cycle_csv(tmp_path_factory.mktemp("cycle") / "trips.csv", SPEEDS_MPS)


@pytest.fixture(scope="module")
def recordings(
    tmp_path_factory: pytest.TempPathFactory, cycle_csv: Path
) -> dict[str, tuple[Path, dict[str, object]]]:
    """`hev-em simulate --record` with each vehicle: the bag and the run's summary."""
    out: dict[str, tuple[Path, dict[str, object]]] = {}
    root = tmp_path_factory.mktemp("rec")
    for config in VEHICLES:
        bag = root / f"{Path(config).stem}.mcap"
        args = ["simulate", "--cycle", str(cycle_csv), "--vehicle", str(CONFIG / config)]
        stdout = io.StringIO()
        with contextlib.redirect_stdout(stdout):
            assert cli.main([*args, "--record", str(bag), "--json"]) == 0
        out[config] = (bag, json.loads(stdout.getvalue()))
    return out


@pytest.mark.parametrize("config", VEHICLES)
def test_compare_uses_the_recorded_vehicle(
    capsys: pytest.CaptureFixture[str],
    recordings: dict[str, tuple[Path, dict[str, object]]],
    config: str,
) -> None:
    bag, run = recordings[config]
    vehicle = load_vehicle(CONFIG / config)
    code, out, err = _run(capsys, "compare", str(bag), "--json")
    assert code == 0 and err == "", err
    obj = json.loads(out)
    assert obj["vehicle"] == vehicle.name and obj["vehicle_from"] == "recording"
    assert obj["vehicle_sha256"] == VehicleIdentity.of(vehicle).sha256
    assert obj["fuel_g"] == run["fuel_g"]
    assert obj["soe_start"] == pytest.approx(vehicle.battery.soe0, abs=1e-12)
    # The same vehicle given explicitly is accepted and changes nothing.
    code, out2, _ = _run(capsys, "compare", str(bag), "--json", "--vehicle", str(CONFIG / config))
    assert code == 0 and json.loads(out2)["dp_fuel_g"] == obj["dp_fuel_g"]


def test_metadata_is_readable_by_mcaps_own_reader(
    recordings: dict[str, tuple[Path, dict[str, object]]],
) -> None:
    bag, _ = recordings["s_hev.yaml"]
    with open(bag, "rb") as fh:
        records = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    vehicle, ident = identity.from_metadata(records[identity.METADATA_NAME], str(bag))
    assert vehicle == load_vehicle(CONFIG / "s_hev.yaml")
    assert ident.name == "s_hev_range_extender" and len(ident.sha256) == 64


@pytest.mark.parametrize(("recorded", "given"), [("s_hev.yaml", "p_hev_midsize.yaml")])
def test_another_vehicle_is_refused_in_one_line(
    capsys: pytest.CaptureFixture[str],
    recordings: dict[str, tuple[Path, dict[str, object]]],
    recorded: str,
    given: str,
) -> None:
    bag, _ = recordings[recorded]
    code, out, err = _run(capsys, "compare", str(bag), "--vehicle", str(CONFIG / given))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("hev-em: error:"), err
    for config in (recorded, given):
        ident = VehicleIdentity.of(load_vehicle(CONFIG / config))
        assert ident.label() in err


def test_a_recording_without_a_vehicle_says_what_it_assumed(
    capsys: pytest.CaptureFixture[str],
    recordings: dict[str, tuple[Path, dict[str, object]]],
    tmp_path: Path,
) -> None:
    # copies without the MCAP metadata records, as recordings were before they had a vehicle
    p_bag = copy_bag(recordings["p_hev_midsize.yaml"][0], tmp_path / "p.mcap")
    code, out, err = _run(capsys, "compare", str(p_bag), "--json")
    assert code == 0 and json.loads(out)["vehicle_from"] == "default"
    assert err.startswith("hev-em: note:") and err.count("\n") == 1 and "p_hev_midsize" in err
    s_bag = copy_bag(recordings["s_hev.yaml"][0], tmp_path / "s.mcap")
    code, out, err = _run(capsys, "compare", str(s_bag), "--vehicle", str(CONFIG / "s_hev.yaml"))
    assert code == 0 and "--vehicle" in err and "gap" in out
    # The default P-HEV has no answer for an S-HEV's recording: one line, not a traceback.
    code, out, err = _run(capsys, "compare", str(s_bag), "--out", str(tmp_path / "out"))
    assert code == 2 and err.count("\n") == 1 and err.startswith("hev-em: error:"), err
    assert "no DP answer" in err and "does not say which vehicle" in err


def test_a_damaged_vehicle_record_is_one_line(
    capsys: pytest.CaptureFixture[str],
    recordings: dict[str, tuple[Path, dict[str, object]]],
    tmp_path: Path,
) -> None:
    src = recordings["p_hev_midsize.yaml"][0]
    data = BagReader(src).mcap_metadata()[identity.METADATA_NAME]
    damaged = {identity.METADATA_NAME: {**data, "sha256": "0" * 64}}
    bad = copy_bag(src, tmp_path / "bad.mcap", metadata=damaged)
    code, _, err = _run(capsys, "compare", str(bad))
    assert code == 2 and err.count("\n") == 1 and "damaged" in err, err


def test_the_bundled_recording_carries_its_vehicle() -> None:
    bag = CONFIG.parent / "bags" / "nedc_closed_loop.mcap"
    data = BagReader(bag).mcap_metadata()[identity.METADATA_NAME]
    vehicle, _ = identity.from_metadata(data, str(bag))
    assert vehicle.name == "p_hev_midsize" and data["source"] == "config/p_hev_midsize.yaml"
