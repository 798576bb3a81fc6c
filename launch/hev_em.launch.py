"""The hev_em graph for a ROS 2 install with launch (apt, a .deb, a colcon workspace).

    ros2 launch hev_em hev_em.launch.py                                  # NEDC, the P-HEV
    ros2 launch hev_em hev_em.launch.py namespace:=car1 cycle:=wltc3b record:=car1.mcap
    ros2 launch hev_em hev_em.launch.py with_plant:=false \\
        drive_demand_topic:=/mycar/demand battery_topic:=/mycar/battery  # your own plant

Each node reads its own parameter file (``em_params_file``, ``plant_params_file``,
``logger_params_file``; the shipped ones by default, the same files ``bringup
--em-params-file ...`` takes); the arguments below are set on top of the files.
plant_sim_node publishes /clock, so em_node and mcap_logger_node run on its time with
``use_sim_time`` (the plant keeps the wall clock it steps by). ``namespace`` puts every node
(and every relative topic) under it; the ``*_topic`` arguments remap the vehicle topics, e.g.
onto a plant of your own. mcap_logger_node runs when ``record`` names a bag.
"""

from __future__ import annotations

import os
from typing import Any

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hev_em.messages import topics
from hev_em.share import default_vehicle_path

PACKAGE = "hev_em"
#: Each node's parameter-file argument and its shipped file (relative to the share directory).
PARAMS_FILES = {
    "em_node": ("em_params_file", "config/em_node.yaml"),
    "plant_sim_node": ("plant_params_file", "config/plant_sim_node.yaml"),
    "mcap_logger_node": ("logger_params_file", ""),  # none shipped: `record` gives its path
}
#: The vehicle topics a launch argument remaps (argument name -> the graph's topic name).
REMAPPED = {
    "drive_demand_topic": topics.DRIVE_DEMAND,
    "battery_topic": topics.BATTERY,
    "em_command_topic": topics.EM_COMMAND,
    "plant_state_topic": topics.PLANT_STATE,
}
#: name -> (default, description). A node parameter left '' keeps its parameter file's value.
ARGUMENTS = {
    "namespace": ("", "namespace of every node (and of the relative topic names)"),
    "use_sim_time": ("true", "em_node and mcap_logger_node follow the plant's /clock"),
    "vehicle": ("", "vehicle YAML of every node; '' = the file's (there: the bundled P-HEV)"),
    "cycle": ("", "plant_sim_node's drive cycle (a bundled name, CSV or cycle bag); '' = file's"),
    "strategy": ("", "em_node's law (baseline | ecms | ecms-pi | ecms-api); '' = the file's"),
    "with_plant": ("true", "start plant_sim_node (false: em_node serves another plant)"),
    "record": ("", "record the graph with mcap_logger_node to this .mcap or bag directory"),
    **{
        arg: (
            "",
            f"parameter file of {node}; '' = " + (f"share/{PACKAGE}/{rel}" if rel else "none"),
        )
        for node, (arg, rel) in PARAMS_FILES.items()
    },
    **{arg: (name, f"remap {name} of every node to this name") for arg, name in REMAPPED.items()},
}
_TRUE = ("true", "1", "yes")


def _params_file(context: LaunchContext, node: str) -> list[str]:
    """The node's parameter file: the argument's, else the shipped one, else none."""
    arg, rel = PARAMS_FILES[node]
    given = LaunchConfiguration(arg).perform(context)
    if given:
        return [given]
    return [os.path.join(get_package_share_directory(PACKAGE), rel)] if rel else []


def _nodes(context: LaunchContext) -> list[Any]:
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    def given(**values: Any) -> dict[str, Any]:  # the parameters whose argument is not ''
        return {k: v for k, v in values.items() if v != ""}

    namespace, record = arg("namespace"), arg("record")
    sim_time = arg("use_sim_time").lower() in _TRUE
    remaps = [(name, arg(a)) for a, name in REMAPPED.items() if arg(a) != name]

    def node(executable: str, params: dict[str, Any]) -> Any:
        return Node(
            package=PACKAGE,
            executable=executable,
            name=executable,
            namespace=namespace,
            parameters=[*_params_file(context, executable), params],
            remappings=remaps,
            output="screen",
        )

    vehicle = arg("vehicle")
    nodes = [
        node(
            "em_node",
            {**given(vehicle=vehicle, strategy=arg("strategy")), "use_sim_time": sim_time},
        )
    ]
    if arg("with_plant").lower() in _TRUE:
        # with a logger process: wait for its reader too, and 1 s more (README, "Limits")
        recorder = {"min_subscribers": 2, "start_delay_s": 1.0} if record else {}
        nodes.append(
            node("plant_sim_node", {**given(vehicle=vehicle, cycle=arg("cycle")), **recorder})
        )
    if record:
        recorded = vehicle or str(default_vehicle_path())  # the bag carries its vehicle
        nodes.append(
            node(
                "mcap_logger_node", {"path": record, "vehicle": recorded, "use_sim_time": sim_time}
            )
        )
    return nodes


def generate_launch_description() -> LaunchDescription:
    """The launch arguments, then the nodes they select."""
    declared = [
        DeclareLaunchArgument(name, default_value=default, description=text)
        for name, (default, text) in ARGUMENTS.items()
    ]
    return LaunchDescription([*declared, OpaqueFunction(function=_nodes)])
