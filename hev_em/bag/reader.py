"""Read rosbag2 MCAP bags (a ``.mcap`` file or a bag directory), including crashed recordings,
through mcap's ``StreamReader(validate_crcs=True)``; messages decode with ``mcap_ros2``.
"""

from __future__ import annotations

import operator
import struct
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any, NamedTuple, cast

import numpy as np
import yaml
import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Channel, DataEnd, Footer, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.interfaces import Nodetype

from hev_em.bag.schema import DTYPES, nested_type, parse_schema_text

MAGIC = b"\x89MCAP0\r\n"
_TAIL = 9 + 20 + len(MAGIC)  # Footer record (summary_start, summary_offset_start, crc), magic
_FOOTER_START = b"\x02" + (20).to_bytes(8, "little")  # a Footer's opcode and length
# What a damaged record makes the parsers and decompressors raise (lz4: RuntimeError).
_DAMAGE = (McapError, ValueError, struct.error, RuntimeError, zstandard.ZstdError, MemoryError)
# Types mcap_ros2 decodes without a definition in the schema text.
_BUILTIN_TYPES = frozenset({"builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"})


class BagError(ValueError):
    """A bag cannot be read (or not completely); the message names the file and the problem."""


class _WholeReads:
    """Every byte asked for, or mcap's EndOfFile: a damaged length is never allocated."""

    def __init__(self, fh: IO[bytes], size: int) -> None:
        self.fh, self.size = fh, size

    def read(self, n: int = -1) -> bytes:
        left = self.size - self.fh.tell()
        if n > left:
            raise EndOfFile("file ends inside a record" if left else "file ends between records")
        return self.fh.read(n)


class _Records(StreamReader):
    """mcap's stream reader, refusing opcodes no MCAP version defines (a damaged record)."""

    def _read_record(self, opcode: int, length: int) -> McapRecord | None:
        if opcode == 0 or 0x0F < opcode < 0x80:  # 0x80..0xFF are private records, skipped
            raise McapError(f"invalid record opcode 0x{opcode:02x}")
        return super()._read_record(opcode, length)


class McapFile:
    """Header, schemas, channels, message counts, log-time range and metadata of one file,
    walked once at open. A file without a valid footer (a recorder killed with SIGKILL) is read
    up to its first cut or damaged record, so every complete chunk is recovered; in a file with
    a valid footer the same stop is corruption, a :class:`BagError` naming file and byte."""

    def __init__(self, path: Path) -> None:
        self.path, self.problem = path, cast(str | None, None)
        self.size = path.stat().st_size
        if self.size == 0:
            raise BagError(f"{path}: empty file (0 bytes), not an MCAP bag")
        self.schemas: dict[int, Schema] = {}
        self.decoders = DecoderFactory()  # mcap_ros2's, one decoder per schema id
        self.channels: dict[int, Channel] = {}
        self.counts: Counter[int] = Counter()  # messages per channel id
        self.times: tuple[int, int] | None = None  # earliest and latest log time
        self.metadata: dict[str, dict[str, str]] = {}  # MCAP metadata records, first of a name
        with self._open() as fh:
            self.truncated = not self._check_footer(fh)
        for record in self.records():
            if isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
            elif isinstance(record, Message):
                if record.channel_id not in self.channels:
                    raise self._error(f"message on unknown channel {record.channel_id}")
                self.counts[record.channel_id] += 1
                first, last = self.times or (record.log_time, record.log_time)
                self.times = (min(first, record.log_time), max(last, record.log_time))
            elif isinstance(record, Metadata):
                self.metadata.setdefault(record.name, dict(record.metadata))
        if self.truncated and self.problem is None:
            self.problem = "truncated: no valid footer (the writer did not finish the file)"

    def _open(self) -> IO[bytes]:
        try:
            return open(self.path, "rb")
        except OSError as exc:
            raise self._error(f"cannot open: {exc}") from None

    def _error(self, problem: str) -> BagError:
        return BagError(f"{self.path}: {problem}")

    def _check_footer(self, fh: IO[bytes]) -> bool:
        """True for a valid footer. Its summary adds the channels without messages (only the
        summary holds them); a summary that fails its CRC is noted as a problem."""
        if self.size < len(MAGIC) + _TAIL:
            return False
        end = fh.seek(self.size - _TAIL)
        tail = fh.read(_TAIL)
        if tail[-len(MAGIC) :] != MAGIC or tail[:9] != _FOOTER_START:
            return False
        summary_start, _summary_offset_start, summary_crc = struct.unpack_from("<QQI", tail, 9)
        if summary_start == 0:
            return True
        if not len(MAGIC) < summary_start <= end:
            return False
        fh.seek(summary_start)
        crc = zlib.crc32(tail[:25], zlib.crc32(fh.read(end - summary_start)))
        try:
            fh.seek(0)
            summary = make_reader(fh).get_summary() if summary_crc in (0, crc) else None
        except _DAMAGE:
            summary = None
        if summary is None:
            self.problem = "summary section unreadable (corrupt?); read by scanning"
        else:
            self.schemas.update(summary.schemas)
            self.channels.update(summary.channels)
        return True

    def records(self) -> Iterator[McapRecord]:
        """Records of the data section in file order, after the header was checked."""
        with self._open() as fh:
            magic = fh.read(len(MAGIC))
            if magic != MAGIC:
                if MAGIC.startswith(magic):
                    raise self._error("truncated inside the MCAP magic; nothing recoverable")
                raise self._error(f"not an MCAP file (starts with {magic[:8]!r})")
            fh.seek(0)
            stream = _Records(cast(IO[bytes], _WholeReads(fh, self.size)), validate_crcs=True)
            records = stream.records  # one generator: each access makes a new one
            try:
                header = next(records)
            except EndOfFile:
                raise self._error("truncated inside its MCAP header; nothing recoverable") from None
            except _DAMAGE as exc:
                raise self._error(f"corrupt MCAP header: {exc}") from None
            if not isinstance(header, Header):
                raise self._error(f"corrupt: first record is a {type(header).__name__}")
            if header.profile != "ros2":
                raise self._error(f"not a ROS 2 bag: MCAP profile {header.profile!r}, not 'ros2'")
            try:
                for record in records:
                    if isinstance(record, (DataEnd, Footer)):
                        return
                    yield record
            except EndOfFile as cut:
                self._stop(fh.tell(), str(cut))
            except _DAMAGE as exc:
                if isinstance(exc, CRCValidationError) and isinstance(exc.record, DataEnd):
                    raise self._error("corrupt: data section CRC mismatch") from None
                self._stop(fh.tell(), f"corrupt record: {type(exc).__name__}: {exc}")

    def _stop(self, offset: int, problem: str) -> None:
        if not self.truncated:
            raise self._error(f"corrupt: {problem} at byte {offset}")
        self.problem = f"truncated: {problem} (at byte {offset} of {self.size})"


def bag_files(path: Path) -> tuple[list[Path], dict[str, Any] | None]:
    """The .mcap files of a bag (a file, or a directory with or without metadata.yaml) and
    metadata.yaml's ``rosbag2_bagfile_information``."""
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if not path.is_dir():
        if not path.is_file():
            raise BagError(f"{path}: not a regular file")
        return [path], None
    meta_path, metadata = path / "metadata.yaml", None
    if meta_path.is_file():
        try:
            metadata = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
            metadata = cast(dict[str, Any], metadata)["rosbag2_bagfile_information"]
            files = [path / str(name) for name in metadata["relative_file_paths"]]
            storage = metadata.get("storage_identifier", "mcap")
        except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
            raise BagError(f"{meta_path}: not a rosbag2 metadata file ({exc})") from None
        if storage != "mcap":
            raise BagError(f"{path}: storage is {storage!r}; only 'mcap' bags are supported")
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(f"{meta_path}: lists missing file(s) {', '.join(missing)}")
    else:  # a crashed recording has no metadata.yaml yet
        files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: a directory without .mcap files, not a bag")
    return files, metadata


class BagMessage(NamedTuple):
    """One message; ``msg`` is mcap_ros2's decoded object (attribute access) from messages(),
    the CDR bytes from raw_messages() (e.g. for replay with a raw publisher)."""

    topic: str
    type_name: str
    log_time_ns: int
    msg: Any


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
        self._topics: dict[str, str] = {}
        self._qos: dict[str, str] = {}
        self._counts: Counter[str] = Counter()
        self._schema_text: dict[str, str] = {}
        for mf in self._files:
            for channel in mf.channels.values():
                schema = self._check_channel(mf, channel)
                topic = channel.topic
                self._topics[topic] = schema.name
                self._qos.setdefault(topic, channel.metadata.get("offered_qos_profiles", ""))
                self._schema_text.setdefault(schema.name, schema.data.decode("utf-8", "replace"))
                self._counts[topic] += mf.counts[channel.id]
        self.message_count = sum(self._counts.values())  # all recoverable messages
        self.truncated = any(mf.truncated for mf in self._files)
        self.problems = [f"{mf.path}: {mf.problem}" for mf in self._files if mf.problem]
        times = [t for mf in self._files for t in mf.times or ()]
        self.start_time_ns, self.end_time_ns = min(times, default=None), max(times, default=None)

    def _check_channel(self, mf: McapFile, channel: Channel) -> Schema:
        """The channel's schema, if it is ros2msg, parses, is complete and keeps the topic type."""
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
            self._parse(mf, schema)  # parse now: a bad schema fails at open
            return schema
        raise BagError(f"{mf.path}: topic {channel.topic}: {problem}")

    def _parse(self, mf: McapFile, schema: Schema) -> None:
        """Make mcap_ros2's decoder of a schema (its factory keeps one per schema id of a file)
        and parse the schema with rosbags: every nested type must be defined in it, since
        mcap_ros2 would only fail decoding."""
        try:
            parsed = parse_schema_text(schema.name, schema.data.decode("utf-8", "replace"))
            mf.decoders.decoder_for("cdr", schema)
        except Exception as exc:  # SchemaError; the vendored rosidl parser raises many types
            raise BagError(f"{mf.path}: schema of {schema.name} cannot be parsed: {exc}") from None
        for type_name, fields in parsed.items():
            for name, desc in fields:
                if nested_type(desc) not in {None, *parsed, *_BUILTIN_TYPES}:
                    raise BagError(
                        f"{mf.path}: schema of {schema.name} lacks the definition of "
                        f"{nested_type(desc)} (field {name} of {type_name})"
                    )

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

    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """(topic, type, log_time_ns, CDR bytes) in file order, optionally for some topics."""
        for _mf, channel, msg in self._iter(topics):
            yield BagMessage(channel.topic, self._topics[channel.topic], msg.log_time, msg.data)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """(topic, type, log_time_ns, decoded message) in file order."""
        for mf, channel, msg in self._iter(topics):
            schema = mf.schemas[channel.schema_id]
            decode = cast(Callable[[bytes], Any], mf.decoders.decoder_for("cdr", schema))
            try:
                decoded = decode(msg.data)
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
        types = parse_schema_text(type_name, self._schema_text[type_name])  # parsed at open
        current, parts = type_name, path.split(".")
        for i, part in enumerate(parts):
            fields: dict[str, Any] = dict(types.get(current, []))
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
        getters = {name: operator.attrgetter(name) for name in fields}  # dotted paths
        times: list[int] = []
        for record in self.messages([topic]):
            times.append(record.log_time_ns)
            for name, column in columns.items():
                column.append(getters[name](record.msg))
        out: dict[str, np.ndarray] = {"log_time_ns": np.asarray(times, dtype=np.int64)}
        for name, values in columns.items():
            kind, spec = leaves[name]
            if kind == Nodetype.BASE:
                out[name] = np.asarray(values, dtype=DTYPES[spec[0]])
            else:
                out[name] = np.fromiter(values, dtype=object, count=len(values))
        return out
