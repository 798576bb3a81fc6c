"""Helpers of the reliability suite (imported by name; test/reliability is on sys.path).

Node processes with their output in files rather than pipes (a chatty node can never block
on a full pipe while a test waits for it), the load bench as a module, a cycle CSV writer.
"""

from __future__ import annotations

import importlib.util
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import IO, Any

REPO = Path(__file__).resolve().parents[2]


def load_bench() -> ModuleType:
    """bench/bench_logger_load.py as a module: the load run and its /proc helpers."""
    name = "bench_logger_load"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, REPO / "bench" / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


@dataclass
class NodeProcess:
    """A node executable running in a subprocess, its stdout/stderr in files."""

    name: str
    popen: subprocess.Popen[bytes]
    out_path: Path
    err_path: Path
    _files: list[IO[bytes]] = field(default_factory=list)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def signal(self, sig: int) -> None:
        if self.alive():
            self.popen.send_signal(sig)

    def wait(self, timeout_s: float = 20.0) -> int:
        """Exit code (negative: killed by that signal)."""
        return self.popen.wait(timeout=timeout_s)

    def stop(self, timeout_s: float = 20.0) -> int:
        """SIGINT, as Ctrl-C would; SIGKILL if it does not exit in time."""
        self.signal(signal.SIGINT)
        try:
            return self.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise

    def stderr(self) -> str:
        for f in self._files:
            f.flush()
        return self.err_path.read_text(encoding="utf-8", errors="replace")

    def close(self) -> None:
        for f in self._files:
            f.close()
        self._files.clear()


def wait_for(predicate: Callable[[], Any], timeout_s: float, poll_s: float = 0.05) -> bool:
    """Poll ``predicate`` (no executor) until it is true or the time is up."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            return bool(predicate())
        time.sleep(poll_s)
    return True
