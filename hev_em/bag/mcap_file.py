"""One MCAP file of a bag, walked once through mcap's ``StreamReader(validate_crcs=True)``.

A file without a valid footer (a recorder killed with SIGKILL) is read up to its first cut or
damaged record, so every complete chunk is recovered; in a file with a valid footer the same
stop is corruption, a :class:`BagError` naming file and byte.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, cast

import yaml
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, DataEnd, Footer, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader

MAGIC = b"\x89MCAP0\r\n"
_TAIL = 9 + 20 + len(MAGIC)  # Footer record (summary_start, summary_offset_start, crc), magic
# What a damaged record makes the parsers and decompressors raise (lz4: RuntimeError).
_DAMAGE = (McapError, ValueError, struct.error, RuntimeError, zstandard.ZstdError, MemoryError)


class BagError(ValueError):
    """A bag cannot be read (or not completely); the message names the file and the problem."""


class _Cut(Exception):
    """A read past the end of the file: the record there is incomplete."""


class _WholeReads:
    """Every byte asked for or :class:`_Cut`: a damaged length is never allocated."""

    def __init__(self, fh: IO[bytes], size: int) -> None:
        self.fh, self.size = fh, size

    def read(self, n: int = -1) -> bytes:
        left = self.size - self.fh.tell()
        if n > left:
            raise _Cut("file ends inside a record" if left else "file ends between records")
        return self.fh.read(n)


class _Records(StreamReader):
    """mcap's stream reader, refusing opcodes no MCAP version defines (a damaged record)."""

    def _read_record(self, opcode: int, length: int) -> McapRecord | None:
        if opcode == 0 or 0x0F < opcode < 0x80:  # 0x80..0xFF are private records, skipped
            raise McapError(f"invalid record opcode 0x{opcode:02x}")
        return super()._read_record(opcode, length)


class McapFile:
    """Header, schemas, channels, message counts, log-time range and metadata of one file."""

    def __init__(self, path: Path) -> None:
        self.path, self.problem = path, cast(str | None, None)
        self.size = path.stat().st_size
        if self.size == 0:
            raise BagError(f"{path}: empty file (0 bytes), not an MCAP bag")
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.counts: dict[int, int] = {}
        self.times: tuple[int, int] | None = None  # earliest and latest log time
        self.metadata: dict[str, dict[str, str]] = {}  # MCAP metadata records, first of a name
        with self._open() as fh:
            self.truncated = not self._check_footer(fh)
        for record in self.records():
            if isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
                self.counts.setdefault(record.id, 0)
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
        if tail[-len(MAGIC) :] != MAGIC or tail[:9] != b"\x02" + (20).to_bytes(8, "little"):
            return False
        footer = Footer.read(ReadDataStream(io.BytesIO(tail[9:29])))
        if footer.summary_start == 0:
            return True
        if not len(MAGIC) < footer.summary_start <= end:
            return False
        fh.seek(footer.summary_start)
        crc = zlib.crc32(tail[:25], zlib.crc32(fh.read(end - footer.summary_start)))
        try:
            fh.seek(0)
            summary = make_reader(fh).get_summary() if footer.summary_crc in (0, crc) else None
        except _DAMAGE:
            summary = None
        if summary is None:
            self.problem = "summary section unreadable (corrupt?); read by scanning"
        else:
            self.schemas.update(summary.schemas)
            self.channels.update(summary.channels)
            self.counts.update(dict.fromkeys(summary.channels, 0))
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
            except _Cut:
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
            except _Cut as cut:
                self._stop(fh.tell(), str(cut))
            except CRCValidationError as exc:
                if isinstance(exc.record, DataEnd):
                    raise self._error("corrupt: data section CRC mismatch") from None
                self._stop(fh.tell(), f"corrupt record: {exc}")
            except _DAMAGE as exc:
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
