"""BagWriter -> file -> BagReader / mcap's own reader: values, metadata, modes, errors."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from bag_helpers import ALL_TYPES, TOPICS, assert_matches, sample_dict, write_reference
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from hev_em.bag import BagError, BagReader, BagWriter, qos_profiles_yaml
from hev_em.bag.schema import schema_text


def _mcap_messages(path: Path) -> list[tuple[str, int, Any]]:
    """Decode with mcap + mcap_ros2 alone (no hev_em code on the read side)."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        return [
            (channel.topic, message.log_time, decoded)
            for _schema, channel, message, decoded in reader.iter_decoded_messages()
        ]


def test_dict_messages_read_back_equal(tmp_path: Path) -> None:
    path = tmp_path / "dicts.mcap"
    written = write_reference(path, n_steps=120)
    bag = BagReader(path)
    assert not bag.truncated
    assert bag.topics() == TOPICS
    got = list(bag.messages())
    assert len(got) == len(written) == bag.message_count
    for record, (topic, t_ns, values) in zip(got, written, strict=True):
        assert (record.topic, record.log_time_ns) == (topic, t_ns)
        assert record.type_name == TOPICS[topic]
        assert_matches(record.msg, values)
    for (topic, t_ns, decoded), (w_topic, w_t, values) in zip(
        _mcap_messages(path), written, strict=True
    ):
        assert (topic, t_ns) == (w_topic, w_t)
        assert_matches(decoded, values)


def test_counts_times_and_raw_bytes(tmp_path: Path) -> None:
    path = tmp_path / "counts.mcap"
    written = write_reference(path, n_steps=100)
    bag = BagReader(path)
    expected = {topic: sum(1 for w in written if w[0] == topic) for topic in TOPICS}
    assert bag.counts() == expected
    assert bag.start_time_ns == 1_000_000_000
    assert bag.end_time_ns == 1_000_000_000 + 99 * 1_000_000
    raw = list(bag.raw_messages(["/clock"]))
    assert len(raw) == 100
    assert all(r.topic == "/clock" and r.msg[:4] == b"\x00\x01\x00\x00" for r in raw)
    assert [r.log_time_ns for r in raw] == sorted(r.log_time_ns for r in raw)
    assert [m.topic for m in bag.messages("/hev/battery")] == ["/hev/battery"] * 100
    with pytest.raises(BagError, match="no topic /nope"):
        list(bag.messages(["/nope"]))


@pytest.fixture(scope="module")
def rclpy_msgs(ros_domain_id: int) -> dict[str, Any]:
    """Constructors of the generated rclpy message classes, by type name."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock

    from hev_em_msgs.msg import DriveDemand, EmCommand, PlantState, StorageState

    return {
        "hev_em_msgs/msg/DriveDemand": DriveDemand,
        "hev_em_msgs/msg/StorageState": StorageState,
        "hev_em_msgs/msg/EmCommand": EmCommand,
        "hev_em_msgs/msg/PlantState": PlantState,
        "rosgraph_msgs/msg/Clock": Clock,
        "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
    }


def _fill(msg: Any, values: dict[str, Any]) -> Any:
    """Set an rclpy message's fields from a nested dict (lists of dicts -> message lists)."""
    for name, value in values.items():
        current = getattr(msg, name)
        if isinstance(value, dict):
            _fill(current, value)
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            slot_type = type(msg).get_fields_and_field_types()[name]
            cls = _nested_class(slot_type)
            setattr(msg, name, [_fill(cls(), item) for item in value])
        elif isinstance(current, bytes):  # ROS 'byte' is bytes of length 1 in rclpy
            setattr(msg, name, bytes([value]))
        else:
            setattr(msg, name, value)
    return msg


def _nested_class(slot_type: str) -> Any:
    import importlib

    inner = slot_type.split("<", 1)[1].rstrip(">") if "<" in slot_type else slot_type
    pkg, _, cls = inner.replace("/msg/", "/").partition("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_rclpy_serialized_messages_decode_equal(
    tmp_path: Path, rclpy_msgs: dict[str, Any], type_name: str
) -> None:
    from rclpy.serialization import deserialize_message, serialize_message

    cls = rclpy_msgs[type_name]
    originals = [_fill(cls(), sample_dict(type_name, k)) for k in range(25)]
    path = tmp_path / "rclpy.mcap"
    with BagWriter(path) as writer:
        writer.add_topic("/t", type_name)
        for k, msg in enumerate(originals):
            writer.write("/t", serialize_message(msg), k * 1000)
    decoded = _mcap_messages(path)
    assert len(decoded) == len(originals)
    for k, ((_topic, t_ns, obj), original) in enumerate(zip(decoded, originals, strict=True)):
        assert t_ns == k * 1000
        assert_matches(obj, sample_dict(type_name, k))
        assert original == _fill(cls(), sample_dict(type_name, k))
    # and the raw bytes deserialize with rclpy into the very same messages
    for raw, original in zip(BagReader(path).raw_messages(), originals, strict=True):
        assert deserialize_message(raw.msg, cls) == original


def test_file_level_conventions(tmp_path: Path) -> None:
    path = tmp_path / "conventions.mcap"
    write_reference(path, n_steps=10)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None
        sequences: dict[int, list[int]] = {}
        for _schema, channel, message in reader.iter_messages():
            sequences.setdefault(channel.id, []).append(message.sequence)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert "hev_em" in header.library
    assert {s.name for s in summary.schemas.values()} == set(TOPICS.values())
    for s in summary.schemas.values():
        assert s.encoding == "ros2msg"
        assert s.data.decode() == schema_text(s.name, full_names=True)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert channel.metadata["offered_qos_profiles"] == qos_profiles_yaml(10)
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
    for seq in sequences.values():
        assert seq == list(range(1, len(seq) + 1))
    serialized = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert serialized["version"] == 9 and serialized["message_count"] == 5 * 10 + 1


def test_schema_registered_once_per_type(tmp_path: Path) -> None:
    path = tmp_path / "shared.mcap"
    with BagWriter(path) as writer:
        writer.add_topic("/a", "rosgraph_msgs/msg/Clock")
        writer.add_topic("/b", "rosgraph_msgs/Clock", qos_profiles_yaml(1))
        assert writer.add_topic("/a", "rosgraph_msgs/msg/Clock") == 1  # idempotent
        with pytest.raises(ValueError, match="registered as"):
            writer.add_topic("/a", "std_msgs/msg/Header")
        writer.write_dict("/b", {"clock": {"sec": 1}}, 5)
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    assert len(summary.schemas) == 1 and len(summary.channels) == 2
    assert BagReader(path).qos_profiles("/b") == qos_profiles_yaml(1)


def test_bag_directory_metadata_yaml(tmp_path: Path) -> None:
    bag_dir = tmp_path / "run_1"
    written = write_reference(bag_dir, n_steps=60, directory=True)
    assert sorted(os.listdir(bag_dir)) == ["metadata.yaml", "run_1_0.mcap"]
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["run_1_0.mcap"]
    assert info["compression_format"] == ""
    assert info["message_count"] == len(written)
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_000_000_000
    assert info["duration"]["nanoseconds"] == 59 * 1_000_000
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    bag = BagReader(bag_dir)
    assert counts == bag.counts()
    assert sum(counts.values()) == len(written)
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["type"] == TOPICS[meta["name"]]
        assert meta["serialization_format"] == "cdr"
        assert meta["offered_qos_profiles"] == yaml.safe_load(bag.qos_profiles(meta["name"]))
        assert meta["type_description_hash"].startswith("RIHS01_")
    (file_info,) = info["files"]
    assert file_info["path"] == "run_1_0.mcap"
    assert file_info["message_count"] == len(written)
    assert bag.metadata == info
    assert bag.files == [bag_dir / "run_1_0.mcap"]


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none", None])
def test_compressions_read_back(tmp_path: Path, compression: str | None) -> None:
    path = tmp_path / f"{compression}.mcap"
    written = write_reference(path, n_steps=30, compression=compression)
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    assert {c.compression for c in summary.chunk_indexes} == {
        {"zstd": "zstd", "lz4": "lz4"}.get(str(compression), "")
    }
    assert len(list(BagReader(path).messages())) == len(written)


def test_unknown_compression_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "x.mcap", compression="brotli")
    assert not list(tmp_path.iterdir())


def test_chunks_close_every_simulated_second(tmp_path: Path) -> None:
    path = tmp_path / "chunks.mcap"
    with BagWriter(path, chunk_duration_ns=1_000_000_000, chunk_size_bytes=1 << 30) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for k in range(5000):  # 5 s at 1 kHz
            writer.write_dict("/clock", {"clock": {"nanosec": k}}, k * 1_000_000)
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    spans = [c.message_end_time - c.message_start_time for c in summary.chunk_indexes]
    assert len(spans) == 5
    assert max(spans) <= 1_000_000_000


def test_atomic_write_interrupted_leaves_nothing(tmp_path: Path) -> None:
    path = tmp_path / "atomic.mcap"
    with pytest.raises(RuntimeError, match="boom"), BagWriter(path) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        writer.write_dict("/clock", {"clock": {"sec": 1}}, 1)
        writer.flush()
        assert not path.exists()  # only a hidden temporary exists while writing
        raise RuntimeError("boom")
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_directory_interrupted_leaves_nothing(tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    with pytest.raises(KeyError), BagWriter.open_dir(bag_dir) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        writer.write("/unregistered", b"", 0)
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_appears_complete_on_close(tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    writer = BagWriter.open_dir(bag_dir)
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    writer.write_dict("/clock", {"clock": {"sec": 2}}, 2)
    assert not bag_dir.exists()
    writer.close()
    writer.close()  # idempotent
    assert writer.closed
    assert BagReader(bag_dir).counts() == {"/clock": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["bag"]
    with pytest.raises(ValueError, match="closed"):
        writer.write_dict("/clock", {}, 3)
    with pytest.raises(ValueError, match="closed"):
        writer.flush()


def test_existing_targets_need_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    write_reference(path, n_steps=2)
    with pytest.raises(FileExistsError):
        BagWriter(path)
    write_reference(path, n_steps=3, overwrite=True)
    assert BagReader(path).counts()["/clock"] == 3
    bag_dir = tmp_path / "d"
    write_reference(bag_dir, n_steps=2, directory=True)
    with pytest.raises(FileExistsError):
        BagWriter.open_dir(bag_dir)
    write_reference(bag_dir, n_steps=4, directory=True, overwrite=True)
    assert BagReader(bag_dir).counts()["/clock"] == 4
    write_reference(bag_dir, n_steps=5, directory=True, overwrite=True, atomic=False)
    assert BagReader(bag_dir).counts()["/clock"] == 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "x.mcap"]


def test_streaming_file_is_readable_before_close(tmp_path: Path) -> None:
    path = tmp_path / "live.mcap"
    writer = BagWriter(path, atomic=False)
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for k in range(2500):  # 2.5 s at 1 kHz: chunks for [0, 1] s and (1, 2] s are on disk
        writer.write_dict("/clock", {"clock": {"nanosec": k}}, k * 1_000_000)
    live = BagReader(path)
    assert live.truncated
    assert 2000 <= live.message_count < 2500
    assert [m.msg.clock.nanosec for m in live.messages()] == list(range(live.message_count))
    assert live.problems and "truncated" in live.problems[0]
    writer.close()
    done = BagReader(path)
    assert not done.truncated and done.message_count == 2500 and done.problems == []


def test_write_dict_validates_field_names(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "v.mcap") as writer:
        writer.add_topic("/hev/em_command", "hev_em_msgs/msg/EmCommand")
        with pytest.raises(ValueError, match="no field.*p_em_kw"):
            writer.write_dict("/hev/em_command", {"p_em_kw": 1.0}, 0)
        with pytest.raises(ValueError, match=r"header\.stamp.*secs"):
            writer.write_dict("/hev/em_command", {"header": {"stamp": {"secs": 1}}}, 0)
        with pytest.raises(ValueError, match="cannot encode"):
            writer.write_dict("/hev/em_command", {"p_em_w": "lots"}, 0)
        with pytest.raises(KeyError, match="not registered"):
            writer.write_dict("/nope", {}, 0)
        with pytest.raises(ValueError, match="absolute"):
            writer.add_topic("relative", "rosgraph_msgs/msg/Clock")
        with pytest.raises(ValueError, match="log_time_ns"):
            writer.write("/hev/em_command", b"", -1)
        writer.write_dict("/hev/em_command", {"step": 3}, 0)  # missing fields take defaults
        assert writer.message_count == 1  # the failed writes wrote nothing
    (msg,) = BagReader(tmp_path / "v.mcap").messages()
    assert msg.msg.step == 3 and msg.msg.p_em_w == 0.0 and msg.msg.engine_on is False


def test_to_arrays(tmp_path: Path) -> None:
    path = tmp_path / "arrays.mcap"
    written = write_reference(path, n_steps=40)
    bag = BagReader(path)
    arrays = bag.to_arrays(
        "/hev/plant_state",
        ["step", "fuel_rate_gps", "engine_on", "mode", "fallback_reason", "header.stamp.sec"],
    )
    rows = [values for topic, _t, values in written if topic == "/hev/plant_state"]
    assert arrays["step"].dtype == np.uint64
    assert arrays["fuel_rate_gps"].dtype == np.float64
    assert arrays["engine_on"].dtype == np.bool_
    assert arrays["mode"].dtype == np.uint8
    assert arrays["header.stamp.sec"].dtype == np.int32
    assert arrays["log_time_ns"].dtype == np.int64
    np.testing.assert_array_equal(arrays["fuel_rate_gps"], [r["fuel_rate_gps"] for r in rows])
    np.testing.assert_array_equal(arrays["step"], [r["step"] for r in rows])
    assert list(arrays["fallback_reason"]) == [r["fallback_reason"] for r in rows]
    diag = bag.to_arrays("/diagnostics", ["status"])
    assert diag["status"].dtype == object and len(diag["status"][0]) == 2
    with pytest.raises(BagError, match="no field 'fuel'"):
        bag.to_arrays("/hev/plant_state", ["fuel"])
    with pytest.raises(BagError, match="no topic"):
        bag.to_arrays("/nope", ["x"])


def test_msg_full_names_are_the_default(tmp_path: Path) -> None:
    """docs/bag_format.md: a line of 80 '=', then 'MSG: pkg/msg/Type'."""
    path = tmp_path / "full.mcap"
    with BagWriter(path) as writer:
        writer.add_topic("/hev/em_command", "hev_em_msgs/msg/EmCommand")
        writer.write_dict("/hev/em_command", sample_dict("hev_em_msgs/msg/EmCommand", 3), 7)
    bag = BagReader(path)
    assert "\nMSG: std_msgs/msg/Header\n" in bag.schema_text("hev_em_msgs/msg/EmCommand")
    assert "\n" + "=" * 80 + "\nMSG: " in bag.schema_text("hev_em_msgs/msg/EmCommand")
    (record,) = bag.messages()
    assert_matches(record.msg, sample_dict("hev_em_msgs/msg/EmCommand", 3))


def test_topic_without_messages_is_listed(tmp_path: Path) -> None:
    """Its channel is only in the summary (mcap writes no chunk without messages)."""
    path = tmp_path / "quiet.mcap"
    with BagWriter(path) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        writer.add_topic("/hev/em_command", "hev_em_msgs/msg/EmCommand", qos_profiles_yaml(3))
        writer.write_dict("/clock", {"clock": {"sec": 1}}, 1)
    bag = BagReader(path)
    assert bag.counts() == {"/clock": 1, "/hev/em_command": 0}
    assert bag.qos_profiles("/hev/em_command") == qos_profiles_yaml(3)
    assert bag.problems == [] and not bag.truncated
