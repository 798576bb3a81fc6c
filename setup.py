"""ament_python package ``hev_em``: the energy-management controller, plant simulator and tools.

The console scripts land in ``lib/hev_em`` (see setup.cfg), where ``ros2 run hev_em <exe>``
looks for them.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = "hev_em"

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
    name=PACKAGE_NAME,
    version="0.1.0",
    description="ROS 2 supervisory energy management for hybrid electric vehicles (ECMS, DP)",
    license="Apache-2.0",
    maintainer="hev_em developers",
    maintainer_email="dev@hev-em.org",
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
