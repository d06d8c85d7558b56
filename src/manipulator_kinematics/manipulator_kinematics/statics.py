"""Static forces: joint torques from an end-effector wrench, tau = J^T F (Craig eq. 5.101/5.105)."""
import numpy as np

from .kinematics import jacobian


def joint_torques_from_wrench(chain, q, wrench, frame='base', tcp_offset=None):
    """tau = J^T F, with F = [f; n] exerted by the tip point on the environment, in ``frame`` axes.

    J and F are at the same point (tip plus tcp_offset) and in the same axes (principle of virtual
    work: F . dx = tau . dq, source notes "Jacobian in the force domain").
    """
    return jacobian(chain, q, frame, tcp_offset).T @ np.asarray(wrench, dtype=float)
