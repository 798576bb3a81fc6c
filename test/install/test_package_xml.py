"""package.xml names a rosdep key for every module the package and its tests import, and
rosdep/python.yaml defines each -pip key it uses."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml
from plain_install import ROOT

#: Top-level module -> its rosdep key. A new third-party import needs a row here and its key
#: in package.xml.
KEYS = {
    "numpy": "python3-numpy",
    "numba": "python3-numba-pip",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "zstandard": "python3-zstandard",
    "lz4": "python3-lz4",
    "pydantic": "python3-pydantic-pip",
    "mcap": "python3-mcap-pip",
    "mcap_ros2": "python3-mcap-ros2-support-pip",
    "rosbags": "python3-rosbags-pip",
    "ray": "python3-ray-pip",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "PIL": "python3-pil",
    **{
        ros: ros
        for ros in (
            "rclpy",
            "rcl_interfaces",
            "builtin_interfaces",
            "std_msgs",
            "diagnostic_msgs",
            "rosgraph_msgs",
            "lifecycle_msgs",
            "hev_em_msgs",
            "ament_index_python",
            "launch",
            "launch_ros",
        )
    },
}
RUN_TREES = ("hev_em", "hev_em_sim", "launch")
TEST_TREES = ("test",)
#: Importable names of this repository (its packages and the tests' helper modules).
LOCAL = {"hev_em", "hev_em_sim", "conftest"}


def _depends() -> dict[str, set[str]]:
    root = ET.parse(ROOT / "package.xml").getroot()
    out: dict[str, set[str]] = {}
    for el in root:
        if el.text:
            out.setdefault(el.tag, set()).add(el.text.strip())
    return out


def _imports(trees: tuple[str, ...]) -> set[str]:
    files = [f for t in trees for f in (ROOT / t).rglob("*.py")]
    local = LOCAL | {f.stem for f in files} | {f.parent.name for f in files}
    found: set[str] = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module.split(".")[0])
    # writer.py imports its compressor by name (importlib): lz4 is one
    found.add("lz4")
    return {m for m in found if m not in sys.stdlib_module_names and m not in local}


def test_every_run_time_import_has_an_exec_key() -> None:
    deps = _depends()
    run_keys = deps.get("depend", set()) | deps.get("exec_depend", set())
    modules = _imports(RUN_TREES)
    unknown = sorted(modules - set(KEYS))
    assert not unknown, f"imports without a rosdep key in KEYS: {unknown}"
    missing = sorted(KEYS[m] for m in modules if KEYS[m] not in run_keys)
    assert not missing, f"package.xml lacks exec_depend/depend: {missing}"


def test_every_test_import_has_a_key() -> None:
    deps = _depends()
    keys = set().union(*deps.values())
    benches = {f.stem for f in (ROOT / "bench").glob("*.py")}  # bench/, run from a test
    modules = _imports(TEST_TREES) - benches
    unknown = sorted(modules - set(KEYS))
    assert not unknown, f"test imports without a rosdep key in KEYS: {unknown}"
    missing = sorted(KEYS[m] for m in modules if KEYS[m] not in keys)
    assert not missing, f"package.xml lacks test_depend: {missing}"


def test_the_pip_keys_are_defined_here_with_pydantic_2() -> None:
    keys = set().union(*_depends().values())
    defined = yaml.safe_load((ROOT / "rosdep" / "python.yaml").read_text(encoding="utf-8"))
    pip_keys = {k for k in keys if k.endswith("-pip")}
    assert pip_keys <= set(defined), pip_keys - set(defined)
    for key in pip_keys:
        for os_name in ("debian", "ubuntu"):
            assert defined[key][os_name]["pip"]["packages"], (key, os_name)
    assert defined["python3-pydantic-pip"]["ubuntu"]["pip"]["packages"] == ["pydantic>=2,<3"]


def test_the_build_tool_is_declared() -> None:
    assert "ament_python" in _depends().get("buildtool_depend", set())
    assert Path(ROOT / "resource" / "hev_em").is_file()
