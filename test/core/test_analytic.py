"""Analytic Jacobians: J_a q_dot equals the finite-difference rates of the angle set."""
import math

import numpy as np
import pytest

import manipulator_kinematics as mk
from manipulator_kinematics import robots
from manipulator_kinematics.analytic import (AngleSetSingularityError, euler_zyz_angles,
                                             rpy_angles)
from manipulator_kinematics.spatial import rpy_rotation

ANGLES = {'rpy': rpy_angles, 'zyz': euler_zyz_angles}


@pytest.mark.parametrize('angle_set', ['rpy', 'zyz'])
@pytest.mark.parametrize('seed', range(5))
def test_analytic_rates_match_finite_difference(angle_set, seed):
    chain = robots.load('panda')
    rng = np.random.default_rng(seed)
    q, qd = rng.uniform(-1, 1, 7), rng.normal(size=7)
    poses = mk.forward_kinematics(chain, q)
    Ja, angles = mk.analytic_jacobian(mk.jacobian_base(chain, q), poses.tip[:3, :3], angle_set)
    h = 1e-6
    plus = np.array(ANGLES[angle_set](mk.forward_kinematics(chain, q + h * qd).tip[:3, :3]))
    minus = np.array(ANGLES[angle_set](mk.forward_kinematics(chain, q - h * qd).tip[:3, :3]))
    np.testing.assert_allclose(Ja[3:] @ qd, (plus - minus) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(Ja[:3], mk.jacobian_base(chain, q)[:3])


def test_rpy_angles_roundtrip():
    R = rpy_rotation(0.3, -0.4, 1.2)
    np.testing.assert_allclose(rpy_angles(R), (0.3, -0.4, 1.2), atol=1e-14)


def test_angle_set_singularities_reported():
    J = np.zeros((6, 3))
    with pytest.raises(AngleSetSingularityError, match='rpy rates are singular'):
        mk.analytic_jacobian(J, rpy_rotation(0.1, math.pi / 2, 0.2), 'rpy')
    with pytest.raises(AngleSetSingularityError, match='zyz rates are singular'):
        mk.analytic_jacobian(J, np.eye(3), 'zyz')
