"""Fixtures of the reliability suite; the helpers are in reliability_helpers.py.

The ROS isolation (a ROS_DOMAIN_ID per module, loopback discovery) comes from
test/conftest.py; processes started here inherit it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from reliability_helpers import NodeProcess
from ros_fixtures import executable, executor  # noqa: F401


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """``spawn(exe, *ros_args)`` starts a node; at the end any still running gets SIGINT,
    then SIGKILL after 10 s."""
    started: list[NodeProcess] = []
    log_dir = tmp_path / "logs"
    log_dir.mkdir(exist_ok=True)

    def start(name: str, *ros_args: str, env: dict[str, str] | None = None) -> NodeProcess:
        args = [executable(name)]
        if ros_args:
            args += ["--ros-args", *ros_args]
        n = sum(p.name == name for p in started)
        out_path = log_dir / f"{name}.{n}.out"
        err_path = log_dir / f"{name}.{n}.err"
        out_f, err_f = open(out_path, "wb"), open(err_path, "wb")  # noqa: SIM115
        popen = subprocess.Popen(
            args,
            stdout=out_f,
            stderr=err_f,
            stdin=subprocess.DEVNULL,
            env=dict(os.environ) if env is None else env,
        )
        proc = NodeProcess(name, popen, out_path, err_path, [out_f, err_f])
        started.append(proc)
        return proc

    yield start
    for proc in started:
        proc.signal(signal.SIGINT)
    deadline = time.monotonic() + 10.0
    for proc in started:
        try:
            proc.wait(max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            proc.popen.kill()
            proc.popen.wait()
        proc.close()
