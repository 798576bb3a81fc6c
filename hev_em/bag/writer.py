"""rosbag2-compatible MCAP writer: profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages.

Built on ``mcap.writer.Writer`` (``mcap_ros2``'s writer leaves out the channel metadata
``offered_qos_profiles`` that ``ros2 bag play`` needs). Two ways to end up with a file:

- atomic (default): bytes go to a hidden temporary name beside the target and are renamed onto
  it by :meth:`BagWriter.close`, so the target never holds a half-written bag; an exception
  inside ``with BagWriter(...)`` discards the temporary.
- streaming (``atomic=False``, the logger's crash-recovery mode): bytes go straight to the
  target and a chunk is flushed to the OS every ``chunk_duration_ns`` of log time (and every
  ``chunk_max_messages``), so after a SIGKILL the file reads back up to its last whole chunk.

:meth:`BagWriter.open_dir` writes a rosbag2 bag directory: ``<dir>/<dir name>_0.mcap`` and, on
close, ``metadata.yaml``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
import tempfile
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from rosbags.rosbag2.metadata import Metadata, dump_qos_v9

from hev_em.bag import cdr
from hev_em.bag import qos as _qos
from hev_em.bag.schema import SCHEMA_ENCODING, full_type_name, schema_text, type_description_hash

PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"
STORAGE_IDENTIFIER = "mcap"
METADATA_VERSION = 9  # rosbag2 bag metadata version of ROS 2 Jazzy
ROS_DISTRO = "jazzy"
METADATA_FILE = "metadata.yaml"
COMPRESSIONS = ("zstd", "lz4", "none")


def library_identifier() -> str:
    """The MCAP header's library string: who wrote the file."""
    try:
        ours = version("hev_em")
    except PackageNotFoundError:  # a checkout that was not installed
        ours = "unknown"
    return f"hev_em/{ours} ({LIBRARY_IDENTIFIER})"


def _compression_type(name: str | None) -> CompressionType:
    key = (name or "none").lower()
    if key not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}; got {name!r}")
    module = {"zstd": "zstandard", "lz4": "lz4"}.get(key)
    if module is not None and importlib.util.find_spec(module) is None:
        raise ValueError(f"{key} compression needs the {module!r} package")
    return CompressionType[key.upper()]


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    qos_yaml: str
    type_hash: str
    sequence: int = 0
    count: int = 0


def _message_type_name(msg: Any) -> str:
    """``pkg/msg/Type`` of a generated rclpy message instance (module ``pkg.msg._type``)."""
    cls = type(msg)
    parts = cls.__module__.split(".")
    if len(parts) < 2:
        raise TypeError(f"{cls.__qualname__} is not a generated ROS message class")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


class BagWriter:
    """Writes one rosbag2-compatible MCAP file (or bag directory, see :meth:`open_dir`).

    ``chunk_duration_ns`` / ``chunk_max_messages`` / ``chunk_size_bytes`` bound a chunk by log
    time, count and uncompressed size; whichever is reached first closes it. In streaming mode a
    closed chunk is flushed to the OS (``fsync=True`` also forces it to disk), so a killed writer
    loses at most about ``chunk_duration_ns`` of messages. Dependency lines of a schema read
    ``MSG: pkg/msg/Type`` (docs/bag_format.md); ``msg_full_names=False`` writes ``MSG: pkg/Type``
    as rosbag2's C++ writer does. Readers (mcap_ros2, Foxglove, rosbags) take both.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        atomic: bool = True,
        overwrite: bool = False,
        compression: str | None = "zstd",
        chunk_duration_ns: int = 1_000_000_000,
        chunk_max_messages: int = 20_000,
        chunk_size_bytes: int = 1024 * 1024,
        fsync: bool = False,
        msg_full_names: bool = True,
        _bag_dir: Path | None = None,
    ) -> None:
        if chunk_duration_ns <= 0 or chunk_max_messages <= 0 or chunk_size_bytes <= 0:
            raise ValueError("chunk_duration_ns, chunk_max_messages, chunk_size_bytes must be > 0")
        self._compression_name = (compression or "none").lower()
        compression_type = _compression_type(compression)
        self._atomic = atomic
        self._overwrite = overwrite
        self._fsync = fsync
        self._msg_full_names = msg_full_names
        self._chunk_duration_ns = int(chunk_duration_ns)
        self._chunk_max_messages = int(chunk_max_messages)
        self._lock = threading.RLock()
        self._closed = False
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._message_count = 0
        self._chunk_first_ns: int | None = None
        self._chunk_messages = 0

        self._bag_dir = _bag_dir  # final directory in directory mode
        self._final_path = Path(path)  # final .mcap path
        self._tmp_dir: Path | None = None
        target = self._bag_dir if self._bag_dir is not None else self._final_path
        if target.exists() and not overwrite:
            raise FileExistsError(f"{target} exists; pass overwrite=True to replace it")
        if target.exists():
            _check_replaceable(target, bag_dir=self._bag_dir is not None)
        target.parent.mkdir(parents=True, exist_ok=True)
        if atomic:
            if self._bag_dir is not None:
                self._tmp_dir = Path(
                    tempfile.mkdtemp(
                        dir=self._bag_dir.parent,
                        prefix=f".{self._bag_dir.name}.",
                        suffix=".partial",
                    )
                )
                self._write_path = self._tmp_dir / self._final_path.name
            else:
                fd, tmp = tempfile.mkstemp(
                    dir=self._final_path.parent,
                    prefix=f".{self._final_path.name}.",
                    suffix=".partial",
                )
                os.close(fd)
                self._write_path = Path(tmp)
        else:
            if target.exists():
                _remove(target)
            if self._bag_dir is not None:
                self._bag_dir.mkdir(parents=True)
            self._write_path = self._final_path

        self._stream = open(self._write_path, "wb")  # noqa: SIM115 - closed in close()/abort()
        try:
            self._mcap = Writer(
                self._stream,
                chunk_size=int(chunk_size_bytes),
                compression=compression_type,
                enable_crcs=True,
                enable_data_crcs=True,
            )
            self._mcap.start(profile=PROFILE, library=library_identifier())
            self._stream.flush()
        except BaseException:
            self._discard()
            raise

    @classmethod
    def open_dir(cls, path: str | os.PathLike[str], **kwargs: Any) -> BagWriter:
        """A writer for a rosbag2 bag directory ``path`` (``<name>_0.mcap`` + metadata.yaml)."""
        bag_dir = Path(path)
        if not bag_dir.name:
            raise ValueError(f"not a bag directory name: {path!s}")
        return cls(bag_dir / f"{bag_dir.name}_0.mcap", _bag_dir=bag_dir, **kwargs)

    # -- properties -------------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """Where the bag ends up: the bag directory in directory mode, else the .mcap file."""
        return self._bag_dir if self._bag_dir is not None else self._final_path

    @property
    def mcap_path(self) -> Path:
        """The final path of the .mcap file."""
        return self._final_path

    @property
    def closed(self) -> bool:
        """True after :meth:`close` or :meth:`abort`."""
        return self._closed

    @property
    def message_count(self) -> int:
        """Messages written so far, all topics."""
        return self._message_count

    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return {name: t.count for name, t in self._topics.items()}

    def topics(self) -> dict[str, str]:
        """Registered topics -> message type names."""
        return {name: t.type_name for name, t in self._topics.items()}

    # -- registration -----------------------------------------------------------------------------
    def add_topic(self, topic: str, type_name: str, qos_profiles_yaml: str | None = None) -> int:
        """Register ``topic`` with message type ``type_name``; returns its MCAP channel id.

        The type's schema is written once per type. ``qos_profiles_yaml`` is rosbag2's
        ``offered_qos_profiles`` string (default: one reliable/volatile/keep_last(10) profile,
        see :func:`hev_em.bag.qos.qos_profiles_yaml`). Registering a topic again with the same
        type is a no-op; with another type it is a ValueError.
        """
        type_name = full_type_name(type_name)
        with self._lock:
            self._check_open()
            existing = self._topics.get(topic)
            if existing is not None:
                if existing.type_name != type_name:
                    raise ValueError(
                        f"topic {topic} is registered as {existing.type_name}, not {type_name}"
                    )
                return existing.channel_id
            if not topic.startswith("/"):
                raise ValueError(f"topic names must be absolute (start with '/'): {topic!r}")
            qos = qos_profiles_yaml if qos_profiles_yaml is not None else _qos.qos_profiles_yaml()
            _qos.parse_qos_profiles(qos)  # fail now, not in ros2 bag play
            schema_id = self._schema_ids.get(type_name)
            if schema_id is None:
                text = schema_text(type_name, full_names=self._msg_full_names)
                schema_id = self._mcap.register_schema(
                    name=type_name, encoding=SCHEMA_ENCODING, data=text.encode("utf-8")
                )
                self._schema_ids[type_name] = schema_id
            type_hash = type_description_hash(type_name)
            channel_id = self._mcap.register_channel(
                topic=topic,
                message_encoding=MESSAGE_ENCODING,
                schema_id=schema_id,
                metadata={"offered_qos_profiles": qos, "topic_type_hash": type_hash},
            )
            self._topics[topic] = _Topic(topic, type_name, channel_id, qos, type_hash)
            return channel_id

    # -- writing ----------------------------------------------------------------------------------
    def write(
        self,
        topic: str,
        serialized_bytes: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int | None = None,
    ) -> None:
        """Append one CDR-serialized message; ``sequence`` defaults to a per-topic counter."""
        log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise ValueError(f"log_time_ns must be >= 0; got {log_time_ns}")
        publish_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        with self._lock:
            self._check_open()
            info = self._topics.get(topic)
            if info is None:
                raise KeyError(f"topic {topic} is not registered; call add_topic() first")
            info.sequence = info.sequence + 1 if sequence is None else int(sequence)
            self._mcap.add_message(
                channel_id=info.channel_id,
                log_time=log_time_ns,
                data=bytes(serialized_bytes),
                publish_time=publish_ns,
                sequence=info.sequence & 0xFFFFFFFF,
            )
            info.count += 1
            self._message_count += 1
            self._start_ns = (
                log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
            )
            self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)
            self._after_message(log_time_ns)

    def write_message(
        self, topic: str, msg: Any, t_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Serialize a generated rclpy message with ``rclpy.serialization`` and append it."""
        with self._lock:
            info = self._topics.get(topic)
            if info is None:
                raise KeyError(f"topic {topic} is not registered; call add_topic() first")
            msg_type = _message_type_name(msg)
            if msg_type != info.type_name:
                raise TypeError(f"topic {topic} carries {info.type_name}, not {msg_type}")
        from rclpy.serialization import serialize_message  # ROS only when this path is used

        self.write(topic, serialize_message(msg), t_ns, publish_time_ns)

    def write_dict(
        self,
        topic: str,
        values: Mapping[str, Any],
        t_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Encode ``values`` (field -> value, nested messages as dicts) from the schema; append.

        Pure Python (rosbags' CDR serializer): no rclpy needed. Missing fields take their
        default (0, "", False, empty); an unknown field name is a ValueError naming it.
        """
        with self._lock:
            info = self._topics.get(topic)
            if info is None:
                raise KeyError(f"topic {topic} is not registered; call add_topic() first")
            text = schema_text(info.type_name, full_names=self._msg_full_names)
            try:
                data = cdr.encode(cdr.typestore(info.type_name, text), info.type_name, values)
            except cdr.EncodeError as exc:
                raise ValueError(f"cannot encode a {info.type_name} for {topic}: {exc}") from None
            self.write(topic, data, t_ns, publish_time_ns)

    def _after_message(self, log_time_ns: int) -> None:
        if self._chunk_first_ns is None:
            self._chunk_first_ns = log_time_ns
        self._chunk_messages += 1
        if (
            self._chunk_messages >= self._chunk_max_messages
            or log_time_ns - self._chunk_first_ns >= self._chunk_duration_ns
        ):
            self._flush_locked()

    def _flush_locked(self) -> None:
        self._mcap.flush()  # closes the open chunk and flushes the stream to the OS
        if self._fsync:
            os.fsync(self._stream.fileno())
        self._chunk_first_ns = None
        self._chunk_messages = 0

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the OS."""
        with self._lock:
            self._check_open()
            self._flush_locked()

    # -- closing ----------------------------------------------------------------------------------
    def bag_metadata(self) -> Metadata:
        """rosbag2's ``rosbag2_bagfile_information`` for what was written so far.

        Typed as rosbags' ``Metadata``; the values are Jazzy's (version 9, ``ros_distro``).
        """
        start = self._start_ns or 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        name = self._final_path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": STORAGE_IDENTIFIER,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type_name,
                        "serialization_format": MESSAGE_ENCODING,
                        "offered_qos_profiles": dump_qos_v9(_qos.qos_list(t.qos_yaml)),
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [
                {
                    "path": name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": self._message_count,
                }
            ],
            "custom_data": {},
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> None:
        """Finish the file (summary, footer), write metadata.yaml, move into place. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                info = self.bag_metadata()
                self._mcap.add_metadata(
                    "rosbag2",
                    {"serialized_metadata": _dump_yaml(info), "ROS_DISTRO": ROS_DISTRO},
                )
                self._mcap.finish()
                self._stream.flush()
                if self._fsync:
                    os.fsync(self._stream.fileno())
                self._stream.close()
                directory = self._write_path.parent
                if self._bag_dir is not None:
                    _write_text(
                        directory / METADATA_FILE,
                        _dump_yaml({"rosbag2_bagfile_information": info}),
                        self._fsync,
                    )
                if self._atomic:
                    self._install()
            except BaseException:
                self._discard()
                raise

    def _install(self) -> None:
        """Rename the finished temporary file or directory onto its final name."""
        if self._bag_dir is not None:
            assert self._tmp_dir is not None
            src, dst = self._tmp_dir, self._bag_dir
        else:
            src, dst = self._write_path, self._final_path
        if dst.exists():
            if not self._overwrite:
                raise FileExistsError(f"{dst} appeared while writing; the bag stays at {src}")
            if dst.is_dir() and not dst.is_symlink():
                trash = Path(
                    tempfile.mkdtemp(dir=dst.parent, prefix=f".{dst.name}.", suffix=".old")
                )
                os.replace(dst, trash / dst.name)
                os.replace(src, dst)
                shutil.rmtree(trash, ignore_errors=True)
                return
        os.replace(src, dst)
        if self._fsync:
            _fsync_dir(dst.parent)

    def abort(self) -> None:
        """Stop writing. Atomic mode: discard everything. Streaming mode: keep what is flushed."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._atomic:
                self._discard()
            else:
                with contextlib.suppress(Exception):
                    self._mcap.flush()
                with contextlib.suppress(Exception):
                    self._stream.close()

    def _discard(self) -> None:
        with contextlib.suppress(Exception):
            self._stream.close()
        if not self._atomic:
            return
        with contextlib.suppress(OSError):
            if self._tmp_dir is not None:
                shutil.rmtree(self._tmp_dir)
            else:
                self._write_path.unlink()

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"the bag writer for {self.path} is closed")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        elif self._atomic:
            self.abort()
        else:
            self.close()  # streaming: keep what was recorded, finished properly

    def __del__(self) -> None:
        # An unclosed atomic writer leaves no half-written bag under the final name.
        with contextlib.suppress(Exception):
            if not getattr(self, "_closed", True) and getattr(self, "_atomic", False):
                self.abort()


def _check_replaceable(target: Path, *, bag_dir: bool) -> None:
    """overwrite=True replaces a bag, never anything else: not a directory with a .mcap file,
    not a file with a bag directory, not a directory that holds more than a bag."""
    if target.is_symlink():
        return  # the link itself is replaced, not what it points to
    if not bag_dir:
        if target.is_dir():
            raise IsADirectoryError(f"{target} is a directory, not a bag file: not replaced")
        return
    if not target.is_dir():
        raise NotADirectoryError(f"{target} is not a bag directory: not replaced")
    others = sorted(
        p.name
        for p in target.iterdir()
        if not (p.is_file() and (p.suffix == ".mcap" or p.name == METADATA_FILE))
    )
    if others:
        shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
        raise FileExistsError(f"{target} holds more than a bag ({shown}): not replaced")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


class _IndentedDumper(yaml.SafeDumper):
    """Indents lists under their key, as yaml-cpp (rosbag2) does."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def _dump_yaml(data: Any) -> str:
    return yaml.dump(
        data, Dumper=_IndentedDumper, sort_keys=False, default_flow_style=False, width=1 << 20
    )


def _write_text(path: Path, text: str, fsync: bool) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        if fsync:
            os.fsync(handle.fileno())


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


__all__ = [
    "COMPRESSIONS",
    "MESSAGE_ENCODING",
    "METADATA_FILE",
    "METADATA_VERSION",
    "PROFILE",
    "BagWriter",
    "library_identifier",
]
