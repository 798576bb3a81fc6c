"""launch/hev_em.launch.py names only executables and files the package installs.

The ROS wheels here have no launch or launch_ros, so the file is read two ways: its imports
(ast), and its generate_launch_description() run against small stand-ins for the launch API
that record what each Node would start, with the plain install's share directory as the
package's. Whether launch_ros itself accepts the description is left to a ROS install.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
import types
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from plain_install import ROOT, PlainInstall

from hev_em.messages import topics
from hev_em.share import default_vehicle_path

LAUNCH_FILE = ROOT / "launch" / "hev_em.launch.py"
#: What the launch file may import: the launch API, the ament index, hev_em, the stdlib.
ALLOWED_IMPORTS = ("launch", "launch_ros", "ament_index_python", "hev_em", "os", "typing")


@dataclass
class Context:
    """Stands in for launch.LaunchContext: the launch arguments' values."""

    launch_configurations: dict[str, str] = field(default_factory=dict)


class Recorded:
    """Stands in for a launch action: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class Configuration(Recorded):
    def perform(self, context: Context) -> str:
        return context.launch_configurations[self.args[0]]  # KeyError: an undeclared argument


def _stand_ins() -> dict[str, types.ModuleType]:
    mods = {n: types.ModuleType(n) for n in ("launch", "launch.actions", "launch.substitutions")}
    mods |= {n: types.ModuleType(n) for n in ("launch_ros", "launch_ros.actions")}
    mods["launch"].LaunchContext = Context  # type: ignore[attr-defined]
    mods["launch"].LaunchDescription = Recorded  # type: ignore[attr-defined]
    mods["launch.actions"].DeclareLaunchArgument = Recorded  # type: ignore[attr-defined]
    mods["launch.actions"].OpaqueFunction = Recorded  # type: ignore[attr-defined]
    mods["launch.substitutions"].LaunchConfiguration = Configuration  # type: ignore[attr-defined]
    mods["launch_ros.actions"].Node = Recorded  # type: ignore[attr-defined]
    return mods


@pytest.fixture
def launch_module(
    plain_install: PlainInstall, monkeypatch: pytest.MonkeyPatch
) -> Iterator[types.ModuleType]:
    for name, mod in _stand_ins().items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location("hev_em_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "get_package_share_directory", lambda pkg: str(plain_install.share))
    yield module


def _nodes(module: types.ModuleType, **arguments: str) -> dict[str, dict[str, Any]]:
    """Run the description with these launch arguments: {executable: Node keywords}."""
    description = module.generate_launch_description()
    (entities,) = description.args
    declared = {e.args[0]: e.kwargs["default_value"] for e in entities if e.args}
    assert set(arguments) <= set(declared), set(arguments) - set(declared)
    (opaque,) = [e for e in entities if "function" in e.kwargs]
    context = Context({**declared, **arguments})
    nodes = [n.kwargs for n in opaque.kwargs["function"](context)]
    return {n["executable"]: n for n in nodes}


def _files(node: dict[str, Any]) -> list[Path]:
    return [Path(p) for p in node["parameters"] if isinstance(p, str)]


def _overrides(node: dict[str, Any]) -> dict[str, Any]:
    (values,) = [p for p in node["parameters"] if isinstance(p, dict)]
    return values


def test_imports_only_the_launch_api_the_index_and_hev_em() -> None:
    tree = ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"))
    imported = [
        alias.name if isinstance(n, ast.Import) else (n.module or "")
        for n in ast.walk(tree)
        if isinstance(n, ast.Import | ast.ImportFrom)
        for alias in n.names
    ]
    bad = [m for m in imported if m.split(".")[0] not in (*ALLOWED_IMPORTS, "__future__")]
    assert not bad, bad


@pytest.mark.parametrize(
    "arguments",
    [
        {},
        {"record": "run.mcap", "namespace": "car1"},
        {"with_plant": "false", "drive_demand_topic": "/mycar/demand"},
    ],
    ids=["defaults", "record-namespaced", "own-plant"],
)
def test_names_only_installed_executables_and_files(
    launch_module: types.ModuleType, plain_install: PlainInstall, arguments: dict[str, str]
) -> None:
    nodes = _nodes(launch_module, **arguments)
    for exe, node in nodes.items():
        assert node["package"] == "hev_em"
        assert (plain_install.exe_dir / exe).is_file(), f"{exe} is not installed"
        for path in _files(node):
            assert path.is_file() and path.is_relative_to(plain_install.share), path
        assert node["namespace"] == arguments.get("namespace", "")
    assert set(nodes) == {"em_node"} | (
        set() if arguments.get("with_plant") == "false" else {"plant_sim_node"}
    ) | ({"mcap_logger_node"} if arguments.get("record") else set())


def test_defaults_are_the_shipped_parameter_files_on_sim_time(
    launch_module: types.ModuleType, plain_install: PlainInstall
) -> None:
    nodes = _nodes(launch_module)
    config = plain_install.share / "config"
    assert _files(nodes["em_node"]) == [config / "em_node.yaml"]
    assert _files(nodes["plant_sim_node"]) == [config / "plant_sim_node.yaml"]
    # an argument left '' keeps the file's value: nothing is set on top but the clock
    assert _overrides(nodes["em_node"]) == {"use_sim_time": True}
    assert _overrides(nodes["plant_sim_node"]) == {}
    assert all(n["remappings"] == [] for n in nodes.values())


def test_arguments_set_parameters_remaps_and_the_recorder(
    launch_module: types.ModuleType, tmp_path: Path
) -> None:
    own = tmp_path / "my_em.yaml"
    own.write_text("em_node:\n  ros__parameters:\n    stale_timeout_s: 5.0\n")
    nodes = _nodes(
        launch_module,
        em_params_file=str(own),
        vehicle="config/s_hev.yaml",
        strategy="ecms",
        cycle="wltc3b",
        record="out.mcap",
        use_sim_time="false",
        battery_topic="/car1/storage",
    )
    assert _files(nodes["em_node"]) == [own]
    assert _overrides(nodes["em_node"]) == {
        "vehicle": "config/s_hev.yaml",
        "strategy": "ecms",
        "use_sim_time": False,
    }
    plant = _overrides(nodes["plant_sim_node"])
    assert plant["cycle"] == "wltc3b" and plant["min_subscribers"] == 2
    logger = nodes["mcap_logger_node"]
    assert _files(logger) == []
    assert _overrides(logger)["path"] == "out.mcap"
    assert _overrides(logger)["vehicle"] == "config/s_hev.yaml"
    for node in nodes.values():
        assert node["remappings"] == [(topics.BATTERY, "/car1/storage")]


def test_the_recorder_carries_the_bundled_vehicle_by_default(
    launch_module: types.ModuleType,
) -> None:
    logger = _nodes(launch_module, record="out.mcap")["mcap_logger_node"]
    assert _overrides(logger)["vehicle"] == str(default_vehicle_path())
