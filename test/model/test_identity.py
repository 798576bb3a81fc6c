"""A vehicle's identity is its validated parameters: formatting does not change it, a value
does, and the metadata record rebuilds the very vehicle."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from hev_em.model import identity
from hev_em.model.identity import VehicleIdentity
from hev_em.model.params import ConfigError, load_vehicle, vehicle_from_dict
from hev_em.share import default_vehicle_path

CONFIG = Path(__file__).resolve().parents[2] / "config"


def test_formatting_is_not_identity_but_values_are(tmp_path: Path) -> None:
    v = load_vehicle(default_vehicle_path())
    data = yaml.safe_load(default_vehicle_path().read_text())
    data["chassis"]["mass_kg"] = int(data["chassis"]["mass_kg"])  # 1200 vs 1200.0
    reordered = dict(reversed(list(data.items())))
    other = tmp_path / "same.yaml"
    other.write_text("# another file, same car\n" + yaml.safe_dump(reordered, sort_keys=False))
    assert VehicleIdentity.of(load_vehicle(other)) == VehicleIdentity.of(v)
    data["chassis"]["mass_kg"] += 1e-9  # any value, however small
    assert VehicleIdentity.of(vehicle_from_dict(data)).sha256 != VehicleIdentity.of(v).sha256


@pytest.mark.parametrize("config", ["p_hev_midsize.yaml", "s_hev.yaml", "sp_hev.yaml"])
def test_metadata_rebuilds_the_exact_vehicle(config: str) -> None:
    v = load_vehicle(CONFIG / config)
    data = identity.to_metadata(v, f"config/{config}")
    assert all(isinstance(x, str) for x in data.values())
    assert data["name"] == v.name and data["source"] == f"config/{config}"
    back, ident = identity.from_metadata(data, "rec.mcap")
    assert back == v and ident == VehicleIdentity.of(v)
    assert json.loads(data["params_json"]) == v.model_dump(mode="json")


def test_a_damaged_record_is_a_config_error() -> None:
    data = identity.to_metadata(load_vehicle(default_vehicle_path()))
    with pytest.raises(ConfigError, match="rec.mcap: hev_em.vehicle is damaged"):
        identity.from_metadata({**data, "params_json": data["params_json"][:-1]}, "rec.mcap")
    with pytest.raises(ConfigError, match="format"):
        identity.from_metadata({**data, "format": "99"}, "rec.mcap")
