"""Damaged bags: a clean BagError or a clean prefix of the messages, never garbage."""

from __future__ import annotations

import os
import random
import shutil
from pathlib import Path
from typing import Any

import pytest
from bag_helpers import assert_matches, write_reference
from mcap.writer import Writer

from hev_em.bag import BagError, BagReader, BagWriter


def _read_all(path: Path) -> tuple[BagReader, list[Any]]:
    bag = BagReader(path)
    return bag, list(bag.messages())


def _assert_error_or_prefix(path: Path, written: list[tuple[str, int, dict[str, Any]]]) -> str:
    """Reading ``path`` raises BagError, or yields a prefix of ``written`` (then maybe raises)."""
    got: list[Any] = []
    try:
        bag = BagReader(path)
        for record in bag.messages():
            got.append(record)
    except BagError as exc:
        assert str(path) in str(exc)
        outcome = "error"
    else:
        assert bag.message_count == len(got)
        outcome = "complete" if len(got) == len(written) else "prefix"
    assert len(got) <= len(written)
    for record, (topic, t_ns, values) in zip(got, written, strict=False):
        assert (record.topic, record.log_time_ns) == (topic, t_ns)
        assert_matches(record.msg, values)
    return outcome


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such file"):
        BagReader(tmp_path / "nope.mcap")


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    with pytest.raises(BagError, match=r"empty\.mcap: empty file"):
        BagReader(path)


@pytest.mark.parametrize("seed", range(5))
def test_random_bytes(tmp_path: Path, seed: int) -> None:
    path = tmp_path / "random.mcap"
    path.write_bytes(random.Random(seed).randbytes(4096))
    with pytest.raises(BagError, match="not an MCAP file"):
        BagReader(path)


def test_text_file_and_directory_without_bag(tmp_path: Path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("rosbag2_bagfile_information: {}\n")
    with pytest.raises(BagError, match="not an MCAP file"):
        BagReader(path)
    (tmp_path / "empty_dir").mkdir()
    with pytest.raises(BagError, match="without .mcap files"):
        BagReader(tmp_path / "empty_dir")


def test_metadata_yaml_naming_a_missing_file(tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    write_reference(bag_dir, n_steps=3, directory=True)
    (bag_dir / "bag_0.mcap").unlink()
    with pytest.raises(BagError, match="missing file"):
        BagReader(bag_dir)
    (bag_dir / "metadata.yaml").write_text("just: text\n")
    with pytest.raises(BagError, match="not a rosbag2 metadata file"):
        BagReader(bag_dir)


def _cut_points(size: int) -> list[int]:
    tenths = [size * i // 10 for i in range(1, 10)]
    near_ends = [1, 4, 8, 12, 30, 60, size - 1, size - 8, size - 30, size - 100]
    return sorted({p for p in tenths + near_ends if 0 < p < size})


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_truncated_complete_file(tmp_path: Path, compression: str) -> None:
    source = tmp_path / "full.mcap"
    written = write_reference(source, n_steps=1500, compression=compression)
    data = source.read_bytes()
    outcomes = {}
    for cut in _cut_points(len(data)):
        path = tmp_path / f"cut_{cut}.mcap"
        path.write_bytes(data[:cut])
        outcomes[cut] = _assert_error_or_prefix(path, written)
        if outcomes[cut] != "error":
            assert BagReader(path).truncated
        path.unlink()
    # cuts well into the data give a non-empty prefix, and near the end nearly everything
    assert outcomes[len(data) * 5 // 10] == "prefix"
    assert outcomes[len(data) - 1] in ("prefix", "complete")


def test_truncated_at_many_bytes_of_a_small_file(tmp_path: Path) -> None:
    source = tmp_path / "small.mcap"
    written = write_reference(source, n_steps=12, chunk_max_messages=10)
    data = source.read_bytes()
    prefixes = set()
    cuts = set(range(0, 200)) | set(range(0, len(data), max(1, len(data) // 400)))
    for cut in sorted(cuts):
        path = tmp_path / "cut.mcap"
        path.write_bytes(data[:cut])
        outcome = _assert_error_or_prefix(path, written)
        if outcome != "error":
            prefixes.add(BagReader(path).message_count)
    assert len(prefixes) > 3  # chunk by chunk, more and more is recovered


def test_truncated_streaming_file_recovers_every_complete_chunk(tmp_path: Path) -> None:
    path = tmp_path / "stream.mcap"
    writer = BagWriter(path, atomic=False, chunk_max_messages=100)
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for k in range(1050):
        writer.write_dict("/clock", {"clock": {"sec": k}}, k)
    os.sync()
    copy = tmp_path / "copy.mcap"
    shutil.copy(path, copy)
    writer.close()
    bag = BagReader(copy)
    assert bag.truncated
    assert bag.message_count == 1000  # ten whole chunks of 100
    assert [m.msg.clock.sec for m in bag.messages()] == list(range(1000))


def _corruption_offsets(size: int) -> list[int]:
    return sorted({size * i // 23 for i in range(1, 23)} | {9, 20, 40, size - 20, size - 40})


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_corrupt_bytes_in_the_middle(tmp_path: Path, compression: str) -> None:
    source = tmp_path / "good.mcap"
    written = write_reference(source, n_steps=600, compression=compression)
    data = source.read_bytes()
    outcomes = []
    for offset in _corruption_offsets(len(data)):
        for pattern in (b"\xff\xff\xff\xff", b"\x00\x00\x00\x00", b"\x13\x37\xbe\xef"):
            damaged = bytearray(data)
            damaged[offset : offset + len(pattern)] = pattern
            if damaged == data:
                continue
            path = tmp_path / "damaged.mcap"
            path.write_bytes(bytes(damaged))
            outcomes.append(_assert_error_or_prefix(path, written))
    assert "error" in outcomes


def test_corrupt_chunk_is_named(tmp_path: Path) -> None:
    source = tmp_path / "good.mcap"
    write_reference(source, n_steps=600)
    data = bytearray(source.read_bytes())
    middle = len(data) // 3
    data[middle : middle + 16] = bytes(16)
    path = tmp_path / "bad_chunk.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r"bad_chunk\.mcap: corrupt"):
        BagReader(path).verify()


def _raw_mcap(
    path: Path,
    *,
    profile: str = "ros2",
    schema_name: str = "demo_msgs/msg/Thing",
    schema_encoding: str = "ros2msg",
    schema_data: bytes = b"float64 x\n",
    message_encoding: str = "cdr",
    with_schema: bool = True,
    payload: bytes = b"\x00\x01\x00\x00" + bytes(8),
) -> Path:
    with open(path, "wb") as fh:
        writer = Writer(fh)
        writer.start(profile=profile, library="test")
        schema_id = (
            writer.register_schema(schema_name, schema_encoding, schema_data) if with_schema else 0
        )
        channel = writer.register_channel("/thing", message_encoding, schema_id)
        writer.add_message(channel, log_time=1, data=payload, publish_time=1)
        writer.finish()
    return path


def test_handmade_valid_bag_reads(tmp_path: Path) -> None:
    bag = BagReader(_raw_mcap(tmp_path / "ok.mcap"))
    assert bag.topics() == {"/thing": "demo_msgs/msg/Thing"}
    assert [m.msg.x for m in bag.messages()] == [0.0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"profile": ""}, "not a ROS 2 bag"),
        ({"schema_encoding": "protobuf"}, "schema encoding 'protobuf'"),
        ({"message_encoding": "json"}, "message encoding 'json'"),
        ({"with_schema": False}, "no schema"),
        ({"schema_data": b"float64 x y z w\nnot a valid line ]]\n"}, "cannot be parsed"),
        (
            {"schema_data": b"NoSuchType thing\n"},
            "lacks the definition of demo_msgs/msg/NoSuchType",
        ),
    ],
)
def test_wrong_or_unknown_schemas(tmp_path: Path, kwargs: dict[str, Any], match: str) -> None:
    path = _raw_mcap(tmp_path / "wrong.mcap", **kwargs)
    with pytest.raises(BagError, match=match) as info:
        BagReader(path)
    assert str(path) in str(info.value)


def test_message_that_does_not_fit_its_schema(tmp_path: Path) -> None:
    path = _raw_mcap(
        tmp_path / "mismatch.mcap",
        schema_data=b"string text\nfloat64 x\n",
        payload=b"\x00\x01\x00\x00\xff\xff\xff\x7f",
    )
    bag = BagReader(path)
    assert len(list(bag.raw_messages())) == 1  # the bytes are fine; the schema is not
    with pytest.raises(BagError, match="does not decode with its schema"):
        list(bag.messages())
