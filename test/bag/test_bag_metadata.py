"""BagWriter.add_metadata: an MCAP metadata record that mcap's own reader lists, rosbag2's
custom_data in a bag directory's metadata.yaml, and kept by a crashed streaming recording."""

from __future__ import annotations

from pathlib import Path

import yaml
from mcap.reader import make_reader

from hev_em.bag import BagReader, BagWriter

DATA = {"name": "car", "params_json": '{"a":1.5}', "note": "two\nlines"}


def _write(w: BagWriter) -> None:
    w.add_metadata("hev_em.test", DATA)
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    w.write_dict("/clock", {"clock": {"sec": 1, "nanosec": 0}}, 1)


def test_metadata_record_in_a_file(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    with BagWriter(path) as w:
        _write(w)
    with open(path, "rb") as fh:
        records = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert records["hev_em.test"] == DATA and "rosbag2" in records
    assert BagReader(path).mcap_metadata()["hev_em.test"] == DATA


def test_metadata_in_a_bag_directory(tmp_path: Path) -> None:
    w = BagWriter.open_dir(tmp_path / "run")
    _write(w)
    w.close()
    info = yaml.safe_load((tmp_path / "run" / "metadata.yaml").read_text())
    custom = info["rosbag2_bagfile_information"]["custom_data"]
    assert custom == {f"hev_em.test.{k}": v for k, v in DATA.items()}
    assert BagReader(tmp_path / "run").mcap_metadata()["hev_em.test"] == DATA


def test_a_crashed_streaming_bag_keeps_its_metadata(tmp_path: Path) -> None:
    path = tmp_path / "crash.mcap"
    w = BagWriter(path, atomic=False)
    _write(w)
    w.flush()
    crashed = tmp_path / "crashed.mcap"  # the bytes on disk at a SIGKILL: no summary, no footer
    crashed.write_bytes(path.read_bytes())
    w.close()
    reader = BagReader(crashed)
    assert reader.truncated
    assert reader.mcap_metadata() == {"hev_em.test": DATA}
