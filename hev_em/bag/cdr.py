"""CDR encoding of nested dicts with rosbags' typesys, from a ``ros2msg`` schema text.

rosbags builds one dataclass per message type and its serializer from the schema, so the bytes
follow the schema the bag stores. A dict is checked against the fields first: an unknown name
is an error naming it and the field path; a field left out takes its ROS default (0, "",
False, empty sequence, a default nested message), as a default-constructed rclpy message has.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.serde import SerdeError
from rosbags.typesys.store import Typestore

from hev_em.bag.schema import DTYPES


def encode(store: Typestore, type_name: str, values: Any, topic: str) -> bytes:
    """CDR bytes (little endian, with encapsulation header) of ``values`` as a ``type_name``;
    a ValueError naming ``topic`` for values that do not fit (unknown field, type or range)."""
    try:
        message = _build(store, type_name, values, type_name)
        return bytes(store.serialize_cdr(message, type_name, little_endian=True))
    except (SerdeError, struct.error, TypeError, ValueError, OverflowError, AttributeError) as exc:
        raise ValueError(f"cannot encode a {type_name} for {topic}: {exc}") from None


def _build(store: Typestore, type_name: str, values: Any, where: str) -> Any:
    """The rosbags message object of ``values``; unknown names fail here with their path."""
    if not isinstance(values, Mapping):
        raise ValueError(f"{where}: expected a dict for a {type_name}, got {type(values)}")
    fields = store.fielddefs[type_name][1]
    names = [name for name, _desc in fields]
    unknown = sorted(str(key) for key in set(values) - set(names))
    if unknown:
        raise ValueError(
            f"{where}: {type_name} has no field(s) {', '.join(unknown)}; "
            f"fields are {', '.join(names)}"
        )
    kwargs = {
        name: _value(store, desc, values.get(name), f"{where}.{name}") for name, desc in fields
    }
    return store.types[type_name](**kwargs)


def _value(store: Typestore, desc: Any, value: Any, where: str) -> Any:
    kind, spec = desc
    if kind == Nodetype.NAME:
        return _build(store, spec, {} if value is None else value, where)
    if kind == Nodetype.BASE:
        return _scalar(spec[0], value)
    (item_kind, item_spec), size = spec
    if value is None:
        value = [] if kind == Nodetype.SEQUENCE else [None] * size
    if isinstance(value, (Mapping, str, bytes)):
        raise ValueError(f"{where}: expected a list, got {type(value)}")
    items = [_value(store, spec[0], v, f"{where}[{i}]") for i, v in enumerate(value)]
    if item_kind == Nodetype.NAME or item_spec[0] in ("string", "wstring"):
        return items
    try:
        return np.asarray(items, dtype=DTYPES[item_spec[0]])
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def _scalar(base: str, value: Any) -> Any:
    """A primitive value as rosbags packs it (``byte`` is signed there, ``char`` unsigned)."""
    if value is None:
        return "" if base in ("string", "wstring") else False if base == "bool" else 0
    if base == "byte" and isinstance(value, int) and 128 <= value <= 255:
        return value - 256
    if base == "char" and isinstance(value, int) and -128 <= value < 0:
        return value + 256
    return value
