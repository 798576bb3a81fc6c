"""Where hev_em's data files are: the bundled vehicles and node parameter files (config/),
the launch file, package.xml. Every default path of the package is built here.

An install (``colcon build`` with or without ``--symlink-install``, a .deb, apt) puts them in
``<prefix>/share/hev_em`` and the Python package in ``<prefix>/lib/pythonX.Y/site-packages``;
a source run (a checkout on ``sys.path``, or ``--symlink-install``, whose share files link
back to the checkout) has them in the checkout beside the ``hev_em`` directory. The rule:

1. installed: the nearest directory above this package that is a prefix holding
   ``share/ament_index/resource_index/packages/hev_em`` (the marker the ament resource index
   and so ``ament_index_python.get_package_share_directory`` go by) gives
   ``<prefix>/share/hev_em``;
2. source: the checkout root above this package (it has ``package.xml`` and ``config/``).

This module sits below every layer and imports no ROS: the data files found are those of the
code that runs, never another install's on ``AMENT_PREFIX_PATH`` (an overlay's code does not
read an underlay's vehicles). In an installed layout the answer equals
``get_package_share_directory("hev_em")`` (test/structure/test_installed.py checks it).
"""

from __future__ import annotations

import functools
from pathlib import Path

PACKAGE = "hev_em"

#: The bundled default vehicle, the paper's mild parallel HEV (config/).
DEFAULT_VEHICLE = "p_hev_midsize.yaml"

#: Relative to a prefix: the ament resource-index marker of an installed package.
_MARKER = Path("share", "ament_index", "resource_index", "packages", PACKAGE)


class DataFilesError(FileNotFoundError):
    """Neither an installed share directory nor a checkout holds the package's data files."""


def _installed(package_dir: Path) -> Path | None:
    for prefix in package_dir.parents:
        if (prefix / _MARKER).is_file() and (prefix / "share" / PACKAGE).is_dir():
            return prefix / "share" / PACKAGE
    return None


def _checkout(package_dir: Path) -> Path | None:
    root = package_dir.parent
    if (root / "package.xml").is_file() and (root / "config").is_dir():
        return root
    return None


@functools.lru_cache(maxsize=1)
def share_dir() -> Path:
    """The directory that holds config/ (and launch/, package.xml) for this code."""
    package_dir = Path(__file__).resolve().parent
    found = _installed(package_dir) or _checkout(package_dir)
    if found is None:
        raise DataFilesError(
            f"hev_em's data files not found: no <prefix>/{_MARKER} above {package_dir} "
            f"(an install) and no package.xml and config/ in {package_dir.parent} (a checkout)"
        )
    return found


def config_path(name: str) -> Path:
    """A bundled file of config/ (a vehicle or a node's parameter file) by its file name."""
    return share_dir() / "config" / name


def default_vehicle_path() -> Path:
    """The bundled default vehicle file."""
    return config_path(DEFAULT_VEHICLE)
