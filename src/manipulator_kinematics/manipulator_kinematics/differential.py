"""Paul's differential motion between frames (Paul, Robot Manipulators, ch. 4).

A differential translation d and rotation delta make the differential operator
Delta = [[0, -dz, dy, dx], [dz, 0, -dx, dy], [-dy, dx, 0, dz], [0, 0, 0, 0]] (eq. 4.28);
about base coordinates dT = Delta T (eq. 4.10), about frame T's own coordinates dT = T ^TDelta.
"""
import numpy as np


def differential_operator(d, delta):
    """Delta of Paul eq. 4.28 from a translation d and a rotation delta (3-vectors)."""
    d = np.asarray(d, dtype=float)
    dx, dy, dz = np.asarray(delta, dtype=float)
    return np.array([[0.0, -dz, dy, d[0]],
                     [dz, 0.0, -dx, d[1]],
                     [-dy, dx, 0.0, d[2]],
                     [0.0, 0.0, 0.0, 0.0]])


def differential_change_base(T, d, delta):
    """dT = Delta T for a change given in base coordinates (Paul eq. 4.10, Example 4.1)."""
    return differential_operator(d, delta) @ np.asarray(T, dtype=float)


def differential_change_frame(T, d_T, delta_T):
    """dT = T ^TDelta for a change given in frame T's coordinates (Paul eq. 4.11)."""
    return np.asarray(T, dtype=float) @ differential_operator(d_T, delta_T)


def differential_in_frame(T, d, delta):
    """(^Td, ^Tdelta): a base differential motion expressed in frame T (Paul eqs. 4.35-4.41).

    With T = [n o a p]: ^Td = [delta.(p x n) + d.n, delta.(p x o) + d.o, delta.(p x a) + d.a],
    ^Tdelta = [delta.n, delta.o, delta.a].
    """
    T = np.asarray(T, dtype=float)
    d = np.asarray(d, dtype=float)
    delta = np.asarray(delta, dtype=float)
    n, o, a, p = T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3]
    d_T = np.array([delta @ np.cross(p, n) + d @ n,
                    delta @ np.cross(p, o) + d @ o,
                    delta @ np.cross(p, a) + d @ a])
    return d_T, np.array([delta @ n, delta @ o, delta @ a])


def differential_transform_matrix(T):
    """The 6x6 matrix J_T with [^Td; ^Tdelta] = J_T [d; delta] (Paul eq. 4.41 in matrix form)."""
    T = np.asarray(T, dtype=float)
    n, o, a, p = T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3]
    M = np.zeros((6, 6))
    M[:3, :3] = np.vstack((n, o, a))
    M[:3, 3:] = np.vstack((np.cross(p, n), np.cross(p, o), np.cross(p, a)))
    M[3:, 3:] = np.vstack((n, o, a))
    return M
