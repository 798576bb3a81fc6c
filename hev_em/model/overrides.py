"""A vehicle with some of its parameters changed: a load, an aged battery, a sweep's value.

Keys are dotted paths into the vehicle file (``chassis.mass_kg``, ``battery.eta_bat``); the
result is validated as a file would be, so an override that makes no car is refused with the
key named, and the original is never changed (the parameters are frozen).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hev_em.model.params import ConfigError, VehicleParams, vehicle_from_dict


def with_overrides(
    vehicle: VehicleParams, overrides: Mapping[str, Any], name: str | None = None
) -> VehicleParams:
    """``vehicle`` with each ``key: value`` set (ConfigError names an unknown or bad key)."""
    data = vehicle.model_dump()
    for key, value in overrides.items():
        *path, leaf = key.split(".")
        node: Any = data
        for part in path:
            node = node.get(part) if isinstance(node, dict) else None
            if node is None:
                raise ConfigError(f"override '{key}': {vehicle.name} has no section '{part}'")
        if not isinstance(node, dict) or leaf not in node:
            raise ConfigError(f"override '{key}': {vehicle.name} has no key '{leaf}'")
        node[leaf] = value
    if name is not None:
        data["name"] = name
    return vehicle_from_dict(data, f"{vehicle.name} with {', '.join(overrides) or 'no change'}")


def get_value(vehicle: VehicleParams, key: str) -> Any:
    """The value at a dotted key (ConfigError if there is none)."""
    node: Any = vehicle.model_dump()
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(f"key '{key}': {vehicle.name} has no '{part}'")
        node = node[part]
    return node
