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
    full = v.model_dump(mode="json")  # all of it but the later keys at their defaults
    for section, key, default in identity.OMITTED_AT_DEFAULT:
        node = full[section] if section else full
        if node[key] == default:
            node.pop(key)
    assert json.loads(data["params_json"]) == full


def test_the_idealisation_switches_keep_old_identities_until_used() -> None:
    """At the paper's idealisations (free engine starts included) a vehicle keeps the
    identity it was recorded with (the bundled recording's); each switch turned on is
    another vehicle."""
    from hev_em.bag import BagReader
    from hev_em.model.paper import paper_vehicle

    v = load_vehicle(default_vehicle_path())
    rec = BagReader(CONFIG.parent / "bags" / "nedc_closed_loop.mcap").mcap_metadata()
    assert rec[identity.METADATA_NAME]["sha256"] == VehicleIdentity.of(paper_vehicle(v)).sha256
    data = yaml.safe_load(default_vehicle_path().read_text())
    seen = {VehicleIdentity.of(v).sha256}
    for section, key, value in (
        ("", "layout", "p2"),
        ("engine", "drag_when_off", True),
        ("transmission", "efficiency", 0.98),
    ):
        changed = json.loads(json.dumps(data))
        (changed[section] if section else changed)[key] = value
        seen.add(VehicleIdentity.of(vehicle_from_dict(changed)).sha256)
        assert VehicleIdentity.of(vehicle_from_dict(changed)).params_json.count(key) == 1
    assert len(seen) == 4


def test_a_damaged_record_is_a_config_error() -> None:
    data = identity.to_metadata(load_vehicle(default_vehicle_path()))
    with pytest.raises(ConfigError, match="rec.mcap: hev_em.vehicle is damaged"):
        identity.from_metadata({**data, "params_json": data["params_json"][:-1]}, "rec.mcap")
    with pytest.raises(ConfigError, match="format"):
        identity.from_metadata({**data, "format": "99"}, "rec.mcap")
