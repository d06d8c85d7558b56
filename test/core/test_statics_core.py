"""tau = J^T F against Craig's inward static force propagation, and virtual work."""
import numpy as np
import pytest

import manipulator_kinematics as mk
from manipulator_kinematics import robots


@pytest.mark.parametrize('name', ['ur5e', 'panda', 'iiwa14', 'planar3'])
@pytest.mark.parametrize('seed', range(5))
def test_jacobian_transpose_equals_static_propagation(name, seed):
    chain = robots.load(name)
    rng = np.random.default_rng(seed)
    q, F, tcp = rng.uniform(-1.5, 1.5, chain.dof), rng.normal(size=6), rng.uniform(-0.1, 0.1, 3)
    np.testing.assert_allclose(mk.joint_torques_from_wrench(chain, q, F, 'tip', tcp),
                               mk.joint_torques_static_propagation(chain, q, F, tcp), atol=1e-9)
    # virtual work: tau . dq = F . (J dq)
    dq = rng.normal(size=chain.dof)
    tau = mk.joint_torques_from_wrench(chain, q, F, 'base')
    assert tau @ dq == pytest.approx(F @ (mk.jacobian_base(chain, q) @ dq), abs=1e-12)


def test_planar3_closed_form_torques():
    # Craig sec. 5.9 for the 3-link arm, force (fx, fy) and moment tau_H at the tip, in frame 3:
    # tau3 = l3 fy + tau_H; tau2 = l2 s3 fx + (l2 c3 + l3) fy + tau_H;
    # tau1 = (l1 s23 + l2 s3) fx + (l1 c23 + l2 c3 + l3) fy + tau_H.
    l1, l2, l3 = 0.5, 0.4, 0.3
    chain = robots.load('planar3')
    q = np.array([0.4, -0.9, 1.3])
    fx, fy, tH = 3.0, -2.0, 0.7
    s3, c3, s23, c23 = np.sin(q[2]), np.cos(q[2]), np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
    expected = [(l1 * s23 + l2 * s3) * fx + (l1 * c23 + l2 * c3 + l3) * fy + tH,
                l2 * s3 * fx + (l2 * c3 + l3) * fy + tH,
                l3 * fy + tH]
    F = [fx, fy, 0, 0, 0, tH]
    np.testing.assert_allclose(mk.joint_torques_static_propagation(chain, q, F), expected, atol=1e-12)
    np.testing.assert_allclose(mk.joint_torques_from_wrench(chain, q, F, 'tip'), expected, atol=1e-12)
