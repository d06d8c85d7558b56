#!/bin/bash
# Source ROS 2 Jazzy and the suite's overlay, then run the command (e.g. ros2 run ...).
set -e
source /opt/ros/jazzy/setup.bash
source /ws/install/setup.bash
exec "$@"
