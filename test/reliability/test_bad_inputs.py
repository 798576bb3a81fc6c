"""Bad files and arguments: one clear line naming the problem, exit 2, no traceback, and no
output file overwritten or left half-written.

Every failing command here is given real outputs to spoil: an --out directory holding a
result.json, a timeseries.csv and a plot, and a --record .mcap, all from an earlier run. After
the failure the directory must hold exactly the same bytes and no other file (no temporary
left behind). Cases: MCAP recordings that are empty, cut, corrupt, of the wrong topics,
types or schemas, or hold non-finite values (`hev-em compare`, bag_player_node); vehicle
YAMLs with a missing, unknown or out-of-range key (`hev-em simulate`, em_node); malformed
cycle CSVs (`hev-em simulate`, plant_sim_node); bad command-line arguments and output paths;
a logger told to write over a file or a directory that is not its bag.
"""

from __future__ import annotations

import math
import random
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from file_makers import copy_bag, write_cycle_csv
from mcap.writer import Writer

from hev_em.bag import BagWriter, schema_text
from hev_em.cli import main
from hev_em.share import default_vehicle_path

SHORT_SPEEDS = [0.0, 1.0, 3.0, 5.0, 6.0, 6.0, 4.0, 2.0, 0.0, 0.0]


# -- the outputs a failing command must leave alone -------------------------------------------
def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A short cycle and a good run of it: its --out directory and its recording."""
    root = tmp_path_factory.mktemp("good")
    cycle = write_cycle_csv(root / "short.csv", SHORT_SPEEDS)
    out, rec = root / "out", root / "run.mcap"
    assert main(["simulate", "--cycle", str(cycle), "--out", str(out), "--record", str(rec)]) == 0
    return {"root": root, "cycle": cycle, "out": out, "rec": rec}


@pytest.fixture
def outputs(tmp_path: Path, work: dict[str, Path]) -> dict[str, Any]:
    """Copies of the good outputs in their own directory, and a check that they are intact."""
    root = tmp_path / "outputs"
    shutil.copytree(work["out"], root / "out")
    shutil.copy(work["rec"], root / "keep.mcap")
    before = _snapshot(root)
    assert {"out/result.json", "out/timeseries.csv", "out/run.png", "keep.mcap"} <= set(before)

    def intact() -> None:
        assert _snapshot(root) == before, "an output was changed, added or left half-written"

    return {"out": root / "out", "rec": root / "keep.mcap", "intact": intact}


def _fails(
    argv: list[str], capsys: pytest.CaptureFixture[str], *words: str
) -> tuple[int, list[str]]:
    """Run hev-em in this process; it must exit 2 with no traceback and name ``words``."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = int(exc.code or 0)
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if ln.strip()]
    assert code == 2, (argv, captured.err)
    assert "Traceback" not in captured.err and lines, captured.err
    assert "error:" in lines[-1], lines
    for word in words:
        assert word.lower() in captured.err.lower(), (word, captured.err)
    return code, lines


# -- recordings -------------------------------------------------------------------------------
def _raw_bag(path: Path, channels: dict[str, tuple[str, str, str, list[bytes]]]) -> Path:
    """An MCAP with hand-made channels: topic -> (type, schema encoding, schema text, data)."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        for topic, (type_name, encoding, text, payloads) in channels.items():
            sid = w.register_schema(type_name, encoding, text.encode())
            cid = w.register_channel(topic, "cdr", sid, metadata={"offered_qos_profiles": ""})
            for k, data in enumerate(payloads):
                w.add_message(cid, log_time=k, data=data, publish_time=k)
        w.finish()
    return path


def _short_demand_bag(path: Path) -> Path:
    """The four /hev topics, but DriveDemand recorded with a three-field definition."""
    from mcap_ros2._dynamic import serialize_dynamic

    sep = "=" * 80
    header = f"{sep}\nMSG: std_msgs/Header\n" + schema_text("std_msgs/msg/Header")
    short = "std_msgs/Header header\nuint64 step\nfloat64 speed_mps\n" + header
    encode = serialize_dynamic("hev_em_msgs/msg/DriveDemand", short)["hev_em_msgs/msg/DriveDemand"]
    demand = [encode({"step": k, "speed_mps": 1.0}) for k in range(3)]
    channels = {"/hev/drive_demand": ("hev_em_msgs/msg/DriveDemand", "ros2msg", short, demand)}
    for topic, type_name in (
        ("/hev/battery", "hev_em_msgs/msg/StorageState"),
        ("/hev/em_command", "hev_em_msgs/msg/EmCommand"),
        ("/hev/plant_state", "hev_em_msgs/msg/PlantState"),
    ):
        channels[topic] = (type_name, "ros2msg", schema_text(type_name), [])
    return _raw_bag(path, channels)


def _non_finite_bag(path: Path, good: Path) -> Path:
    """A good recording whose demand stream carries a NaN P_d and a negative speed."""

    def edit(topic: str, values: dict[str, Any]) -> dict[str, Any]:
        if topic == "/hev/drive_demand" and values["step"] == 4:
            values["p_d_w"], values["speed_mps"] = math.nan, -3.0
        return values

    return copy_bag(good, path, edit)


def _corrupt(data: bytes) -> bytes:
    damaged = bytearray(data)
    middle = len(damaged) // 3
    damaged[middle : middle + 16] = bytes(16)
    return bytes(damaged)


BagMaker = Callable[[Path, Path], Path]
BAD_BAGS: list[tuple[str, BagMaker, str]] = [
    ("empty", lambda p, g: _write(p, b""), "empty file"),
    ("random-bytes", lambda p, g: _write(p, random.Random(7).randbytes(3000)), "not an MCAP"),
    ("cut-in-header", lambda p, g: _write(p, g.read_bytes()[:12]), "truncated"),
    ("cut-before-first-chunk", lambda p, g: _write(p, g.read_bytes()[:200]), "truncated"),
    ("corrupt-chunk", lambda p, g: _write(p, _corrupt(g.read_bytes())), "corrupt"),
    ("text-file", lambda p, g: _write(p, b"time_s,speed_mps\n0,0\n"), "not an MCAP"),
    ("only-clock", lambda p, g: _clock_bag(p), "/hev/drive_demand"),
    ("short-demand-schema", lambda p, g: _short_demand_bag(p), "accel_mps2"),
    (
        "protobuf-schema",
        lambda p, g: _raw_bag(p, {"/hev/drive_demand": ("x.Y", "protobuf", "", [])}),
        "schema encoding 'protobuf'",
    ),
    ("non-finite-demand", _non_finite_bag, "non-finite"),
    ("directory-without-bag", lambda p, g: _mkdir(p), "without .mcap"),
    ("broken-metadata", lambda p, g: _broken_metadata(p, g), "metadata"),
    ("missing", lambda p, g: p, "no such file"),
]


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _mkdir(path: Path) -> Path:
    path.mkdir()
    (path / "notes.txt").write_text("not a bag\n")
    return path


def _clock_bag(path: Path) -> Path:
    with BagWriter(path) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.write_dict("/clock", {"clock": {"sec": 1}}, 1)
    return path


def _broken_metadata(path: Path, good: Path) -> Path:
    path.mkdir()
    shutil.copy(good, path / f"{path.name}_0.mcap")
    (path / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    return path


@pytest.mark.parametrize(("name", "make", "words"), BAD_BAGS, ids=[c[0] for c in BAD_BAGS])
def test_compare_refuses_a_bad_recording(
    name: str,
    make: BagMaker,
    words: str,
    tmp_path: Path,
    work: dict[str, Path],
    outputs: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
) -> None:
    bag = make(tmp_path / f"{name}.mcap", work["rec"])
    _, lines = _fails(["compare", str(bag), "--out", str(outputs["out"])], capsys, words)
    assert lines[-1].startswith("hev-em: error:") and bag.stem in lines[-1], lines
    assert len(lines) == 1, lines
    outputs["intact"]()


# -- vehicle files ----------------------------------------------------------------------------
def _vehicle(
    mutate: Callable[[dict[str, Any]], Any], base: Path | None = None
) -> Callable[[Path], Path]:
    def make(path: Path) -> Path:
        data = yaml.safe_load((base or default_vehicle_path()).read_text(encoding="utf-8"))
        mutate(data)
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
        return path

    return make


BAD_VEHICLES: list[tuple[str, Callable[[Path], Path], str]] = [
    ("missing-key", _vehicle(lambda d: d["battery"].pop("e_cap_j")), "battery.e_cap_j"),
    ("missing-section", _vehicle(lambda d: d.pop("engine")), "engine"),
    ("negative-c_r", _vehicle(lambda d: d["chassis"].__setitem__("c_r", -0.1)), "chassis.c_r"),
    ("soe0-above-1", _vehicle(lambda d: d["battery"].__setitem__("soe0", 1.5)), "soe0"),
    ("mass-text", _vehicle(lambda d: d["chassis"].__setitem__("mass_kg", "heavy")), "mass_kg"),
    ("nan-gain", _vehicle(lambda d: d["strategy"].__setitem__("k_p_gpj", math.nan)), "k_p_gpj"),
    ("unknown-key", _vehicle(lambda d: d.__setitem__("colour", "red")), "colour"),
    # The switches beyond the paper's idealisations (docs/idealisations.md).
    ("layout-p3", _vehicle(lambda d: d.__setitem__("layout", "p3")), "'layout'"),
    (
        "efficiency-0",
        _vehicle(lambda d: d["transmission"].__setitem__("efficiency", 0.0)),
        "transmission.efficiency",
    ),
    (
        "efficiency-above-1",
        _vehicle(lambda d: d["transmission"].__setitem__("efficiency", 1.02)),
        "transmission.efficiency",
    ),
    (
        "drag-on-p2",
        _vehicle(lambda d: d.update(layout="p2", engine={**d["engine"], "drag_when_off": True})),
        "engine.drag_when_off",
    ),
    (
        "drag-on-power-split",
        _vehicle(
            lambda d: d["engine"].__setitem__("drag_when_off", True),
            default_vehicle_path().parent / "sp_hev.yaml",
        ),
        "engine.drag_when_off",
    ),
    (
        "layout-on-series",
        _vehicle(
            lambda d: d.__setitem__("layout", "p2"), default_vehicle_path().parent / "s_hev.yaml"
        ),
        "'layout'",
    ),
    ("not-yaml", lambda p: _write(p, b"battery: [1, 2\n"), "not valid YAML"),
    ("a-list", lambda p: _write(p, b"- 1\n- 2\n"), "mapping"),
]


@pytest.mark.parametrize(("name", "make", "key"), BAD_VEHICLES, ids=[c[0] for c in BAD_VEHICLES])
def test_simulate_names_the_bad_vehicle_key(
    name: str,
    make: Callable[[Path], Path],
    key: str,
    tmp_path: Path,
    work: dict[str, Path],
    outputs: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = make(tmp_path / f"{name}.yaml")
    argv = ["simulate", "--cycle", str(work["cycle"]), "--vehicle", str(path)]
    argv += ["--out", str(outputs["out"]), "--record", str(outputs["rec"])]
    _, lines = _fails(argv, capsys, key)
    assert lines[-1].startswith("hev-em: error:") and len(lines) == 1, lines
    outputs["intact"]()


# -- cycle files ------------------------------------------------------------------------------
BAD_CYCLES: list[tuple[str, bytes, str]] = [
    ("negative-speed", b"time_s,speed_mps\n0,0\n1,-3\n2,0\n", ":3"),
    ("not-a-number", b"time_s,speed_mps\n0,0\n1,fast\n2,0\n", ":3"),
    ("nan-speed", b"time_s,speed_mps\n0,0\n1,nan\n2,0\n", ":3"),
    ("inf-speed", b"time_s,speed_mps\n0,0\n1,inf\n2,0\n", ":3"),
    ("missing-column", b"time_s\n0\n1\n", "speed_mps"),
    ("unknown-column", b"time_s,speed_mps,colour\n0,0,red\n1,1,red\n", "colour"),
    ("time-backwards", b"time_s,speed_mps\n0,0\n2,1\n1,1\n", ":4"),
    ("too-many-values", b"time_s,speed_mps\n0,0\n1,1,1\n", ":3"),
    ("gear-the-car-lacks", b"time_s,speed_mps,gear\n0,0,0\n1,1,9\n2,1,9\n", "gear 9"),
    ("negative-gear", b"time_s,speed_mps,gear\n0,0,0\n1,1,-1\n2,1,1\n", ":3"),
    ("empty", b"", "empty"),
    ("header-only", b"time_s,speed_mps\n", "no data"),
    ("not-utf8", b"time_s,speed_mps\n0,0\n1,\xff\xfe\n", "UTF-8"),
]


@pytest.mark.parametrize(("name", "text", "words"), BAD_CYCLES, ids=[c[0] for c in BAD_CYCLES])
def test_simulate_names_the_bad_cycle_line(
    name: str,
    text: bytes,
    words: str,
    tmp_path: Path,
    outputs: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = _write(tmp_path / f"{name}.csv", text)
    argv = ["simulate", "--cycle", str(path)]
    argv += ["--out", str(outputs["out"]), "--record", str(outputs["rec"])]
    _, lines = _fails(argv, capsys, words, path.stem)
    assert lines[-1].startswith("hev-em: error:") and len(lines) == 1, lines
    outputs["intact"]()


# -- arguments and output paths ---------------------------------------------------------------
BAD_ARGS: list[tuple[str, list[str], str]] = [
    ("unknown-command", ["frob"], "invalid choice"),
    ("unknown-option", ["simulate", "--bogus"], "unrecognized arguments"),
    ("soe0-text", ["simulate", "--soe0", "abc"], "not a number"),
    ("soe0-above-1", ["simulate", "--soe0", "2"], "[0, 1]"),
    ("soe0-outside-window", ["simulate", "--soe0", "0.99"], "SOE window"),
    ("lambda-nan", ["simulate", "--strategy", "ecms", "--lambda", "nan"], "finite"),
    ("lambda-without-ecms", ["simulate", "--lambda", "1e-5"], "--strategy ecms"),
    ("unknown-strategy", ["simulate", "--strategy", "fuzzy"], "invalid choice"),
    ("unknown-mode", ["simulate", "--modes", "MA,XY"], "XY"),
    ("unknown-cycle", ["simulate", "--cycle", "nowhere"], "nowhere"),
    ("dp-resolution", ["dp", "--resolution", "0.5"], "--resolution"),
    ("dp-end", ["dp", "--end", "maybe"], "invalid choice"),
    ("compare-without-bag", ["compare"], "BAG"),
]


@pytest.mark.parametrize(("name", "argv", "words"), BAD_ARGS, ids=[c[0] for c in BAD_ARGS])
def test_bad_argument_is_one_clear_error(
    name: str,
    argv: list[str],
    words: str,
    outputs: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
) -> None:
    extra = ["--out", str(outputs["out"])]
    if argv[0] == "simulate":
        extra += ["--record", str(outputs["rec"])]
    _fails(argv + extra if argv[0] != "frob" else argv, capsys, words)
    outputs["intact"]()


def test_bad_output_paths_write_nothing(
    tmp_path: Path, work: dict[str, Path], outputs: dict[str, Any], capsys: Any
) -> None:
    """--out on a file, --record on a directory or under a file: refused before the run,
    so --out's files stay as they were (a bad --record once replaced them first)."""
    a_file = outputs["out"] / "result.json"
    cycle = ["simulate", "--cycle", str(work["cycle"])]
    _fails([*cycle, "--out", str(a_file)], capsys, "not a directory")
    _fails([*cycle, "--out", str(a_file / "sub")], capsys, "result.json")
    for record in (outputs["out"], a_file / "x.mcap"):
        _fails([*cycle, "--out", str(outputs["out"]), "--record", str(record)], capsys, "--record")
    outputs["intact"]()


# -- the nodes --------------------------------------------------------------------------------
def _node_fails(proc: Any, exe: str, *words: str) -> str:
    assert proc.wait(60.0) == 2, proc.stderr()
    err = proc.stderr()
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip() and "[rcl]:" not in ln]
    assert len(lines) == 1 and lines[0].startswith(f"{exe}: error:"), err
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def test_nodes_refuse_bad_files_and_leave_outputs_alone(
    ros_domain_id: int, spawn: Any, tmp_path: Path, work: dict[str, Path], outputs: Any
) -> None:
    vehicle = _vehicle(lambda d: d["battery"].pop("e_cap_j"))(tmp_path / "v.yaml")
    _node_fails(spawn("em_node", "-p", f"vehicle:={vehicle}"), "em_node", "battery.e_cap_j")
    cycle = _write(tmp_path / "c.csv", b"time_s,speed_mps\n0,0\n1,-3\n")
    _node_fails(spawn("plant_sim_node", "-p", f"cycle:={cycle}"), "plant_sim_node", "c.csv:3")

    replay = ("-p", "topics:=['/hev/drive_demand', '/hev/battery']")
    short = _short_demand_bag(tmp_path / "short.mcap")
    _node_fails(
        spawn("bag_player_node", "-p", f"path:={short}", *replay),
        "bag_player_node",
        "DriveDemand is not the installed one",
    )
    corrupt = _write(tmp_path / "corrupt.mcap", _corrupt(work["rec"].read_bytes()))
    _node_fails(
        spawn("bag_player_node", "-p", f"path:={corrupt}", *replay), "bag_player_node", "corrupt"
    )

    # The logger never writes over what it was not told to, nor over what is not its bag.
    _node_fails(
        spawn("mcap_logger_node", "-p", f"path:={outputs['rec']}"), "mcap_logger_node", "exists"
    )
    _node_fails(
        spawn("mcap_logger_node", "-p", f"path:={outputs['out']}", "-p", "overwrite:=true"),
        "mcap_logger_node",
        "not replaced",
    )
    outputs["intact"]()
