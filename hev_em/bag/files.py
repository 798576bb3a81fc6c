"""Where a bag's bytes go: a hidden temporary renamed into place (atomic), or the target itself.

So a bag under its final name is either whole or, for a streaming writer, a prefix of whole
chunks; ``overwrite=True`` only ever replaces a bag, never another file or directory.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import yaml

METADATA_FILE = "metadata.yaml"


class Target:
    """The final and the temporary paths of one bag file (or bag directory)."""

    def __init__(self, mcap_path: Path, bag_dir: Path | None, *, atomic: bool, overwrite: bool):
        self.mcap_path, self.bag_dir, self.overwrite = mcap_path, bag_dir, overwrite
        self.path = bag_dir if bag_dir is not None else mcap_path
        self.tmp: Path | None = None  # what finish() renames into place; None when streaming
        if self.path.exists():
            if not overwrite:
                raise FileExistsError(f"{self.path} exists; pass overwrite=True to replace it")
            _check_replaceable(self.path, bag_dir=bag_dir is not None)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        parent, prefix = self.path.parent, f".{self.path.name}."
        if atomic and bag_dir is not None:
            self.tmp = Path(tempfile.mkdtemp(dir=parent, prefix=prefix, suffix=".partial"))
            self.write_path = self.tmp / mcap_path.name
        elif atomic:
            fd, tmp = tempfile.mkstemp(dir=parent, prefix=prefix, suffix=".partial")
            os.close(fd)
            self.tmp = self.write_path = Path(tmp)
        else:
            if self.path.exists():
                _remove(self.path)
            if bag_dir is not None:
                bag_dir.mkdir(parents=True)
            self.write_path = mcap_path

    def finish(self, metadata: dict[str, Any]) -> None:
        """Write metadata.yaml (directory mode), then rename the temporary into place."""
        if self.bag_dir is not None:
            (self.write_path.parent / METADATA_FILE).write_text(dump_yaml(metadata), "utf-8")
        src, dst, prefix = self.tmp, self.path, f".{self.path.name}."
        if src is None:
            return
        if dst.exists():
            if not self.overwrite:
                raise FileExistsError(f"{dst} appeared while writing; not replaced")
            if dst.is_dir() and not dst.is_symlink():
                trash = Path(tempfile.mkdtemp(dir=dst.parent, prefix=prefix, suffix=".old"))
                os.replace(dst, trash / dst.name)
                os.replace(src, dst)
                shutil.rmtree(trash, ignore_errors=True)
                return
        os.replace(src, dst)

    def discard(self) -> None:
        """Remove the temporary (atomic mode); a streaming target keeps what it holds."""
        if self.tmp is not None:
            with contextlib.suppress(OSError):
                _remove(self.tmp)


def _check_replaceable(target: Path, *, bag_dir: bool) -> None:
    """overwrite=True replaces a bag, never anything else: not a directory with a .mcap file,
    not a file with a bag directory, not a directory that holds more than a bag."""
    if target.is_symlink():
        return  # the link itself is replaced, not what it points to
    if not bag_dir:
        if target.is_dir():
            raise IsADirectoryError(f"{target} is a directory, not a bag file: not replaced")
        return
    if not target.is_dir():
        raise NotADirectoryError(f"{target} is not a bag directory: not replaced")
    others = sorted(
        p.name
        for p in target.iterdir()
        if not (p.is_file() and (p.suffix == ".mcap" or p.name == METADATA_FILE))
    )
    if others:
        shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
        raise FileExistsError(f"{target} holds more than a bag ({shown}): not replaced")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


class _IndentedDumper(yaml.SafeDumper):
    """Indents lists under their key, as yaml-cpp (rosbag2) does."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def dump_yaml(data: Any) -> str:
    """Block-style YAML in the given key order, lists indented: rosbag2's metadata layout."""
    return yaml.dump(
        data, Dumper=_IndentedDumper, sort_keys=False, default_flow_style=False, width=1 << 20
    )
