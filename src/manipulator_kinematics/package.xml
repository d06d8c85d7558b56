<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>manipulator_kinematics</name>
  <version>0.1.0</version>
  <description>ROS-free velocity kinematics and statics of serial manipulators: chain model from URDF or DH,
    forward kinematics, geometric and analytic Jacobians in any frame, Jdot, singularity measures,
    resolved-rate solvers and static forces. Depends on numpy, yourdfpy, daqp (solver qp),
    ruckig (smoothing ruckig) and numba (the control period compiled; optional).</description>
  <maintainer email="maintainers@example.com">manipulator_kinematics maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- yourdfpy and daqp (solver qp) have no rosdep key; install them with pip (see docs/dependencies.md). -->

  <test_depend>python3-pytest</test_depend>
  <!-- ruckig (smoothing ruckig) has no rosdep key either: pip, pinned in requirements.txt. -->
  <!-- coal (collision distances, ik_rate_node's collision stage) has no rosdep key: pip, pinned in requirements.txt. -->
  <!-- numba (optional: the control period compiled, kernels/loops.py) is installed with pip, pinned in requirements.txt. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
