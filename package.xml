<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hev_em</name>
  <version>0.1.0</version>
  <description>
    Supervisory energy-management controller for hybrid electric vehicles after
    Kessels et al. 2008 (ECMS with PI-adapted lambda), with a plant simulator,
    an MCAP logger, bag replay and an offline dynamic-programming benchmark.
  </description>
  <maintainer email="dev@hev-em.org">hev_em developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key is a rosdep key. The pinned versions are requirements/*.txt.
       Keys ending in -pip install from PyPI: rosdep/python.yaml in this package defines
       the ones rosdep's public database may lack (README, "Install with ROS 2 from apt").
       pydantic: the v2 API is needed (BaseModel.model_validate, ConfigDict, model_validator);
       Ubuntu 24.04 (noble) ships python3-pydantic 1.10 (Debian 12: 1.10.4), the v1 API, so
       the apt key python3-pydantic does not serve and python3-pydantic-pip (pydantic 2) does.
       mcap, mcap-ros2-support and rosbags have no apt package on noble: -pip keys too. -->
  <buildtool_depend>ament_python</buildtool_depend>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>rcl_interfaces</depend>
  <depend>lifecycle_msgs</depend>
  <depend>hev_em_msgs</depend>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-pydantic-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- Ray: only the sweep's ray engine uses it; rosdep installs it when HEV_EM_RAY=1 -->
  <exec_depend condition="$HEV_EM_RAY == 1">python3-ray-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pil</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
