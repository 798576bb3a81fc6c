"""Helpers for the bag tests (imported by name; test/bag is on sys.path under pytest)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype

from hev_em.bag import BagWriter
from hev_em.bag.schema import parse_fields

HEV_TYPES = (
    "hev_em_msgs/msg/DriveDemand",
    "hev_em_msgs/msg/StorageState",
    "hev_em_msgs/msg/EmCommand",
    "hev_em_msgs/msg/PlantState",
)
ALL_TYPES = (*HEV_TYPES, "rosgraph_msgs/msg/Clock", "diagnostic_msgs/msg/DiagnosticArray")
TOPICS = {
    "/hev/drive_demand": "hev_em_msgs/msg/DriveDemand",
    "/hev/battery": "hev_em_msgs/msg/StorageState",
    "/hev/em_command": "hev_em_msgs/msg/EmCommand",
    "/hev/plant_state": "hev_em_msgs/msg/PlantState",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}

_INT_RANGES = {
    "byte": 256,
    "char": 128,
    "int8": 128,
    "uint8": 256,
    "int16": 30000,
    "uint16": 60000,
    "int32": 2**31 - 1,
    "uint32": 2**32 - 1,
    "int64": 2**62,
    "uint64": 2**63,
}


def sample_dict(type_name: str, k: int, depth: int = 0) -> dict[str, Any]:
    """Every field of ``type_name`` set to a value that depends on ``k`` (exact in binary)."""
    out: dict[str, Any] = {}
    for i, (name, (kind, spec)) in enumerate(parse_fields(type_name)):
        seed = k * 7 + i
        is_array = kind in (Nodetype.ARRAY, Nodetype.SEQUENCE)
        item_kind, item_spec = spec[0] if is_array else (kind, spec)
        if item_kind == Nodetype.BASE:
            base = item_spec[0]
            value: Any
            if base in ("float32", "float64"):
                value = seed * 0.25 - 3.5
            elif base == "bool":
                value = seed % 2 == 0
            elif base == "string":
                value = f"{name}-{k}"
            else:
                value = seed % _INT_RANGES[base]
            out[name] = [value, value] if is_array else value
        elif is_array:
            out[name] = [sample_dict(item_spec, k + j, depth + 1) for j in range(2)]
        else:
            out[name] = sample_dict(item_spec, k, depth + 1)
    if type_name == "builtin_interfaces/msg/Time":
        out["nanosec"] = (k * 1_000_003) % 1_000_000_000
    return out


def assert_matches(decoded: Any, expected: Any, where: str = "msg") -> None:
    """Decoded mcap_ros2 object (attribute access) equals a nested dict of values."""
    if isinstance(expected, dict):
        for key, value in expected.items():
            assert hasattr(decoded, key), f"{where} has no field {key}"
            assert_matches(getattr(decoded, key), value, f"{where}.{key}")
    elif isinstance(expected, list):
        assert len(decoded) == len(expected), where
        for i, (d, e) in enumerate(zip(decoded, expected, strict=True)):
            assert_matches(d, e, f"{where}[{i}]")
    else:
        assert decoded == expected, f"{where}: {decoded!r} != {expected!r}"


def write_reference(
    path: Path, n_steps: int = 200, *, directory: bool = False, **kwargs: Any
) -> list[tuple[str, int, dict[str, Any]]]:
    """A bag with every project topic at 1 kHz simulated time; returns what was written."""
    written: list[tuple[str, int, dict[str, Any]]] = []
    opener: Callable[..., BagWriter] = BagWriter.open_dir if directory else BagWriter
    with opener(path, **kwargs) as writer:
        for topic, type_name in TOPICS.items():
            writer.add_topic(topic, type_name)
        for k in range(n_steps):
            t_ns = 1_000_000_000 + k * 1_000_000
            for topic, type_name in TOPICS.items():
                if topic == "/diagnostics" and k % 50:
                    continue
                values = sample_dict(type_name, k)
                writer.write_dict(topic, values, t_ns)
                written.append((topic, t_ns, values))
    return written
