"""The plain-install fixture of test/install (plain_install.py says what it builds)."""

from __future__ import annotations

import subprocess

import pytest
from plain_install import ROOT, PlainInstall

BUILD_TIMEOUT_S = 120.0


@pytest.fixture(scope="session")
def plain_install(tmp_path_factory: pytest.TempPathFactory) -> PlainInstall:
    """hev_em built without --symlink-install into a temporary directory."""
    base = tmp_path_factory.mktemp("plain")
    done = subprocess.run(
        ["make", "--no-print-directory", "-C", str(ROOT), "plain-build"]
        + [f"PLAIN_DIR={base}", f"PLAIN_PATHS={ROOT}"],
        capture_output=True,
        text=True,
        timeout=BUILD_TIMEOUT_S,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    elsewhere = base / "elsewhere"
    elsewhere.mkdir()
    return PlainInstall(base, elsewhere)
