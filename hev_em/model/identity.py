"""A vehicle's identity, so that a recording says which vehicle made it.

The identity is the validated parameters, not the file: the canonical form is
``VehicleParams`` as a plain dict (every field, defaults included, floats as floats), JSON
with sorted keys and no spaces, and its sha256. Two files that differ only in comments,
key order or ``1200`` vs ``1200.0`` are the same vehicle; a change of any value is another.
The offline recorder (hev_em.analysis.recording) and mcap_logger_node both write
:func:`to_metadata` as the MCAP metadata record :data:`METADATA_NAME`, and `hev-em compare`
rebuilds the exact vehicle from it with :func:`from_metadata` (docs/bag_format.md).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass

from pydantic import BaseModel

from hev_em.model.params import (
    ConfigError,
    EngineParams,
    StrategyParams,
    TransmissionParams,
    VehicleParams,
    vehicle_from_dict,
)

#: Name of the MCAP metadata record (and prefix of metadata.yaml's custom_data keys).
METADATA_NAME = "hev_em.vehicle"
#: Version of the record's layout; a reader refuses another.
FORMAT = "1"
#: Hex digits of the hash shown to a user.
SHORT = 12


#: Keys added after the first recordings, left out of the canonical form while they hold
#: their default (the paper's idealisation), so a vehicle that does not use them keeps the
#: identity it was recorded with (docs/idealisations.md): section ("" the top level) ->
#: its model and keys; OMITTED_AT_DEFAULT lists them as (section, key, default).
_ADDED_KEYS: dict[str, tuple[type[BaseModel], tuple[str, ...]]] = {
    "": (VehicleParams, ("layout",)),
    "engine": (EngineParams, ("drag_when_off", "start_fuel_g", "min_on_s", "min_off_s")),
    "transmission": (TransmissionParams, ("efficiency",)),
    "strategy": (
        StrategyParams,
        ("start_share", "start_horizon_s") + ("api_pot_share", "api_band_soe", "api_band_tol"),
    ),
}
OMITTED_AT_DEFAULT: tuple[tuple[str, str, object], ...] = tuple(
    (section, key, model.model_fields[key].default)
    for section, (model, keys) in _ADDED_KEYS.items()
    for key in keys
)


def _omit_defaults(data: dict[str, object]) -> None:
    for section, key, default in OMITTED_AT_DEFAULT:
        node = data.get(section) if section else data
        if isinstance(node, dict) and key in node and node[key] == default:
            del node[key]


def canonical_json(vehicle: VehicleParams) -> str:
    """The vehicle's parameters as canonical JSON: what the hash is taken over."""
    data = vehicle.model_dump(mode="json")
    _omit_defaults(data)
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class VehicleIdentity:
    """Name and hash of one vehicle, and the canonical JSON the hash is taken over."""

    name: str
    sha256: str
    params_json: str

    @classmethod
    def of(cls, vehicle: VehicleParams) -> VehicleIdentity:
        text = canonical_json(vehicle)
        return cls(vehicle.name, _sha256(text), text)

    def label(self) -> str:
        """How a user sees it: ``name (short hash)``."""
        return f"{self.name} ({self.sha256[:SHORT]})"


def to_metadata(vehicle: VehicleParams, source: str = "") -> dict[str, str]:
    """The metadata record of a vehicle (all values strings, as MCAP metadata needs).

    ``source`` is the file it was loaded from, for the reader's information only.
    """
    ident = VehicleIdentity.of(vehicle)
    data = {
        "format": FORMAT,
        "name": ident.name,
        "sha256": ident.sha256,
        "params_json": ident.params_json,
    }
    if source:
        data["source"] = source
    return data


def from_metadata(data: Mapping[str, str], where: str) -> tuple[VehicleParams, VehicleIdentity]:
    """The vehicle a metadata record holds, and its recorded identity.

    The hash is checked against the recorded JSON (a damaged record is a ConfigError naming
    ``where``), and the JSON is validated as a vehicle file is.
    """
    fmt = data.get("format")
    if fmt != FORMAT:
        raise ConfigError(f"{where}: {METADATA_NAME} format {fmt!r}, expected {FORMAT!r}")
    text, sha = data.get("params_json", ""), data.get("sha256", "")
    if _sha256(text) != sha:
        raise ConfigError(f"{where}: {METADATA_NAME} is damaged (its sha256 does not match)")
    try:
        parsed = json.loads(text)
    except ValueError as exc:
        raise ConfigError(f"{where}: {METADATA_NAME} params_json is not JSON ({exc})") from None
    vehicle = vehicle_from_dict(parsed, f"{where}: {METADATA_NAME}")
    return vehicle, VehicleIdentity(data.get("name", vehicle.name), sha, text)
