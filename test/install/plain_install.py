"""A plain (copying) colcon build of hev_em into a temporary directory, as apt or a .deb lays
it out, and a clean environment that sees that install and not the checkout.

hev_em is built by `make plain-build` (the Makefile's colcon flags) alone: hev_em_msgs, a
CMake package whose install does not depend on --symlink-install, comes from the workspace
this session runs in (its prefix only, not the checkout's hev_em).
"""

from __future__ import annotations

import os
import shlex
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class PlainInstall:
    """Where the plain build put hev_em, and how to run its executables from elsewhere."""

    base: Path  # holds build/, install/, log/
    elsewhere: Path  # an empty working directory outside the checkout

    @property
    def prefix(self) -> Path:
        return self.base / "install" / "hev_em"

    @property
    def share(self) -> Path:
        return self.prefix / "share" / "hev_em"

    @property
    def exe_dir(self) -> Path:
        return self.prefix / "lib" / "hev_em"

    def env(self) -> dict[str, str]:
        """The venv, hev_em_msgs' prefix and this install; no trace of the checkout."""
        from ament_index_python.packages import get_package_prefix

        venv = ROOT / ".venv"
        keep = ("HOME", "ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION")
        env = {k: os.environ[k] for k in keep if k in os.environ}
        env.update(
            PATH=f"{venv / 'bin'}:/usr/bin:/bin",
            VIRTUAL_ENV=str(venv),
            AMENT_PREFIX_PATH=str(venv),
            CMAKE_PREFIX_PATH=str(venv),
            HEV_EM_MSGS_PREFIX=get_package_prefix("hev_em_msgs"),
        )
        return env

    def run(self, command: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
        """`command` (a shell line) in `elsewhere`, with the install's setup sourced."""
        return subprocess.run(
            ["bash", "-c", self.script(command)],
            cwd=self.elsewhere,
            env=self.env(),
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    def popen(self, command: str) -> subprocess.Popen[str]:
        """`command` started in `elsewhere` (exec'd, so a signal reaches it)."""
        return subprocess.Popen(
            ["bash", "-c", self.script(f"exec {command}")],
            cwd=self.elsewhere,
            env=self.env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def script(self, command: str) -> str:
        msgs = '"$HEV_EM_MSGS_PREFIX"'
        return "\n".join(
            [
                f"COLCON_CURRENT_PREFIX={msgs} source {msgs}/share/hev_em_msgs/package.bash",
                f"source {shlex.quote(str(self.base / 'install' / 'local_setup.bash'))}",
                f"export PATH={shlex.quote(str(self.exe_dir))}:$PATH",
                command,
            ]
        )
