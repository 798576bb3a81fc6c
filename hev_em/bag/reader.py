"""Read rosbag2 MCAP bags (a ``.mcap`` file or a bag directory), including crashed recordings.

Each file is walked by :class:`hev_em.bag.mcap_file.McapFile`; messages decode with
``mcap_ros2``'s decoder factory, and field types come from the schema the bag stores.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mcap.records import Channel, Message, Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.interfaces import Nodetype

from hev_em.bag.mcap_file import BagError, McapFile, bag_files
from hev_em.bag.schema import DTYPES, nested_type, parse_schema_text

# Types mcap_ros2 decodes without a definition in the schema text.
_BUILTIN_TYPES = frozenset({"builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"})
__all__ = ["BagError", "BagMessage", "BagReader", "RawMessage"]


class BagMessage(NamedTuple):
    """One decoded message: ``msg`` has attribute access (mcap_ros2's decoded object)."""

    topic: str
    type_name: str
    log_time_ns: int
    msg: Any


class RawMessage(NamedTuple):
    """One message as its CDR bytes, e.g. for replay with a raw publisher."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes


class BagReader:
    """A rosbag2 MCAP bag: a ``.mcap`` file or a bag directory (several files in order).

    Opening walks every file (schemas, channels, counts); messages are read on demand.
    ``truncated`` is True when some file had no valid footer, ``problems`` says where each
    stopped, and ``message_count`` counts what is recoverable.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.files, self.metadata = bag_files(self.path)
        self._files = [McapFile(f) for f in self.files]
        self._decoders: dict[tuple[str, bytes], Any] = {}
        self._fields: dict[str, dict[str, dict[str, Any]]] = {}  # type -> type -> fields
        self._topics: dict[str, str] = {}
        self._qos: dict[str, str] = {}
        self._counts: dict[str, int] = {}
        self._schema_text: dict[str, str] = {}
        for mf in self._files:
            for channel in mf.channels.values():
                schema = self._check_channel(mf, channel)
                topic = channel.topic
                self._topics[topic] = schema.name
                self._qos.setdefault(topic, channel.metadata.get("offered_qos_profiles", ""))
                self._schema_text.setdefault(schema.name, schema.data.decode("utf-8", "replace"))
                self._counts[topic] = self._counts.get(topic, 0) + mf.counts[channel.id]
        self.message_count = sum(self._counts.values())  # all recoverable messages
        self.truncated = any(mf.truncated for mf in self._files)
        self.problems = [f"{mf.path}: {mf.problem}" for mf in self._files if mf.problem]
        times = [t for mf in self._files for t in mf.times or ()]
        self.start_time_ns = min(times) if times else None
        self.end_time_ns = max(times) if times else None

    def _check_channel(self, mf: McapFile, channel: Channel) -> Schema:
        """The channel's schema, if it is ros2msg, parses, is complete and keeps the topic type."""
        where = f"{mf.path}: topic {channel.topic}"
        schema = mf.schemas.get(channel.schema_id)
        if channel.message_encoding != "cdr":
            problem = f"message encoding {channel.message_encoding!r}, expected 'cdr'"
        elif schema is None:
            problem = f"no schema (schema id {channel.schema_id} not in file)"
        elif schema.encoding != "ros2msg":
            problem = f"schema encoding {schema.encoding!r} of {schema.name} is not supported"
        elif self._topics.get(channel.topic, schema.name) != schema.name:
            problem = f"type {schema.name} here, {self._topics[channel.topic]} in an earlier file"
        else:
            self._decoder(mf.path, schema)  # parse now: a bad schema fails at open
            return schema
        raise BagError(f"{where}: {problem}")

    def _decoder(self, path: Path, schema: Schema) -> Any:
        """mcap_ros2's decoder of a schema, made once. Its fields are parsed with it: every
        nested type must be defined in the schema, since mcap_ros2 would only fail decoding."""
        key = (schema.name, schema.data)
        if key in self._decoders:
            return self._decoders[key]
        try:
            parsed = parse_schema_text(schema.name, schema.data.decode("utf-8", "replace"))
            decoder = DecoderFactory().decoder_for("cdr", schema)  # a ros2msg schema: not None
        except Exception as exc:  # SchemaError; the vendored rosidl parser raises many types
            raise BagError(f"{path}: schema of {schema.name} cannot be parsed: {exc}") from None
        for type_name, fields in parsed.items():
            for name, desc in fields:
                if nested_type(desc) not in {None, *parsed, *_BUILTIN_TYPES}:
                    raise BagError(
                        f"{path}: schema of {schema.name} lacks the definition of "
                        f"{nested_type(desc)} (field {name} of {type_name})"
                    )
        self._fields.setdefault(schema.name, {name: dict(f) for name, f in parsed.items()})
        self._decoders[key] = decoder
        return decoder

    def topics(self) -> dict[str, str]:
        """Topic -> message type name (``pkg/msg/Type``)."""
        return dict(self._topics)

    def counts(self) -> dict[str, int]:
        """Topic -> number of (recoverable) messages."""
        return dict(self._counts)

    def qos_profiles(self, topic: str) -> str:
        """The topic's ``offered_qos_profiles`` channel metadata (rosbag2 YAML string)."""
        self._require_topic(topic)
        return self._qos[topic]

    def schema_text(self, type_name: str) -> str:
        """The ``ros2msg`` schema text of a type as stored in the bag."""
        if type_name not in self._schema_text:
            raise BagError(f"{self.path}: no schema for {type_name}")
        return self._schema_text[type_name]

    def mcap_metadata(self) -> dict[str, dict[str, str]]:
        """The MCAP metadata records by name (the first of each name, files in order), as far
        as a crashed bag holds them. (``metadata`` is metadata.yaml's bagfile information.)"""
        out: dict[str, dict[str, str]] = {}
        for mf in self._files:
            out.update({k: v for k, v in mf.metadata.items() if k not in out})
        return out

    def _require_topic(self, topic: str) -> None:
        if topic not in self._topics:
            known = ", ".join(sorted(self._topics)) or "none"
            raise BagError(f"{self.path}: no topic {topic} in the bag (topics: {known})")

    def _iter(self, topics: Iterable[str] | None) -> Iterator[tuple[McapFile, Channel, Message]]:
        chosen = None if topics is None else {topics} if isinstance(topics, str) else set(topics)
        for topic in chosen or ():
            self._require_topic(topic)
        for mf in self._files:
            for record in mf.records():  # a truncated file stops where the walk at open did
                if isinstance(record, Message):
                    channel = mf.channels[record.channel_id]  # checked by the walk at open
                    if chosen is None or channel.topic in chosen:
                        yield mf, channel, record

    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """(topic, type, log_time_ns, CDR bytes) in file order, optionally for some topics."""
        for _mf, channel, msg in self._iter(topics):
            yield RawMessage(channel.topic, self._topics[channel.topic], msg.log_time, msg.data)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """(topic, type, log_time_ns, decoded message) in file order."""
        for mf, channel, msg in self._iter(topics):
            schema = mf.schemas[channel.schema_id]
            try:
                decoded = self._decoder(mf.path, schema)(msg.data)
            except Exception as exc:  # struct.error, IndexError, UnicodeDecodeError, ...
                raise BagError(
                    f"{mf.path}: a {schema.name} message on {channel.topic} at t={msg.log_time} "
                    f"ns does not decode with its schema ({type(exc).__name__}: {exc})"
                ) from None
            yield BagMessage(channel.topic, schema.name, msg.log_time, decoded)

    def verify(self) -> int:
        """Read every byte and decode every message; returns the count, or raises BagError."""
        return sum(1 for _ in self.messages())

    def _leaf(self, type_name: str, path: str) -> Any:
        """The field at a dotted path, descending through nested (non-array) messages."""
        current, parts = type_name, path.split(".")
        for i, part in enumerate(parts):
            fields = self._fields[type_name].get(current, {})
            if part not in fields:
                known = ", ".join(fields) or "?"
                raise BagError(
                    f"{self.path}: {type_name} has no field {path!r} ({current} fields: {known})"
                )
            kind, current = fields[part]
            if i < len(parts) - 1 and kind != Nodetype.NAME:
                raise BagError(f"{self.path}: {type_name}.{path}: cannot descend into {part}")
        return fields[part]

    def to_arrays(self, topic: str, fields: Sequence[str]) -> dict[str, np.ndarray]:
        """Numpy arrays of the given (dotted) fields of a topic, plus ``log_time_ns``: scalar
        numeric and bool fields in their ROS dtype, strings ``str``, arrays and nested messages
        as object arrays."""
        self._require_topic(topic)
        leaves = {name: self._leaf(self._topics[topic], name) for name in fields}
        columns: dict[str, list[Any]] = {name: [] for name in fields}
        times: list[int] = []
        for record in self.messages([topic]):
            times.append(record.log_time_ns)
            for name, column in columns.items():
                value = record.msg
                for part in name.split("."):
                    value = getattr(value, part)
                column.append(value)
        out: dict[str, np.ndarray] = {"log_time_ns": np.asarray(times, dtype=np.int64)}
        for name, values in columns.items():
            kind, spec = leaves[name]
            if kind == Nodetype.BASE:
                out[name] = np.asarray(values, dtype=DTYPES[spec[0]])
            else:
                out[name] = np.empty(len(values), dtype=object)
                out[name][:] = values
        return out
