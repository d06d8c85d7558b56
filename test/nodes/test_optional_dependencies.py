"""The three nodes run without their optional and test-only dependencies: with ``coal``,
``daqp``, ``ruckig``, ``numba``, ``mujoco``, ``viser`` and ``pinocchio`` made unimportable in
the nodes' processes (a module of each name that raises ImportError, first on PYTHONPATH),
jacobian_node answers a joint state with its Jacobian, wrench_node with its torques and
ik_rate_node with commands (``check_collisions`` at its default: nothing checked, a warning
naming coal; the control period in Python, which its log says); asked for
what needs one of them (``check_collisions`` given true, ``solver: qp``), ik_rate_node refuses in
a line that names the package."""

import os
import subprocess
import sys

from ros_harness import urdf_path
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

BLOCKED = ('coal', 'daqp', 'ruckig', 'numba', 'mujoco', 'viser', 'pinocchio')
START_TIMEOUT = 60.0
UR5E_NAMES = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint']  # fmt: skip
Q = [0.3, -1.2, 1.5, -1.9, -1.57, 0.4]


def blocking_env(tmp_path):
    for name in BLOCKED:
        (tmp_path / f'{name}.py').write_text(
            f"raise ImportError('{name} is blocked by the test (not installed)')\n"
        )
    path = os.pathsep.join([str(tmp_path)] + [p for p in [os.environ.get('PYTHONPATH')] if p])
    env = {'PYTHONPATH': path}
    check = subprocess.run(
        [sys.executable, '-c', 'import coal'], env={**os.environ, **env}, capture_output=True
    )
    assert check.returncode != 0 and b'blocked by the test' in check.stderr  # the block works
    return env


def answered(probe, topic, msg_type, timeout=START_TIMEOUT):
    box = probe.subscribe(msg_type, topic)
    js = probe.publisher(JointState, '/joint_states')
    msg = JointState(name=UR5E_NAMES, position=Q)
    return probe.spin_until(lambda: (js.publish(msg), bool(box))[1], timeout)


def test_the_nodes_run_without_optional_packages(launch, probe, tmp_path):
    env = blocking_env(tmp_path)
    params = {'urdf_path': urdf_path('ur5e')}
    jac = launch('jacobian_node', params=params, env=env)
    wrench = launch('wrench_node', params={**params, 'mode': 'command'}, env=env)
    ik = launch('ik_rate_node', params={**params, 'rate': 50.0}, env=env)
    assert answered(probe, '/jacobian_node/jacobian', Float64MultiArray), jac.output()
    assert answered(probe, '/wrench_node/joint_torques', JointState), wrench.output()
    assert answered(probe, '/ik_rate_node/joint_velocity_cmd', Float64MultiArray), ik.output()
    for node in (jac, wrench, ik):
        assert node.alive(), node.output()
        assert 'Traceback' not in node.output(), node.output()
    # check_collisions at its default: nothing is checked without coal, and the log says so
    assert "'coal' package" in ik.output() and 'nothing is checked' in ik.output(), ik.output()
    assert 'control period: Python' in ik.output(), ik.output()


def test_what_needs_a_missing_package_is_refused_naming_it(launch, probe, tmp_path):
    env = blocking_env(tmp_path)
    params = {'urdf_path': urdf_path('ur5e'), 'rate': 50.0}
    collisions = launch('ik_rate_node', params={**params, 'check_collisions': True}, env=env)
    qp = launch('ik_rate_node', params={**params, 'solver': 'qp'}, env=env, name='ik_qp')
    assert probe.spin_until(lambda: "'coal' package" in collisions.output(), START_TIMEOUT), (
        collisions.output()
    )
    assert probe.spin_until(lambda: "'daqp' package" in qp.output(), START_TIMEOUT), qp.output()
    for node in (collisions, qp):
        assert 'Traceback' not in node.output(), node.output()
