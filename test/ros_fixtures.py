"""Fixtures and helpers shared by the node suites (test/nodes, test/reliability); their
conftest.py files import them by name (test/ is on sys.path)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest


def executable(name: str) -> str:
    """Where ``ros2 run hev_em <name>`` finds the executable."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix("hev_em")) / "lib" / "hev_em" / name
    assert path.is_file(), f"{path} missing: rebuild the workspace (make build)"
    return str(path)


def ros_params(**values: Any) -> list[str]:
    """``-p name:=value`` for each keyword (booleans as true/false)."""
    out: list[str] = []
    for name, value in values.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        out += ["-p", f"{name}:={text}"]
    return out


@pytest.fixture
def executor(rclpy_context: Any) -> Iterator[Any]:
    """A SingleThreadedExecutor on the test's context; its nodes are destroyed after."""
    from rclpy.executors import SingleThreadedExecutor

    exe = SingleThreadedExecutor(context=rclpy_context)
    try:
        yield exe
    finally:
        nodes = list(exe.get_nodes())
        exe.shutdown()
        for node in nodes:
            node.destroy_node()
