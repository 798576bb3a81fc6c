"""ROS 2 message types for MCAP from the installed ``.msg`` files, no rclpy: ``ros2msg``
schema text, field definitions and CDR encoding, parsed and built by rosbags' typesys.
"""

from __future__ import annotations

import functools
import os
import re
import struct
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.interfaces.typing import Fielddefs, Typesdict
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

DELIMITER = "=" * 80
# numpy dtypes of the ROS primitive types (CDR scalars and strings); other types are messages.
_NUMERIC = [f"{sign}int{bits}" for sign in ("", "u") for bits in (8, 16, 32, 64)]
DTYPES: dict[str, Any] = {name: np.dtype(name).type for name in [*_NUMERIC, "float32", "float64"]}
DTYPES.update(bool=np.bool_, byte=np.uint8, char=np.int8, string=np.str_, wstring=np.str_)
_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_NAME_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
_MSG_DEFS = Path(__file__).resolve().parents[2] / "msg_defs"  # a checkout's own interfaces


class SchemaError(LookupError):
    """A type name is malformed, or its definition cannot be found, read or parsed."""


def nested_type(desc: Any) -> str | None:
    """The message type a rosbags field definition holds (itself or as the items of an array
    or sequence); None for a primitive or an array of primitives."""
    kind, spec = desc
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        kind, spec = spec[0]
    return spec if kind == Nodetype.NAME else None


def full_type_name(type_name: str) -> str:
    """The canonical spelling ``pkg/msg/Type`` of ``"pkg/msg/Type"`` or ``"pkg/Type"``."""
    match = _TYPE_NAME_RE.match(type_name.strip())
    if match is None:
        raise SchemaError(
            f"not a ROS message type name: {type_name!r} (expected 'pkg/msg/Type' or 'pkg/Type')"
        )
    pkg, interface, name = match.groups()
    return f"{pkg}/{interface or 'msg'}/{name}"


def default_search_path() -> list[Path]:
    """Share roots (``<root>/<pkg>/msg/Type.msg``): each ``$AMENT_PREFIX_PATH`` prefix (what the
    ament index searches), then the venv and interpreter prefix, where the ROS wheels install."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes += [os.environ.get("VIRTUAL_ENV", ""), sys.prefix]
    return list(dict.fromkeys(Path(p) / "share" for p in prefixes if p))


def find_msg_file(type_name: str, search_path: Sequence[Path] = ()) -> Path:
    """Path of the ``.msg`` file of ``type_name``: ``search_path`` (share roots) first, then
    :func:`default_search_path`, then a checkout's ``msg_defs/msg`` for ``hev_em_msgs``."""
    pkg, interface, name = full_type_name(type_name).split("/")
    roots = [*search_path, *default_search_path()]
    tried = [Path(root) / pkg / interface / f"{name}.msg" for root in roots]
    if pkg == "hev_em_msgs" and (_MSG_DEFS / "package.xml").is_file():
        tried.append(_MSG_DEFS / interface / f"{name}.msg")
    for path in tried:
        if path.is_file():
            return path
    shown = ", ".join(str(p) for p in tried[:6]) + (" ..." if len(tried) > 6 else "")
    raise SchemaError(
        f"no .msg definition for {type_name} (looked in: {shown}); "
        "source env.sh so that the installed interface packages are on AMENT_PREFIX_PATH"
    )


@functools.lru_cache(maxsize=256)
def msg_text(type_name: str, search_path: tuple[Path, ...] = ()) -> str:
    """The verbatim ``.msg`` text of one type (comments included)."""
    path = find_msg_file(type_name, search_path)
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SchemaError(f"cannot read {path}: {exc}") from exc


@functools.lru_cache(maxsize=256)
def _types(text: str, type_name: str) -> Typesdict:
    """rosbags' definitions of every type a ``ros2msg`` text defines (cached: parsing takes ms)."""
    try:
        return get_types_from_msg(text, type_name)
    except TypesysError as exc:
        where = "; ".join(str(exc).splitlines()[2:])[:200]
        raise SchemaError(f"cannot parse the definition of {type_name} ({where})") from None


def parse_schema_text(type_name: str, text: str) -> dict[str, Fielddefs]:
    """rosbags' field definitions of every type in a concatenated ``ros2msg`` text, in order,
    keyed by full type name (nested types as full names; constants are not fields).

    The first block is ``type_name`` itself; each later block names itself on a ``MSG:`` line
    (either spelling). Used on schemas read from a bag, which may differ from local files.
    """
    return {name: fields for name, (_, fields) in _types(text, full_type_name(type_name)).items()}


def parse_fields(type_name: str, search_path: Sequence[Path] = ()) -> Fielddefs:
    """The field definitions of a message type as its local ``.msg`` file has them."""
    name = full_type_name(type_name)
    return parse_schema_text(name, msg_text(name, tuple(search_path)))[name]


def schema_text(
    type_name: str, search_path: Sequence[Path] = (), *, full_names: bool = False
) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` (cached), as rosbag2's
    ``LocalMessageDefinitionSource`` writes it (docs/bag_format.md): the type's ``.msg`` text,
    then each transitive dependency once, depth first, sorted as the ``.msg`` spells it."""
    return _schema_text_cached(full_type_name(type_name), tuple(search_path), full_names)


@functools.lru_cache(maxsize=256)
def _schema_text_cached(type_name: str, search_path: tuple[Path, ...], full_names: bool) -> str:
    seen: set[str] = set()  # each type is appended once, so a cycle of types ends too

    def append(name: str) -> str:
        parts = [msg_text(name, search_path)]
        refs = {ref for _, desc in parse_fields(name, search_path) if (ref := nested_type(desc))}
        # rosbag2 sorts them as a std::set of pkg/Type names (refs are full pkg/msg/Type names)
        for short, dep in sorted((ref.replace("/msg/", "/"), ref) for ref in refs - seen):
            if dep in seen:  # met deeper inside an earlier dependency
                continue
            seen.add(dep)
            parts.append(f"\n{DELIMITER}\nMSG: {dep if full_names else short}\n")
            parts.append(append(dep))
        return "".join(parts)

    return append(type_name)


@functools.lru_cache(maxsize=64)
def typestore(type_name: str, text: str) -> Typestore:
    """A rosbags typestore holding ``type_name`` and its dependencies as ``text`` defines them."""
    store = get_typestore(Stores.EMPTY)  # builtin_interfaces Time and Duration
    store.register(_types(text, type_name))
    return store


def type_description_hash(type_name: str, search_path: Sequence[Path] = ()) -> str:
    """The ``RIHS01_...`` type hash (REP 2011, as rosidl generates it), ``""`` if not found.

    rosbags computes it from the definition; rosbag2 stores it as channel metadata
    ``topic_type_hash`` and in metadata.yaml ``type_description_hash``.
    """
    name = full_type_name(type_name)
    try:
        return typestore(name, schema_text(name, search_path, full_names=True)).hash_rihs01(name)
    except SchemaError:
        return ""


def clear_caches() -> None:
    """Forget cached files and texts (after .msg files changed, e.g. in tests)."""
    for cached in (msg_text, _types, _schema_text_cached):
        cached.cache_clear()


def encode(type_name: str, text: str, values: Any, topic: str) -> bytes:
    """CDR bytes (little endian, with encapsulation header) of ``values`` as a ``type_name``
    that ``text`` defines, by rosbags' dataclass and serializer of that definition, so the bytes
    follow the schema the bag stores. An unknown name, a wrong type or a value out of range is
    a ValueError naming ``topic`` and the field path; a field left out takes its ROS default (0,
    "", False, empty sequence, a default nested message), as a default-constructed rclpy
    message has."""
    store = typestore(type_name, text)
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
