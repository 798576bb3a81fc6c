# rosdep keys of hev_em's PyPI dependencies (package.xml) that rosdep's public database may
# lack, or (pydantic) where the distribution's package is the wrong major version. Versions:
# requirements/dev.txt. To use them, list this file ahead of the default sources:
#   echo "yaml file://$PWD/rosdep/python.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/10-hev-em.list
#   rosdep update && rosdep install --from-paths . msg_defs --ignore-src -y
python3-pydantic-pip:  # pydantic 2: Ubuntu 24.04's python3-pydantic is 1.10 (the v1 API)
  debian:
    pip:
      packages: ["pydantic>=2,<3"]
  ubuntu:
    pip:
      packages: ["pydantic>=2,<3"]
python3-numba-pip:  # numba 0.68 (numpy 2.4): Ubuntu 24.04's python3-numba is older
  debian:
    pip:
      packages: [numba]
  ubuntu:
    pip:
      packages: [numba]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  debian:
    pip:
      packages: [mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-ray-pip:  # the sweep's Ray engine only (package.xml: when HEV_EM_RAY=1)
  debian:
    pip:
      packages: [ray==2.60.1]
  ubuntu:
    pip:
      packages: [ray==2.60.1]
