"""The import graph runs one way (README.md, "Architecture"): a module imports only from its
own layer or the layers below, at module level or inside a function alike, and the core below
the nodes imports no ROS."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Bottom to top. A package's rank bounds what it may import.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("hev_em.share",),
    ("hev_em.bag",),
    ("hev_em.cycles",),
    ("hev_em.model",),
    ("hev_em.strategy",),
    ("hev_em.sim",),
    ("hev_em.messages",),
    ("hev_em.dp",),
    ("hev_em.analysis",),
    ("hev_em.nodes",),
    ("hev_em_sim",),
    ("hev_em.api", "hev_em.cli", "hev_em.__main__"),
)

#: The layers that must run without ROS installed.
PURE_CORE_TOP = "hev_em.analysis"
ROS_MODULES = ("rclpy", "hev_em_msgs", "rosidl_runtime_py", "builtin_interfaces", "std_msgs")
MAX_MODULE_LINES = 450


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _rank(module: str) -> int | None:
    for i, group in enumerate(LAYERS):
        if any(module == g or module.startswith(g + ".") for g in group):
            return i
    return None


def _imports(path: Path) -> Iterator[tuple[int, str]]:
    """(line, imported module) for every import statement, however deeply nested."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module
            for alias in node.names:  # `from hev_em import nodes` imports hev_em.nodes
                yield node.lineno, f"{node.module}.{alias.name}"


def _sources() -> list[Path]:
    files = sorted((ROOT / "hev_em").rglob("*.py")) + sorted((ROOT / "hev_em_sim").rglob("*.py"))
    return [f for f in files if f.name != "__init__.py" or f.parent.name != "hev_em"]


def test_every_package_has_a_layer() -> None:
    unranked = {_module_name(f) for f in _sources() if _rank(_module_name(f)) is None}
    assert not unranked, f"modules outside every layer: {sorted(unranked)}"


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_run_downward(path: Path) -> None:
    me = _module_name(path)
    my_rank = _rank(me)
    assert my_rank is not None
    upward = []
    for line, target in _imports(path):
        rank = _rank(target)
        if rank is not None and rank > my_rank:
            upward.append(f"{path.name}:{line} imports {target}")
    assert not upward, "imports that run up the layers: " + "; ".join(upward)


def _core_sources() -> list[Path]:
    top = _rank(PURE_CORE_TOP)
    assert top is not None
    return [f for f in _sources() if (_rank(_module_name(f)) or 0) <= top]


@pytest.mark.parametrize("path", _core_sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_core_imports_no_ros(path: Path) -> None:
    ros = [f"{line}: {t}" for line, t in _imports(path) if t.split(".")[0] in ROS_MODULES]
    assert not ros, f"{path.name} imports ROS: {ros}"


def test_no_module_over_the_size_limit() -> None:
    trees = ("hev_em", "hev_em_sim", "test", "bench", "tools")
    sizes = {
        str(f.relative_to(ROOT)): len(f.read_text(encoding="utf-8").splitlines())
        for t in trees
        for f in (ROOT / t).rglob("*.py")
    }
    big = {f: n for f, n in sizes.items() if n > MAX_MODULE_LINES}
    assert not big, f"modules over {MAX_MODULE_LINES} lines: {big}"
