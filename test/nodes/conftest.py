"""Helpers of the node tests: installed executables, a short cycle, offline references.

The ROS isolation (ROS_DOMAIN_ID per module, loopback) comes from test/conftest.py.
"""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from file_makers import write_cycle_csv
from ros_fixtures import executable, executor  # noqa: F401

#: A 40 s trace: launch, cruise at 10 m/s, brake to a stop (1 s grid, as the loader wants).
SHORT_SPEEDS_MPS = (
    [0.0] * 3
    + [float(i) for i in range(1, 11)]
    + [10.0] * 12
    + [float(v) for v in range(9, -1, -1)]
    + [0.0] * 5
)


@pytest.fixture(scope="session")
def short_cycle_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_cycle_csv(tmp_path_factory.mktemp("cycles") / "short.csv", SHORT_SPEEDS_MPS)


@pytest.fixture
def processes() -> Iterator[Callable[..., subprocess.Popen[str]]]:
    """Start node executables; any still running at the end get SIGINT, then SIGKILL."""
    started: list[subprocess.Popen[str]] = []

    def start(name: str, *ros_args: str) -> subprocess.Popen[str]:
        args = [executable(name)]
        if ros_args:
            args += ["--ros-args", *ros_args]
        proc = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            text=True,
            env=dict(os.environ),
        )
        started.append(proc)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.send_signal(2)
    deadline = time.monotonic() + 10.0
    for proc in started:
        try:
            proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
