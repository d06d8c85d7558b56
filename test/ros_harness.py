"""The suite's test helpers: the bag tools' launching module, plus paths of this repository."""

import pathlib
import sys

from manipulator_testing.launching import LATCHED, RELIABLE, NodeProcess, Probe  # noqa: F401

ROOT = pathlib.Path(__file__).resolve().parents[1]
INSTALL = ROOT / 'ros_ws' / 'install'
ROBOTS = INSTALL / 'manipulator_kinematics' / 'share' / 'manipulator_kinematics' / 'urdf'


def urdf_path(robot):
    return str(ROBOTS / f'{robot}.urdf')


def joint_limit_values(chain, acceleration, jerk=None):
    """The ``joint_limits.*`` parameter values that give every variable of ``chain`` the
    acceleration limit ``acceleration`` (and, unless None, the jerk limit ``jerk``), for
    limits_from."""
    values = {}
    for j in chain.variable_names:
        values[f'joint_limits.{j}.has_acceleration_limits'] = True
        values[f'joint_limits.{j}.max_acceleration'] = acceleration
        if jerk is not None:
            values[f'joint_limits.{j}.has_jerk_limits'] = True
            values[f'joint_limits.{j}.max_jerk'] = jerk
    return values


def sim_robot_command(urdf, q0, dt, *extra):
    """The command line of test/sim_robot.py (a simulated arm integrating the velocity commands)
    for ``urdf`` from ``q0`` with period ``dt``; ``extra``: more of its options."""
    return [
        sys.executable,
        str(ROOT / 'test' / 'sim_robot.py'),
        '--urdf',
        str(urdf),
        '--q0',
        ','.join(map(repr, q0)),
        '--dt',
        repr(float(dt)),
        *extra,
    ]


STARTUP = 60.0  # s: the longest wait for new node processes to start and find each other


def wait_for_closed_loop(probe, sim, joint_command, timeout=STARTUP):
    """Spin ``probe`` until ik_rate_node and the simulated robot of test/sim_robot.py (``sim``,
    a NodeProcess) are in closed loop, or ``timeout`` s; returns whether they are.

    The two processes discover each other over DDS on their own, in their own time (a missed
    participant announcement costs a whole announcement period, 3 s), independently of the probe:
    the probe receiving both the node's commands and the robot's joint states proves only that
    each of them found the probe. In closed loop, the node's latest joint command
    (``joint_command``: the probe's box of ~/joint_command) carries positions, so a joint state
    of the robot has reached the node, and the robot has applied a command of the node (it
    prints "applying commands")."""

    def closed():
        return bool(
            joint_command
            and len(joint_command[-1].position)
            and 'applying commands\n' in sim.output()
        )

    return probe.spin_until(closed, timeout)
