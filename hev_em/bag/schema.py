"""ROS 2 ``ros2msg`` schema text for MCAP, built from the installed ``.msg`` files.

rosbag2 stores, per message type, the type's own ``.msg`` text followed by every (transitive)
dependency, each after a line of 80 ``=`` and a line ``MSG: <name>``. This module builds that
text the way rosbag2's ``LocalMessageDefinitionSource`` does (so our bags carry the same bytes
as a bag recorded by ``ros2 bag record``), without importing rclpy: the writer can run offline.

rosbag2's own convention, checked against its source and tests: the ``MSG:`` line names the
dependency as the parent ``.msg`` spells it, i.e. ``MSG: std_msgs/Header`` (a type from the same
package, written bare as ``KeyValue``, becomes ``diagnostic_msgs/KeyValue``); dependencies of one
definition come in sorted order, depth first, each type once; a ``\\n`` separates a definition
from the next delimiter. ``full_names=True`` writes ``MSG: pkg/msg/Type`` instead; readers
(mcap_ros2, rosbags, Foxglove) accept both forms.
"""

from __future__ import annotations

import functools
import json
import os
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import TypesysError, get_types_from_msg

SCHEMA_ENCODING = "ros2msg"
DELIMITER = "=" * 80

# Types with a CDR encoding of their own; everything else names a message.
PRIMITIVE_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_NAME_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")

# The repository checkout this file lives in (if it is one), for the msg_defs fallback.
_REPO_ROOT = Path(__file__).resolve().parents[2]


class SchemaError(LookupError):
    """A message type name is malformed, or its ``.msg`` definition cannot be found or read."""


@dataclass(frozen=True)
class MsgField:
    """One field of a ``.msg`` definition (constants are not fields)."""

    name: str
    base_type: str  # a primitive name, or a full message type name "pkg/msg/Type"
    is_array: bool = False
    array_size: int | None = None  # fixed size, or the upper bound when is_upper_bound
    is_upper_bound: bool = False

    @property
    def is_primitive(self) -> bool:
        """True for a builtin type (CDR scalar or string), False for a nested message."""
        return self.base_type in PRIMITIVE_TYPES


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``"pkg/msg/Type"`` or ``"pkg/Type"`` -> ``("pkg", "msg", "Type")``."""
    match = _TYPE_NAME_RE.match(type_name.strip())
    if match is None:
        raise SchemaError(
            f"not a ROS message type name: {type_name!r} (expected 'pkg/msg/Type' or 'pkg/Type')"
        )
    pkg, interface, name = match.groups()
    return pkg, interface or "msg", name


def full_type_name(type_name: str) -> str:
    """The canonical ``pkg/msg/Type`` spelling of a type name."""
    pkg, interface, name = split_type_name(type_name)
    return f"{pkg}/{interface}/{name}"


def default_search_path() -> list[Path]:
    """Share-like roots (each holding ``<pkg>/msg/Type.msg``) tried when the ament index fails.

    Order: ``$AMENT_PREFIX_PATH`` prefixes, the active venv and interpreter prefix (the ROS
    wheels install ``share/<pkg>/msg`` there), and the repo's built ``install/`` tree.
    """
    roots: list[Path] = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            roots.append(Path(prefix) / "share")
    venv = os.environ.get("VIRTUAL_ENV")
    if venv:
        roots.append(Path(venv) / "share")
    roots.append(Path(sys.prefix) / "share")
    install = _REPO_ROOT / "install"
    if install.is_dir():
        roots.extend(sorted(p / "share" for p in install.iterdir() if (p / "share").is_dir()))
    unique: list[Path] = []
    for root in roots:
        if root not in unique:
            unique.append(root)
    return unique


def _repo_msg_dir(pkg: str) -> Path | None:
    """The source ``msg/`` dir of an interface package in this repo (hev_em_msgs: msg_defs/)."""
    if pkg == "hev_em_msgs":
        candidate = _REPO_ROOT / "msg_defs" / "msg"
        if (_REPO_ROOT / "msg_defs" / "package.xml").is_file() and candidate.is_dir():
            return candidate
    return None


def _ament_share(pkg: str) -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(pkg))
    except Exception:  # PackageNotFoundError, or a ValueError without AMENT_PREFIX_PATH
        return None


def _candidate_files(
    pkg: str, interface: str, name: str, search_path: Sequence[Path] | None
) -> list[Path]:
    files: list[Path] = []
    if search_path is not None:
        files.extend(Path(root) / pkg / interface / f"{name}.msg" for root in search_path)
    share = _ament_share(pkg)
    if share is not None:
        files.append(share / interface / f"{name}.msg")
    files.extend(root / pkg / interface / f"{name}.msg" for root in default_search_path())
    repo_dir = _repo_msg_dir(pkg)
    if repo_dir is not None and interface == "msg":
        files.append(repo_dir / f"{name}.msg")
    return files


@functools.lru_cache(maxsize=256)
def _find_msg_file_cached(type_name: str, search_path: tuple[Path, ...] | None) -> Path:
    pkg, interface, name = split_type_name(type_name)
    tried = _candidate_files(pkg, interface, name, search_path)
    for path in tried:
        if path.is_file():
            return path
    shown = ", ".join(str(p) for p in tried[:6]) + (" ..." if len(tried) > 6 else "")
    raise SchemaError(
        f"no .msg definition for {type_name} (looked in: {shown}); "
        "source env.sh so that the ament index finds the installed interface packages"
    )


def find_msg_file(type_name: str, search_path: Sequence[Path] | None = None) -> Path:
    """Path of the ``.msg`` file of ``type_name``.

    ``search_path`` (share-like roots) is tried first, then the ament index, then
    :func:`default_search_path`, then the repo's ``msg_defs/msg`` for ``hev_em_msgs``.
    """
    key = tuple(Path(p) for p in search_path) if search_path is not None else None
    return _find_msg_file_cached(full_type_name(type_name), key)


@functools.lru_cache(maxsize=256)
def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SchemaError(f"cannot read {path}: {exc}") from exc


def msg_text(type_name: str, search_path: Sequence[Path] | None = None) -> str:
    """The verbatim ``.msg`` text of one type (comments included)."""
    return _read_text(find_msg_file(type_name, search_path))


def _parse(text: str, type_name: str) -> dict[str, list[MsgField]]:
    """Fields of every type a ``ros2msg`` text defines (rosbags' parser), by full type name."""
    try:
        types = get_types_from_msg(text, type_name)
    except TypesysError as exc:
        where = "; ".join(str(exc).splitlines()[2:])[:200]
        raise SchemaError(f"cannot parse the definition of {type_name} ({where})") from None
    return {name: [_field(*f) for f in fields] for name, (_consts, fields) in types.items()}


def _field(name: str, desc: Any) -> MsgField:
    kind, spec = desc
    if kind == Nodetype.BASE:
        return MsgField(name, spec[0])
    if kind == Nodetype.NAME:
        return MsgField(name, spec)
    (item_kind, item_spec), size = spec
    base = item_spec[0] if item_kind == Nodetype.BASE else item_spec
    bounded = kind == Nodetype.SEQUENCE and size > 0
    return MsgField(name, base, True, size if size else None, bounded)


def parse_fields(type_name: str, search_path: Sequence[Path] | None = None) -> list[MsgField]:
    """The fields of a message type, in order, with nested types as full names."""
    return list(_parse_fields_cached(full_type_name(type_name), _key(search_path)))


def _key(search_path: Sequence[Path] | None) -> tuple[Path, ...] | None:
    return tuple(Path(p) for p in search_path) if search_path is not None else None


@functools.lru_cache(maxsize=256)
def _parse_fields_cached(
    type_name: str, search_path: tuple[Path, ...] | None
) -> tuple[MsgField, ...]:
    return tuple(_parse(msg_text(type_name, search_path), type_name)[type_name])


def parse_schema_text(type_name: str, text: str) -> dict[str, list[MsgField]]:
    """Field lists of every type in a concatenated ``ros2msg`` text, keyed by full type name.

    The first block is ``type_name`` itself; each later block names itself on a ``MSG:`` line
    (either spelling). Used on schemas read from a bag, which may differ from local files.
    """
    return _parse(text, full_type_name(type_name))


def _dependencies(type_name: str, search_path: tuple[Path, ...] | None) -> list[str]:
    """Full names of the message types one definition references, as rosbag2 orders them.

    rosbag2 keeps the names as the ``.msg`` spells them (``pkg/Type``) in a ``std::set``, so
    they come sorted byte-wise in that spelling.
    """
    names = {f.base_type for f in parse_fields(type_name, search_path) if not f.is_primitive}
    return sorted(names, key=_short_name)


def _short_name(type_name: str) -> str:
    pkg, _interface, name = split_type_name(type_name)
    return f"{pkg}/{name}"


def schema_text(
    type_name: str, search_path: Sequence[Path] | None = None, *, full_names: bool = False
) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` (cached), as rosbag2 writes it."""
    return _schema_text_cached(full_type_name(type_name), _key(search_path), full_names)


@functools.lru_cache(maxsize=256)
def _schema_text_cached(
    type_name: str, search_path: tuple[Path, ...] | None, full_names: bool
) -> str:
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth > 50:
            raise SchemaError(f"{type_name}: dependency chain deeper than 50 (a cycle?)")
        parts = [msg_text(name, search_path)]
        for canonical in _dependencies(name, search_path):
            if canonical in seen:
                continue
            seen.add(canonical)
            label = canonical if full_names else _short_name(canonical)
            parts.append(f"\n{DELIMITER}\nMSG: {label}\n")
            parts.append(append(canonical, depth + 1))
        return "".join(parts)

    return append(type_name, 0)


def dependency_names(type_name: str, search_path: Sequence[Path] | None = None) -> list[str]:
    """Full names of all transitive dependencies, in the order the schema text lists them."""
    text = schema_text(type_name, search_path, full_names=True)
    return re.findall(r"^MSG: (\S+)$", text, flags=re.MULTILINE)


@functools.lru_cache(maxsize=256)
def _type_hash_cached(type_name: str, search_path: tuple[Path, ...] | None) -> str:
    try:
        msg_file = find_msg_file(type_name, search_path)
    except SchemaError:
        return ""
    json_file = msg_file.with_suffix(".json")
    try:
        data = json.loads(json_file.read_text(encoding="utf-8"))
        for entry in data.get("type_hashes", []):
            if entry.get("type_name") == type_name:
                return str(entry.get("hash_string", ""))
    except (OSError, ValueError, AttributeError):
        pass
    return ""


def type_description_hash(type_name: str, search_path: Sequence[Path] | None = None) -> str:
    """The ``RIHS01_...`` type hash rosidl generated for the type, or ``""`` if unavailable.

    Read from the ``<Type>.json`` that rosidl installs next to ``<Type>.msg``; rosbag2 stores it
    as channel metadata ``topic_type_hash`` and in metadata.yaml ``type_description_hash``.
    """
    return _type_hash_cached(full_type_name(type_name), _key(search_path))


def clear_caches() -> None:
    """Forget cached files and texts (after .msg files changed, e.g. in tests)."""
    for cached in (
        _find_msg_file_cached,
        _read_text,
        _parse_fields_cached,
        _schema_text_cached,
        _type_hash_cached,
    ):
        cached.cache_clear()


__all__ = [
    "DELIMITER",
    "PRIMITIVE_TYPES",
    "SCHEMA_ENCODING",
    "MsgField",
    "SchemaError",
    "clear_caches",
    "default_search_path",
    "dependency_names",
    "find_msg_file",
    "full_type_name",
    "msg_text",
    "parse_fields",
    "parse_schema_text",
    "schema_text",
    "split_type_name",
    "type_description_hash",
]
