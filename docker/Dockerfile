# The suite on the official ROS 2 Jazzy image: the same steps as the README's "With a ROS 2 install".
#   docker build -f docker/Dockerfile -t manipulator-kinematics .
#   docker run --rm manipulator-kinematics ros2 run jacobian_node jacobian_node --ros-args \
#       -p urdf_path:=/ws/install/manipulator_kinematics/share/manipulator_kinematics/urdf/ur5e.urdf
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
# yourdfpy, daqp, ruckig, coal, numba and mcap (the core and the bag tools), mujoco and trimesh (manipulator_sim),
# viser, playwright and pyspacemouse (manipulator_view) have no rosdep key: pip, pinned as in
# requirements.txt (a test checks the pins match and cover every pip-only module a package.xml
# names); numpy, yaml and matplotlib come from apt through rosdep.
# PIP_BREAK_SYSTEM_PACKAGES: the image's Python is externally managed (PEP 668) and this image is
# single-purpose.
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3-pip python3-numpy python3-lxml \
 && PIP_BREAK_SYSTEM_PACKAGES=1 pip3 install --no-cache-dir \
      yourdfpy==0.0.60 daqp==0.11.0 ruckig==0.19.4 mcap==1.6.0 mujoco==4.1.0 trimesh==5.2.4 \
      viser==1.1.1 playwright==1.66.0 pyspacemouse==2.1.0 coal==3.0.3 numba==0.68.1 llvmlite==0.50.0 \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY src/ /ws/src/
RUN source /opt/ros/jazzy/setup.bash \
 && rosdep update --rosdistro jazzy \
 && apt-get update \
 && rosdep install --from-paths src --ignore-src -y --rosdistro jazzy \
 && rm -rf /var/lib/apt/lists/* \
 && colcon build \
 && rm -rf build log

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["bash"]
