"""Static forces: joint torques from an end-effector wrench, tau = J^T F (Craig eq. 5.101/5.105)."""
import numpy as np

from .kinematics import jacobian


def joint_torques_from_wrench(chain, q, wrench, frame='base', tcp_offset=None):
    """tau = J^T F, with F = [f; n] exerted by the tip point on the environment, in ``frame`` axes.

    J and F are at the same point (tip plus tcp_offset) and in the same axes (principle of virtual
    work: F . dx = tau . dq, source notes "Jacobian in the force domain").
    """
    return jacobian(chain, q, frame, tcp_offset).T @ np.asarray(wrench, dtype=float)


def wrench_at_control_point(poses, wrench, frame, tcp_offset=None):
    """A wrench [f; n] given in ``frame`` axes acting at that frame's origin, as the same wrench in
    base axes acting at the control point p (tip + tcp_offset): f is unchanged (only rotated),
    n_p = n_o - (p - o) x f (Craig eq. 5.105 with the points swapped)."""
    T = poses.frame(frame)
    return wrench_moved(T[:3, :3], T[:3, 3], poses.point(tcp_offset), wrench)


def wrench_moved(R, o, p, wrench):
    """wrench_at_control_point for a frame given by its rotation R and origin o (base axes) and
    the control point p."""
    wrench = np.asarray(wrench, dtype=float)
    f = R @ wrench[:3]
    n = R @ wrench[3:]
    return np.concatenate((f, n - np.cross(p - o, f)))


def wrench_in_frame(poses, wrench_base_at_point, frame, tcp_offset=None):
    """Inverse of :func:`wrench_at_control_point`: a base-axes wrench at the control point, in
    ``frame`` axes acting at that frame's origin."""
    w = np.asarray(wrench_base_at_point, dtype=float)
    T = poses.frame(frame)
    R, o = T[:3, :3], T[:3, 3]
    p = poses.point(tcp_offset)
    f = w[:3]
    n_o = w[3:] + np.cross(p - o, f)
    return np.concatenate((R.T @ f, R.T @ n_o))


def estimate_wrench(J_base, tau_external, config, sensing_threshold):
    """(F_hat, unsensed): the wrench the control point exerts, from external joint torques.

    F_hat = (J^T)^# tau_ext with the solver of ``config`` (damped near singularities like the
    resolved-rate solvers), in base axes at the control point. ``unsensed`` (6 x k) spans the wrench
    directions that produce (almost) no joint torque: left singular vectors of J with sigma below
    ``sensing_threshold`` and, for fewer than 6 joints, those beyond the rank. F_hat has no
    component along them; they are reported, not invented.
    """
    from .solvers import solve
    U, s, _ = np.linalg.svd(J_base)
    sol = solve(J_base.T, tau_external, config)
    sensed = np.zeros(6, dtype=bool)
    sensed[:len(s)] = s >= sensing_threshold
    unsensed = U[:, ~sensed]
    F = sol.q_dot
    if unsensed.size:
        F = F - unsensed @ (unsensed.T @ F)
    return F, unsensed


def apply_effort_limits(tau, limits, action):
    """(tau_out, limited): 'clamp' clips each joint to +-limit, 'scale' scales the whole vector by one
    factor (keeping its direction), 'reject' returns zeros; ``limited`` says a limit applied."""
    tau = np.asarray(tau, dtype=float)
    over = np.abs(tau) > limits
    if not over.any():
        return tau, False
    if action == 'clamp':
        return np.clip(tau, -limits, limits), True
    if action == 'scale':
        with np.errstate(divide='ignore'):
            return tau * float(np.min(np.where(over, limits / np.abs(tau), np.inf))), True
    if action == 'reject':
        return np.zeros_like(tau), True
    raise ValueError(f"effort_limit_action '{action}' is not clamp, scale or reject")
