"""rosbag2-compatible MCAP writer (profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages) on
``mcap.writer.Writer``: ``mcap_ros2``'s writer leaves out the channel metadata
``offered_qos_profiles`` that ``ros2 bag play`` needs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from rosbags.rosbag2.metadata import Metadata, TopicMetadata, TopicWithMessageCount

from hev_em.bag import qos as _qos
from hev_em.bag.schema import encode, full_type_name, schema_text, type_description_hash

METADATA_VERSION = 9  # rosbag2 bag metadata version of ROS 2 Jazzy
METADATA_FILE = "metadata.yaml"


try:
    _LIBRARY = f"hev_em/{version('hev_em')} ({LIBRARY_IDENTIFIER})"
except PackageNotFoundError:  # a checkout that was not installed
    _LIBRARY = f"hev_em/unknown ({LIBRARY_IDENTIFIER})"


@dataclass
class _Topic:
    type_name: str
    channel_id: int
    info: TopicWithMessageCount  # metadata.yaml's entry; message_count is the last sequence


class BagWriter:
    """Writes one rosbag2-compatible MCAP file (or bag directory, see :meth:`open_dir`).

    Atomic (default): the bag is written to a hidden temporary and renamed into place, whole,
    on close. Streaming (``atomic=False``, the logger's crash-recovery mode): the target itself
    is written, so after a SIGKILL it reads back up to its last whole chunk. A chunk closes at
    ``chunk_duration_ns`` of log time, ``chunk_max_messages`` or ``chunk_size_bytes``,
    whichever comes first, and is flushed to the OS, so a killed streaming writer loses at
    most about ``chunk_duration_ns`` of messages. ``overwrite=True`` only ever replaces a bag,
    never another file or directory. ``msg_full_names=False`` writes schema lines
    ``MSG: pkg/Type`` as rosbag2's C++ writer does (docs/bag_format.md); readers take both.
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
        msg_full_names: bool = True,
        _bag_dir: Path | None = None,
    ) -> None:
        if chunk_duration_ns <= 0 or chunk_max_messages <= 0 or chunk_size_bytes <= 0:
            raise ValueError("chunk_duration_ns, chunk_max_messages, chunk_size_bytes must be > 0")
        try:
            compression_type = CompressionType[(compression or "none").upper()]  # zstd, lz4, none
        except KeyError:
            raise ValueError(f"compression must be zstd, lz4 or none: {compression!r}") from None
        self._msg_full_names = msg_full_names
        self._chunk_duration_ns, self._chunk_max_messages = chunk_duration_ns, chunk_max_messages
        self._lock = threading.RLock()
        self.closed = False  # after close(), or an atomic writer left by an exception
        self.message_count = 0  # written so far, all topics
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._times: tuple[int, int] | None = None  # earliest and latest log time
        self._chunk_first_ns = 0  # log time of the open chunk's first message
        self._chunk_messages = 0
        self._custom_data: dict[str, str] = {}  # metadata.yaml's custom_data, from add_metadata
        self._target = Target(Path(path), _bag_dir, atomic=atomic, overwrite=overwrite)
        self.path = self._target.path  # the bag directory or the .mcap file
        self._stream = open(self._target.write_path, "wb")  # noqa: SIM115 - closed in close()
        try:
            self._mcap = Writer(
                self._stream,
                chunk_size=int(chunk_size_bytes),
                compression=compression_type,
                enable_crcs=True,
                enable_data_crcs=True,
            )
            self._mcap.start(profile="ros2", library=_LIBRARY)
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

    def add_topic(self, topic: str, type_name: str, qos_profiles_yaml: str | None = None) -> int:
        """Register ``topic`` (once; again with another type is a ValueError); its channel id.

        ``qos_profiles_yaml`` is rosbag2's ``offered_qos_profiles`` string (default
        :func:`hev_em.bag.qos.qos_profiles_yaml`); a type's schema is written once.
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
            profiles = _qos.parse_qos_profiles(qos)  # fail now, not in ros2 bag play
            schema_id = self._schema_ids.get(type_name)
            if schema_id is None:
                text = schema_text(type_name, full_names=self._msg_full_names)
                schema_id = self._mcap.register_schema(type_name, "ros2msg", text.encode())
                self._schema_ids[type_name] = schema_id
            type_hash = type_description_hash(type_name)
            metadata = {"offered_qos_profiles": qos, "topic_type_hash": type_hash}
            channel_id = self._mcap.register_channel(topic, "cdr", schema_id, metadata)
            entry: TopicMetadata = {
                "name": topic,
                "type": type_name,
                "serialization_format": "cdr",
                "offered_qos_profiles": profiles,
                "type_description_hash": type_hash,
            }
            info: TopicWithMessageCount = {"topic_metadata": entry, "message_count": 0}
            self._topics[topic] = _Topic(type_name, channel_id, info)
            return channel_id

    def _topic(self, topic: str) -> _Topic:
        info = self._topics.get(topic)
        if info is None:
            raise KeyError(f"topic {topic} is not registered; call add_topic() first")
        return info

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Append one CDR-serialized message; its ``sequence`` counts per topic from 1."""
        log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise ValueError(f"log_time_ns must be >= 0; got {log_time_ns}")
        publish_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        with self._lock:
            self._check_open()
            info = self._topic(topic)
            data, sequence = bytes(data), info.info["message_count"] + 1
            self._mcap.add_message(info.channel_id, log_time_ns, data, publish_ns, sequence % 2**32)
            info.info["message_count"] = sequence
            self.message_count += 1
            first, last = self._times or (log_time_ns, log_time_ns)
            self._times = (min(first, log_time_ns), max(last, log_time_ns))
            if self._chunk_messages == 0:
                self._chunk_first_ns = log_time_ns
            self._chunk_messages += 1
            if (
                self._chunk_messages >= self._chunk_max_messages
                or log_time_ns - self._chunk_first_ns >= self._chunk_duration_ns
            ):
                self.flush()

    def write_dict(self, topic: str, values: Mapping[str, Any], t_ns: int) -> None:
        """Encode ``values`` (nested messages as dicts) with rosbags, no rclpy, and append: a
        missing field takes its default (0, "", False, empty), an unknown one is a ValueError."""
        with self._lock:
            type_name = self._topic(topic).type_name
            text = schema_text(type_name, full_names=self._msg_full_names)
            data = encode(type_name, text, values, topic)
            self.write(topic, data, t_ns)

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the OS."""
        with self._lock:
            self._check_open()
            self._mcap.flush()  # closes the open chunk and flushes the stream to the OS
            self._chunk_messages = 0

    def _metadata(self) -> Metadata:
        """rosbag2's ``rosbag2_bagfile_information`` (Jazzy's values) of what was written."""
        start, end = self._times or (0, 0)
        name = self._target.mcap_path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [t.info for t in self._topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [
                {
                    "path": name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": end - start},
                    "message_count": self.message_count,
                }
            ],
            "custom_data": dict(self._custom_data),
            "ros_distro": "jazzy",
        }

    def close(self) -> None:
        """Finish the file (summary, footer), write metadata.yaml, move into place. Idempotent."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
            try:
                info = self._metadata()
                rosbag2 = {"serialized_metadata": dump_yaml(info), "ROS_DISTRO": "jazzy"}
                self._mcap.add_metadata("rosbag2", rosbag2)
                self._mcap.finish()
                self._stream.close()
                self._target.finish({"rosbag2_bagfile_information": info})
            except BaseException:
                self._discard()
                raise

    def _discard(self) -> None:
        """Close the stream and remove the temporary (atomic mode); a streaming bag keeps what
        it holds."""
        with contextlib.suppress(Exception):
            self._stream.close()
        if self._target.tmp is not None:
            with contextlib.suppress(OSError):
                _remove(self._target.tmp)

    def _check_open(self) -> None:
        if self.closed:
            raise ValueError(f"the bag writer for {self.path} is closed")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_exc: object) -> None:
        """On an exception an atomic writer leaves nothing; a streaming one finishes the file."""
        if exc_type is None or self._target.tmp is None:  # no error, or streaming
            self.close()
            return
        with self._lock:
            if not self.closed:
                self.closed = True
                self._discard()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record now (so a crashed streaming bag keeps it); its keys
        also go to rosbag2's custom_data as ``name.key`` (flat strings, as rosbag2 has it)."""
        with self._lock:
            self._check_open()
            self._mcap.add_metadata(name, {str(k): str(v) for k, v in data.items()})
            self._custom_data.update({f"{name}.{k}": str(v) for k, v in data.items()})
            self._stream.flush()


class Target:
    """The final and the temporary paths of one bag file (or bag directory)."""

    def __init__(self, mcap_path: Path, bag_dir: Path | None, *, atomic: bool, overwrite: bool):
        self.mcap_path, self.bag_dir, self.overwrite = mcap_path, bag_dir, overwrite
        self.path = bag_dir if bag_dir is not None else mcap_path
        self.tmp: Path | None = None  # what finish() renames into place; None when streaming
        if self.path.exists():
            if not overwrite:
                raise FileExistsError(f"{self.path} exists; pass overwrite=True to replace it")
            _check_replaceable(self.path, bag_dir=bag_dir is not None)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        parent, prefix = self.path.parent, f".{self.path.name}."
        if atomic and bag_dir is not None:
            self.tmp = Path(tempfile.mkdtemp(dir=parent, prefix=prefix, suffix=".partial"))
            self.write_path = self.tmp / mcap_path.name
        elif atomic:
            fd, tmp = tempfile.mkstemp(dir=parent, prefix=prefix, suffix=".partial")
            os.close(fd)
            self.tmp = self.write_path = Path(tmp)
        else:
            if self.path.exists():
                _remove(self.path)
            if bag_dir is not None:
                bag_dir.mkdir(parents=True)
            self.write_path = mcap_path

    def finish(self, metadata: dict[str, Any]) -> None:
        """Write metadata.yaml (directory mode), then rename the temporary into place."""
        if self.bag_dir is not None:
            (self.write_path.parent / METADATA_FILE).write_text(dump_yaml(metadata), "utf-8")
        src, dst, prefix = self.tmp, self.path, f".{self.path.name}."
        if src is None:
            return
        if dst.exists():
            if not self.overwrite:
                raise FileExistsError(f"{dst} appeared while writing; not replaced")
            if dst.is_dir() and not dst.is_symlink():
                trash = Path(tempfile.mkdtemp(dir=dst.parent, prefix=prefix, suffix=".old"))
                os.replace(dst, trash / dst.name)
                os.replace(src, dst)
                shutil.rmtree(trash, ignore_errors=True)
                return
        os.replace(src, dst)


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


def dump_yaml(data: Any) -> str:
    """Block-style YAML in the given key order, lists indented: rosbag2's metadata layout."""
    return yaml.dump(
        data, Dumper=_IndentedDumper, sort_keys=False, default_flow_style=False, width=1 << 20
    )
