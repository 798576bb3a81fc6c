"""Input files several test suites make: a 1 Hz speed trace as a cycle CSV, a copy of a bag.

Shared so that each suite states only what its file holds, not how the file is written.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hev_em.bag import BagReader, BagWriter

#: edit(topic, values) -> values: how a message of the copied bag changes (values as dicts).
Edit = Callable[[str, dict[str, Any]], dict[str, Any]]


def write_cycle_csv(path: Path, speeds_mps: Sequence[float]) -> Path:
    """A cycle CSV on the 1 s grid the loader wants (``time_s,speed_mps``)."""
    rows = [f"{t}.0,{v!r}" for t, v in enumerate(speeds_mps)]
    path.write_text("time_s,speed_mps\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def as_dict(msg: Any) -> Any:
    """A decoded message as nested dicts and lists, as ``BagWriter.write_dict`` takes it."""
    if hasattr(msg, "__slots__"):
        return {k: as_dict(getattr(msg, k)) for k in msg.__slots__}
    if isinstance(msg, list):
        return [as_dict(x) for x in msg]
    return msg


def copy_bag(
    src: Path,
    dst: Path,
    edit: Edit | None = None,
    metadata: dict[str, dict[str, str]] | None = None,
) -> Path:
    """``src``'s topics (with their QoS) and messages in a new bag with ``metadata``'s MCAP
    metadata records in place of its own; with ``edit`` each message is decoded, edited and
    encoded again."""
    reader = BagReader(src)
    with BagWriter(dst) as writer:
        for name, data in (metadata or {}).items():
            writer.add_metadata(name, data)
        for topic, type_name in reader.topics().items():
            writer.add_topic(topic, type_name, reader.qos_profiles(topic))
        if edit is None:
            for raw in reader.raw_messages():
                writer.write(raw.topic, raw.msg, raw.log_time_ns)
        else:
            for m in reader.messages():
                writer.write_dict(m.topic, edit(m.topic, as_dict(m.msg)), m.log_time_ns)
    return dst
