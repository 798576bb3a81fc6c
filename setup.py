"""ament_python package ``hev_em``: the energy-management controller, plant simulator and tools.

The console scripts land in ``lib/hev_em`` (see setup.cfg), where ``ros2 run hev_em <exe>``
looks for them.
"""

import xml.etree.ElementTree as ET
from glob import glob

from setuptools import find_packages, setup


def _package_xml() -> dict[str, str]:
    """The package's name, version, description, maintainer and license: package.xml's, the
    one place they are written (colcon and rosdep read it too)."""
    root = ET.parse("package.xml").getroot()
    maintainer = root.find("maintainer")
    assert maintainer is not None, "package.xml has no <maintainer>"
    return {
        "name": root.findtext("name", "").strip(),
        "version": root.findtext("version", "").strip(),
        "description": " ".join(root.findtext("description", "").split()),
        "license": root.findtext("license", "").strip(),
        "maintainer": (maintainer.text or "").strip(),
        "maintainer_email": maintainer.get("email", ""),
    }


PACKAGE = _package_xml()
PACKAGE_NAME = PACKAGE["name"]

# One entry per executable; test/test_console_scripts.py reads this list.
CONSOLE_SCRIPTS = [
    "hev-em = hev_em.cli:main",
    "em_node = hev_em.nodes.em_node:main",
    "mcap_logger_node = hev_em.nodes.mcap_logger_node:main",
    "plant_sim_node = hev_em_sim.plant_sim_node:main",
    "bag_player_node = hev_em_sim.bag_player_node:main",
    "bringup = hev_em_sim.bringup:main",
]

setup(
    **PACKAGE,
    python_requires=">=3.11",
    packages=find_packages(
        include=["hev_em", "hev_em.*", "hev_em_sim", "hev_em_sim.*"],
        exclude=["test", "test.*"],
    ),
    package_data={"hev_em": ["cycles/data/*.csv"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE_NAME]),
        ("share/" + PACKAGE_NAME, ["package.xml"]),
        # The data files hev_em.share finds at run time: vehicles, node parameter files, launch.
        ("share/" + PACKAGE_NAME + "/config", sorted(glob("config/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/launch", sorted(glob("launch/*.launch.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
