"""A fast path: straight-line scalar Python generated once per chain at model load.

The generated function evaluates the same recursion as :mod:`kinematics` (frame poses, then the
column formula [z x (p - o); z] / [z; 0]) with every constant folded in: entries of the fixed joint
rotations that are 0 or +-1 (as in DH-built arms) cost nothing, and no numpy call is made per
joint. :class:`FastJacobian` wraps it; tests hold it to the numpy implementation and to finite
differences.
"""
import math

import numpy as np

from .chain import PRISMATIC
from .spatial import skew

_EPS = 1e-12


def _const(x):
    """Snap to 0 / +-1 when within 1e-12 (cos(pi/2) = 6e-17 in a URDF is a zero)."""
    for v in (0.0, 1.0, -1.0):
        if abs(x - v) < _EPS:
            return v
    return float(x)


class _Emitter:
    def __init__(self):
        self.lines = []
        self.n = 0

    def var(self, expr):
        """Bind expr to a fresh local unless it is a constant or a bare name."""
        if isinstance(expr, float) or expr.isidentifier():
            return expr
        self.n += 1
        name = f't{self.n}'
        self.lines.append(f'    {name} = {expr}')
        return name


def _mul(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return a * b
    if isinstance(a, float):
        a, b = b, a
    if isinstance(b, float):
        if b == 0.0:
            return 0.0
        if b == 1.0:
            return a
        if b == -1.0:
            return f'(-{a})'
        return f'{a}*{b!r}'
    return f'{a}*{b}'


def _sum(terms):
    const = 0.0
    parts = []
    for t in terms:
        if isinstance(t, float):
            const += t
        else:
            parts.append(t)
    if not parts:
        return const
    s = ' + '.join(parts)
    if const != 0.0:
        s += f' + {const!r}'
    return f'({s})'


def _matvec(e, R, v):
    return [e.var(_sum(_mul(R[i][j], v[j]) for j in range(3))) for i in range(3)]


def _matmul(e, A, B):
    return [[e.var(_sum(_mul(A[i][l], B[l][j]) for l in range(3))) for j in range(3)] for i in range(3)]


def generate_source(chain, name='chain_kinematics'):
    """Source of ``name(q, tx, ty, tz) -> (J_joint_columns_flat, R_tip_flat, point)``."""
    e = _Emitter()
    n = len(chain.joints)
    dof = chain.dof
    args = ', '.join(f'q{i}' for i in range(dof))
    e.lines.append(f'def {name}({args}, tx, ty, tz):')
    # joint positions from the variables (mimic joints follow their leader)
    qj = []
    for k in range(n):
        terms = [_mul(f'q{i}', _const(chain.mimic_matrix[k, i])) for i in range(dof)]
        terms.append(_const(chain.mimic_offset[k]))
        qj.append(e.var(_sum(terms)))
    R = [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    p = [0.0, 0.0, 0.0]
    axes, origins = [], []
    for k, joint in enumerate(chain.joints):
        R0 = [[_const(x) for x in row] for row in joint.origin[:3, :3]]
        p0 = [_const(x) for x in joint.origin[:3, 3]]
        a = joint.axis / np.linalg.norm(joint.axis)
        p = [e.var(_sum([p[i], _matvec(e, R, p0)[i]])) for i in range(3)]
        R0a = [_const(x) for x in joint.origin[:3, :3] @ a]
        z = _matvec(e, R, R0a)
        if joint.kind == PRISMATIC:
            R = _matmul(e, R, R0)
            p = [e.var(_sum([p[i], _mul(z[i], qj[k])])) for i in range(3)]
        else:
            s = e.var(f'_sin({qj[k]})')
            c1 = e.var(f'(1.0 - _cos({qj[k]}))')
            K = skew(a)
            A = joint.origin[:3, :3] @ K
            B = joint.origin[:3, :3] @ (K @ K)
            M = [[e.var(_sum([R0[i][j], _mul(s, _const(A[i, j])), _mul(c1, _const(B[i, j]))]))
                  for j in range(3)] for i in range(3)]
            R = _matmul(e, R, M)
        axes.append(z)
        origins.append(p)
    Rt = [[_const(x) for x in row] for row in chain.tip_offset[:3, :3]]
    pt = [_const(x) for x in chain.tip_offset[:3, 3]]
    R_tip = _matmul(e, R, Rt)
    p_tip = [e.var(_sum([p[i], _matvec(e, R, pt)[i]])) for i in range(3)]
    point = [e.var(_sum([p_tip[i], _mul(R_tip[i][0], 'tx'), _mul(R_tip[i][1], 'ty'), _mul(R_tip[i][2], 'tz')]))
             for i in range(3)]
    cols = []
    for k, joint in enumerate(chain.joints):
        z, o = axes[k], origins[k]
        if joint.kind == PRISMATIC:
            cols.append(list(z) + [0.0, 0.0, 0.0])
            continue
        r = [e.var(_sum([point[i], _mul(o[i], -1.0)])) for i in range(3)]
        v = [e.var(_sum([_mul(z[1], r[2]), _mul(_mul(z[2], r[1]), -1.0)])),
             e.var(_sum([_mul(z[2], r[0]), _mul(_mul(z[0], r[2]), -1.0)])),
             e.var(_sum([_mul(z[0], r[1]), _mul(_mul(z[1], r[0]), -1.0)]))]
        cols.append(v + list(z))
    # fold mimic joints into the variables' columns; row-major 6 x dof
    var_cols = []
    for i in range(dof):
        var_cols.append([_sum(_mul(cols[k][row], _const(chain.mimic_matrix[k, i])) for k in range(n))
                         for row in range(6)])
    flat = [var_cols[c][row] for row in range(6) for c in range(dof)]
    fmt = lambda x: repr(x) if isinstance(x, float) else x
    e.lines.append('    return ((' + ', '.join(fmt(x) for x in flat) + ',), (' +
                   ', '.join(fmt(R_tip[i][j]) for i in range(3) for j in range(3)) + ',), (' +
                   ', '.join(fmt(x) for x in point) + ',))')
    return '\n'.join(e.lines) + '\n'


class FastJacobian:
    """jacobian(q, tcp_offset) -> (J 6 x dof in base axes at the control point, R_tip, point),
    compiled for one chain."""

    def __init__(self, chain):
        self.chain = chain
        self.source = generate_source(chain)
        code = compile(self.source, f'<generated kinematics of {chain!r}>', 'exec')
        scalar = {'_sin': math.sin, '_cos': math.cos}
        vector = {'_sin': np.sin, '_cos': np.cos}
        exec(code, scalar)
        exec(code, vector)
        self._f = scalar['chain_kinematics']
        self._f_vec = vector['chain_kinematics']      # the same code, elementwise on arrays
        self.dof = chain.dof

    def __call__(self, q, tcp_offset=(0.0, 0.0, 0.0)):
        q = q.tolist() if isinstance(q, np.ndarray) else q     # math on Python floats, not np.float64
        J, R, p = self._f(*q, *tcp_offset)
        return np.array(J).reshape(6, self.dof), np.array(R).reshape(3, 3), np.array(p)

    def batch(self, Q, tcp_offset=(0.0, 0.0, 0.0), frame='base', chunk=4096):
        """(N, 6, dof) Jacobians at the control point in base ('base') or tip ('tip') axes: the
        generated code run elementwise on cache-sized chunks of configurations."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        N = len(Q)
        Qt = np.ascontiguousarray(Q.T)
        out = np.empty((N, 6, self.dof))
        n6 = 6 * self.dof
        for s in range(0, N, chunk):
            e = min(N, s + chunk)
            J, R, _ = self._f_vec(*Qt[:, s:e], *tcp_offset)
            block = out[s:e].reshape(e - s, n6)
            for i, v in enumerate(J):
                block[:, i] = v
            if frame == 'tip':
                Rm = np.empty((e - s, 3, 3))
                Rf = Rm.reshape(e - s, 9)
                for i, v in enumerate(R):
                    Rf[:, i] = v
                Rt = Rm.transpose(0, 2, 1)
                out[s:e, :3] = Rt @ out[s:e, :3]
                out[s:e, 3:] = Rt @ out[s:e, 3:]
            elif frame != 'base':
                raise ValueError(f"batch frame '{frame}' is neither 'base' nor 'tip'")
        return out

    def jacobian_tip(self, q, tcp_offset=(0.0, 0.0, 0.0)):
        """^NJ: the same Jacobian in tip axes, diag(R^T, R^T) ^0J."""
        J, R, _ = self(q, tcp_offset)
        Rt = R.T
        return np.vstack((Rt @ J[:3], Rt @ J[3:]))

    def jacobian(self, q, tcp_offset=(0.0, 0.0, 0.0)):
        """J alone (6 x dof, base axes at the control point)."""
        q = q.tolist() if isinstance(q, np.ndarray) else q
        return np.array(self._f(*q, *tcp_offset)[0]).reshape(6, self.dof)
