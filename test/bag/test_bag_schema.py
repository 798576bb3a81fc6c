"""ros2msg schema text: rosbag2's exact layout, dependency blocks, and that decoders parse it."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from bag_helpers import ALL_TYPES
from mcap_ros2._dynamic import generate_dynamic
from rosbags.interfaces import Nodetype

from hev_em.bag import schema
from hev_em.bag.schema import (
    DELIMITER,
    SchemaError,
    find_msg_file,
    msg_text,
    parse_fields,
    parse_schema_text,
    schema_text,
    type_description_hash,
)

EXPECTED_DEPS = {
    "hev_em_msgs/msg/DriveDemand": ["std_msgs/Header", "builtin_interfaces/Time"],
    "hev_em_msgs/msg/StorageState": ["std_msgs/Header", "builtin_interfaces/Time"],
    "hev_em_msgs/msg/EmCommand": ["std_msgs/Header", "builtin_interfaces/Time"],
    "hev_em_msgs/msg/PlantState": ["std_msgs/Header", "builtin_interfaces/Time"],
    "rosgraph_msgs/msg/Clock": ["builtin_interfaces/Time"],
    "diagnostic_msgs/msg/DiagnosticArray": [
        "diagnostic_msgs/DiagnosticStatus",
        "diagnostic_msgs/KeyValue",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ],
}


@pytest.fixture(autouse=True)
def _fresh_caches() -> Iterator[None]:
    schema.clear_caches()
    yield
    schema.clear_caches()


def _blocks(text: str) -> list[str]:
    return text.split(f"\n{DELIMITER}\n")


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_schema_starts_with_own_definition_then_dependency_blocks(type_name: str) -> None:
    text = schema_text(type_name)
    blocks = _blocks(text)
    assert blocks[0] == msg_text(type_name)
    names = []
    for block in blocks[1:]:
        first, _, body = block.partition("\n")
        assert first.startswith("MSG: "), block[:40]
        names.append(first[len("MSG: ") :])
        assert body == msg_text(first[len("MSG: ") :])
    assert names == EXPECTED_DEPS[type_name]
    for line in text.splitlines():
        if set(line) == {"="}:
            assert len(line) == 80


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_mcap_ros2_parses_schema(type_name: str) -> None:
    decoders = generate_dynamic(type_name, schema_text(type_name))
    assert type_name in decoders
    short = type_name.replace("/msg/", "/")
    for dep in EXPECTED_DEPS[type_name]:
        assert dep in decoders
    assert short in decoders


def test_full_names_option_writes_pkg_msg_type() -> None:
    text = schema_text("hev_em_msgs/msg/EmCommand", full_names=True)
    assert "\nMSG: std_msgs/msg/Header\n" in text
    assert "\nMSG: builtin_interfaces/msg/Time\n" in text
    assert "hev_em_msgs/msg/EmCommand" in generate_dynamic("hev_em_msgs/msg/EmCommand", text)


def test_layout_is_byte_identical_to_rosbag2(tmp_path: Path) -> None:
    """rosbag2's own unit test case (test_local_message_definition_source.cpp)."""
    msg_dir = tmp_path / "demo_msgs" / "msg"
    msg_dir.mkdir(parents=True)
    (msg_dir / "ComplexMsg.msg").write_text("demo_msgs/BasicMsg b\n")
    (msg_dir / "BasicMsg.msg").write_text("float32 c\n")
    text = schema_text("demo_msgs/msg/ComplexMsg", search_path=[tmp_path])
    assert text == f"demo_msgs/BasicMsg b\n\n{DELIMITER}\nMSG: demo_msgs/BasicMsg\nfloat32 c\n"


def test_dependencies_sorted_depth_first_each_once(tmp_path: Path) -> None:
    msg_dir = tmp_path / "demo_msgs" / "msg"
    msg_dir.mkdir(parents=True)
    (msg_dir / "Top.msg").write_text(
        "# a comment naming demo_msgs/Nope\n"
        "Zed z\n"
        "demo_msgs/Alpha[] alphas  # bare and qualified names\n"
        "Alpha[3] fixed\n"
        "uint8 CONST=1\n"
        "string<=8 short_text\n"
        "int32[<=4] bounded\n"
    )
    (msg_dir / "Alpha.msg").write_text("Leaf leaf\nfloat64 x\n")
    (msg_dir / "Zed.msg").write_text("Leaf leaf\n")
    (msg_dir / "Leaf.msg").write_text("bool b\n")
    text = schema_text("demo_msgs/Top", search_path=[tmp_path])
    assert [line for line in text.splitlines() if line.startswith("MSG: ")] == [
        "MSG: demo_msgs/Alpha",
        "MSG: demo_msgs/Leaf",
        "MSG: demo_msgs/Zed",
    ]
    fields = dict(parse_fields("demo_msgs/Top", search_path=[tmp_path]))
    assert list(fields) == ["z", "alphas", "fixed", "short_text", "bounded"]
    alpha = (Nodetype.NAME, "demo_msgs/msg/Alpha")
    assert fields["alphas"] == (Nodetype.SEQUENCE, (alpha, 0))  # unbounded sequence
    assert fields["fixed"] == (Nodetype.ARRAY, (alpha, 3))  # fixed size 3, not a bound
    assert fields["bounded"] == (Nodetype.SEQUENCE, ((Nodetype.BASE, ("int32", 0)), 4))
    assert fields["short_text"] == (Nodetype.BASE, ("string", 8))  # not an array
    assert "demo_msgs/msg/Top" in generate_dynamic("demo_msgs/msg/Top", text)


def test_parse_schema_text_reads_both_msg_line_spellings() -> None:
    for full in (False, True):
        text = schema_text("diagnostic_msgs/msg/DiagnosticArray", full_names=full)
        types = parse_schema_text("diagnostic_msgs/msg/DiagnosticArray", text)
        assert list(types) == [
            "diagnostic_msgs/msg/DiagnosticArray",
            "diagnostic_msgs/msg/DiagnosticStatus",
            "diagnostic_msgs/msg/KeyValue",
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
        ]
        status = dict(types["diagnostic_msgs/msg/DiagnosticStatus"])
        assert status["level"] == (Nodetype.BASE, ("byte", 0))
        key_value = (Nodetype.NAME, "diagnostic_msgs/msg/KeyValue")
        assert status["values"] == (Nodetype.SEQUENCE, (key_value, 0))


def test_unknown_and_malformed_names_raise_schema_error() -> None:
    with pytest.raises(SchemaError, match="no_such_msgs/msg/Nothing"):
        schema_text("no_such_msgs/msg/Nothing")
    for bad in ("EmCommand", "hev_em_msgs/msg/Em-Command", "a/b/c/d", ""):
        with pytest.raises(SchemaError, match="not a ROS message type name"):
            schema_text(bad)


def test_short_and_full_names_are_the_same_type() -> None:
    assert schema_text("std_msgs/Header") == schema_text("std_msgs/msg/Header")
    assert find_msg_file("hev_em_msgs/EmCommand").name == "EmCommand.msg"


def test_fallback_without_ament_prefix_path(monkeypatch: pytest.MonkeyPatch) -> None:
    expected = schema_text("hev_em_msgs/msg/PlantState")
    schema.clear_caches()
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert find_msg_file("std_msgs/msg/Header").is_file()
    assert find_msg_file("hev_em_msgs/msg/PlantState").is_file()
    assert schema_text("hev_em_msgs/msg/PlantState") == expected


def test_repo_msg_defs_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without any installed copy, hev_em_msgs comes from the repo's msg_defs/msg."""
    monkeypatch.setattr(schema, "default_search_path", lambda: [])
    path = find_msg_file("hev_em_msgs/msg/EmCommand")
    assert path.parent.parent.name == "msg_defs"


def test_type_description_hash() -> None:
    assert type_description_hash("hev_em_msgs/msg/EmCommand").startswith("RIHS01_")
    assert type_description_hash("std_msgs/msg/Header").startswith("RIHS01_")
    assert type_description_hash("no_such_msgs/msg/Nothing") == ""


def test_results_are_cached() -> None:
    first = schema_text("rosgraph_msgs/msg/Clock")
    assert schema_text("rosgraph_msgs/msg/Clock") is first
