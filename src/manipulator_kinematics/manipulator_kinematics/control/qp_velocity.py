"""Joint velocities from a task velocity as a small QP with hard velocity bounds (``solver: qp``).

    minimise   1/2 ||J q_dot - v||^2_Wt + 1/2 lambda^2 q_dot^T W q_dot + 1/2 mu ||q_dot - z||^2
    subject to lower <= q_dot <= upper                  (element-wise)

is the QP 1/2 q_dot^T H q_dot + f^T q_dot with

    H = J^T Wt J + lambda^2 W + mu I,     f = -(J^T Wt v + mu z)

(Wt = diag(task_weights), W the joint metric, z the null-space velocity, z = 0 when None).
Without bounds its minimiser is H^-1 (J^T Wt v + mu z); with W = I, Wt = I, mu = 0 that is the
damped least-squares q_dot = (J^T J + lambda^2 I)^-1 J^T v = J^T (J J^T + lambda^2 I)^-1 v.
The optimality (KKT) conditions are those of a bound-constrained convex QP (Nocedal & Wright,
Numerical Optimization, 2nd ed., §16.4): g = H q_dot + f is 0 on the free joints, >= 0 on a joint
held at its lower bound and <= 0 on one held at its upper bound.

mu = ``nullspace_weight`` is the secondary cost: along the null space of J it is the only term
(so z is followed there), elsewhere it damps like lambda^2; it costs a relative task error of
mu / (sigma^2 + mu) along a task direction of singular value sigma, so keep mu << sigma_min^2.
The default, 1e-6, follows that (1e-3 costs a median 2.7 % of the task in the limit scenario of
docs/benchmarks.md); a caller that wants z followed faster passes a larger mu explicitly.

Damping: the bounds already keep q_dot finite, so the QP needs damping only where the task is
nearly singular. With ``singularity_epsilon`` > 0 the damping is adaptive_dls's,
lambda^2 = (1 - (sigma_min / epsilon)^2) lambda_max^2 below epsilon and 0 above (Nakamura and
Hanafusa 1986), sigma_min of J; a constant ``damping`` adds in quadrature. (Taking sigma_min of
the reduced problem, J's columns of the joints whose bounds do not bind, damps more where
several bounds bind: p90 task error 0.146 against Pink's 0.121 on test_qp_against_pink's cases,
so it is not done.)

Solved by DAQP (PyPI ``daqp``, a dual active-set method, exact at the solution's active set):
chosen by measurement against proxsuite, quadprog, osqp, piqp, clarabel and a numpy active-set of
our own (bench/bench_qp_solvers.py, docs/benchmarks.md "QP solvers"). The control period with
``compiled_kernels`` calls :func:`solve_velocity_qp_compiled` instead: the same QP solved by a
primal active-set method for bounds from machine code (kernels.loops.velocity_qp), the same
unique minimiser up to rounding, with this function as its fallback.
"""

from dataclasses import dataclass
import math
import operator
from typing import Any, Iterable, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kernels import loops
from ..kernels.loops import CompiledLoops
from ..kinematics.solvers import adaptive_damping_squared

try:  # optional: without daqp this imports, and solver 'qp' is refused by name
    import daqp

    HAVE_DAQP = True
except ImportError:
    HAVE_DAQP = False
NO_DAQP = "solver 'qp' needs the 'daqp' package (pip install daqp), which is not installed"

OPTIMAL = 'optimal'
ITERATION_LIMIT = 'iteration_limit'
SOLVER_FAILED = 'solver_failed'

_DAQP_OPTIMAL = (1, 2)  # optimal, soft-optimal (no soft constraints here)
_DAQP_ITERATION_LIMIT = -4
# the LAPACK gufunc behind numpy.linalg.eigvalsh (lower triangle): called directly it costs
# half as much for a 6 x 6 Gram matrix; numpy.linalg.eigvalsh is the fallback (and raises)
try:
    from numpy.linalg import _umath_linalg

    _GUFUNC_EIGVALSH: Any = _umath_linalg.eigvalsh_lo
except (ImportError, AttributeError):  # pragma: no cover - a numpy without it
    _GUFUNC_EIGVALSH = None
_NO_CONSTRAINT_ROWS: dict = {}  # n -> (empty (0, n) constraint matrix, n inequality senses)
_FAR = 1e300  # beyond any finite bound a QP here can have


@dataclass
class QpResult:
    """The velocity QP's answer for one period."""

    q_dot: np.ndarray  # (n,) rad/s or m/s, always within [lower, upper]
    active: np.ndarray  # (n,) bool: the bound of this joint binds (nonzero multiplier)
    iterations: int  # the solver's active-set iterations
    status: str  # OPTIMAL, ITERATION_LIMIT or SOLVER_FAILED (then q_dot is the
    #                             feasible point nearest to zero: clip(0, lower, upper))


def _vector(name: str, x: ArrayLike, size: int) -> NDArray[np.float64]:
    x = np.ascontiguousarray(x, dtype=float)  # DAQP reads the buffer as contiguous
    if x.shape != (size,):
        raise ValueError(f'{name} must have shape ({size},), has {x.shape}')
    return x


def _first_non_finite(
    arrays: Iterable[tuple[str, Optional[NDArray[np.float64]]]],
) -> Optional[str]:
    """'name has a non-finite entry at index [...]' for the first such array, or None."""
    for name, x in arrays:
        if x is not None and not np.isfinite(x).all():
            where = np.argwhere(~np.isfinite(x))[0].tolist()
            return f'{name} has a non-finite entry at index {where}'
    return None


def _check_bounds(lower: NDArray[np.float64], upper: NDArray[np.float64]) -> None:
    """ValueError naming the first joint whose bounds are NaN, lower > upper, or both infinite
    on the same side (no velocity is admissible). On Python floats: for n <= 10 three C-level
    passes over lists cost less than one numpy reduction."""
    lo, up = lower.tolist(), upper.tolist()
    if all(map(operator.le, lo, up)) and math.inf not in lo and -math.inf not in up:
        return
    for i, (a, b) in enumerate(zip(lo, up)):
        if not (a <= b and a != math.inf and b != -math.inf):
            raise ValueError(
                f'velocity bounds of joint {i}: lower {a}, upper {b} admit no velocity'
            )


_SCALED_IDENTITY: dict = {}  # (n, c) -> c I, reused: the diagonal terms of H
# entries kept in _SCALED_IDENTITY (a node uses one or two (n, c) pairs; changing damping
# parameters add more, and the cache is emptied beyond this many)
SCALED_IDENTITY_CACHE_SIZE = 64


def _scaled_identity(n: int, c: float) -> NDArray[np.float64]:
    eye = _SCALED_IDENTITY.get((n, c))
    if eye is None:
        if len(_SCALED_IDENTITY) > SCALED_IDENTITY_CACHE_SIZE:
            _SCALED_IDENTITY.clear()
        eye = _SCALED_IDENTITY[(n, c)] = c * np.eye(n)
    return eye


def qp_terms(
    J: ArrayLike,
    v: ArrayLike,
    *,
    weight: Optional[ArrayLike] = None,
    damping: float = 0.0,
    nullspace_velocity: Optional[ArrayLike] = None,
    nullspace_weight: float = 1e-6,
    task_weights: Optional[ArrayLike] = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(H, f) of the QP above (float arrays; ValueError naming a malformed input):
    H = J^T Wt J + damping^2 W + nullspace_weight I and f = -(J^T Wt v + nullspace_weight z),
    the objective 1/2 q_dot^T H q_dot + f^T q_dot.

    Args:
        J: (m, n) task Jacobian (rows already masked).
        v: (m,) task velocity.
        weight: (n, n) SPD joint metric W of the damping term; None: identity.
        damping: the damping factor lambda (>= 0).
        nullspace_velocity: (n,) joint velocity z the null-space term pulls toward; None: 0.
        nullspace_weight: the weight of ||q_dot - z||^2 (>= 0).
        task_weights: (m,) non-negative weights Wt of the task rows; None: all 1.

    Returns:
        (H, f): the (n, n) Hessian and the (n,) linear term.

    Raises:
        ValueError: a malformed input (shape, sign, NaN/Inf, or terms that overflow).
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2:
        raise ValueError(f'J must be a 2-D (m, n) task Jacobian, has shape {J.shape}')
    m, n = J.shape
    v = _vector('v', v, m)
    if not (math.isfinite(damping) and damping >= 0.0):
        raise ValueError(f'damping must be finite and >= 0, is {damping}')
    if not (math.isfinite(nullspace_weight) and nullspace_weight >= 0.0):
        raise ValueError(f'nullspace_weight must be finite and >= 0, is {nullspace_weight}')
    wt: Optional[NDArray[np.float64]] = None
    W: Optional[NDArray[np.float64]] = None
    z: Optional[NDArray[np.float64]] = None
    if task_weights is None:
        Jw = J
    else:
        wt = _vector('task_weights', task_weights, m)
        if not (wt >= 0.0).all():
            raise ValueError(f'task_weights must be >= 0, are {wt.tolist()}')
        Jw = J * wt[:, None]
    H = np.dot(Jw.T, J)  # np.dot: less call overhead than @ at this size
    f = np.dot(v, Jw)  # = Jw^T v
    if damping > 0.0:
        if weight is None:
            H += _scaled_identity(n, damping * damping)
        else:
            W = np.asarray(weight, dtype=float)
            if W.shape != (n, n):
                raise ValueError(f'weight must have shape ({n}, {n}), has {W.shape}')
            H += (damping * damping) * W
    if nullspace_weight > 0.0:
        H += _scaled_identity(n, nullspace_weight)
        if nullspace_velocity is not None:
            z = _vector('nullspace_velocity', nullspace_velocity, n)
            f += nullspace_weight * z
    # two dot products find any NaN/Inf: one in J, task_weights or weight reaches H, one in v
    # or z reaches f, and a sum of squares is NaN or inf exactly then (or on overflow)
    h = H.ravel()
    if not math.isfinite(np.dot(h, h) + np.dot(f, f)):
        reason = _first_non_finite(
            (('J', J), ('v', v), ('task_weights', wt), ('weight', W), ('nullspace_velocity', z))
        )
        raise ValueError(reason or 'J and v are too large: the QP terms overflow')
    np.negative(f, out=f)
    return H, f


def smallest_singular_value(J: NDArray[np.float64]) -> float:
    """sigma_min of J (m x n): the square root of the smallest eigenvalue of the smaller Gram
    matrix, J J^T or J^T J (cheaper than an SVD; exact to ~sqrt(eps) sigma_max).

    Args:
        J: an (m, n) matrix.

    Returns:
        The smallest of its min(m, n) singular values (0 for an empty J).
    """
    m, n = J.shape
    if m == 0 or n == 0:
        return 0.0
    G = np.dot(J, J.T) if m <= n else np.dot(J.T, J)
    # the routine numpy.linalg.eigvalsh calls, for a finite G (its trace is J's squared
    # Frobenius norm: finite exactly when every entry of G is): the same bits
    if _GUFUNC_EIGVALSH is not None and math.isfinite(G.trace()):
        lowest = float(_GUFUNC_EIGVALSH(G, signature='d->d')[0])
        if math.isfinite(lowest):
            return math.sqrt(max(0.0, lowest))
    return math.sqrt(max(0.0, float(np.linalg.eigvalsh(G)[0])))


def solve_velocity_qp(
    J: ArrayLike,
    v: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    weight: Optional[ArrayLike] = None,
    damping: float = 0.0,
    nullspace_velocity: Optional[ArrayLike] = None,
    nullspace_weight: float = 1e-6,
    task_weights: Optional[ArrayLike] = None,
    singularity_epsilon: float = 0.0,
    lambda_max: float = 0.0,
) -> QpResult:
    """q_dot minimising 1/2 ||J q_dot - v||^2_Wt + 1/2 damping^2 q_dot^T W q_dot
    + 1/2 nullspace_weight ||q_dot - z||^2  subject to lower <= q_dot <= upper (element-wise).
    J: (m, n) task Jacobian (rows already masked), v: (m,), lower/upper: (n,) velocity bounds for
    this period (the caller folds position limits over one period, velocity and acceleration
    limits into them; it guarantees lower <= upper), weight: (n, n) SPD joint metric or None
    (identity), task_weights: (m,) or None, z = nullspace_velocity: (n,) or None.
    Returns QpResult(q_dot, active (bool mask of bounds that bind), iterations, status).

    Malformed input (shapes, NaN/Inf, lower > upper, negative weights) raises ValueError with a
    one-line message naming it. With neither damping nor nullspace_weight and n > rank J the
    minimiser is not unique; DAQP's proximal regularisation then picks one.

    singularity_epsilon > 0 adds adaptive damping (module docstring): lambda_max at
    sigma_min(J) = 0, nothing above singularity_epsilon.

    Args:
        J: (m, n) task Jacobian (rows already masked).
        v: (m,) task velocity.
        lower: (n,) lower velocity bounds (rad/s or m/s).
        upper: (n,) upper velocity bounds.
        weight: (n, n) SPD joint metric W; None: identity.
        damping: the damping factor lambda (>= 0).
        nullspace_velocity: (n,) joint velocity z; None: 0.
        nullspace_weight: the weight of ||q_dot - z||^2 (>= 0).
        task_weights: (m,) non-negative task row weights; None: all 1.
        singularity_epsilon: sigma_min below which adaptive damping starts (0: off).
        lambda_max: the adaptive damping at sigma_min = 0.

    Returns:
        QpResult(q_dot, active, iterations, status).

    Raises:
        ValueError: a malformed input, named in the message.
    """
    if singularity_epsilon > 0.0 and lambda_max > 0.0:
        J = np.asarray(J, dtype=float)
        sigma = smallest_singular_value(J)
        lam2 = adaptive_damping_squared(sigma, singularity_epsilon, lambda_max)
        damping = math.sqrt(damping * damping + lam2)
    H, f = qp_terms(
        J,
        v,
        weight=weight,
        damping=damping,
        nullspace_velocity=nullspace_velocity,
        nullspace_weight=nullspace_weight,
        task_weights=task_weights,
    )
    n = f.shape[0]
    lower = _vector('lower', lower, n)
    upper = _vector('upper', upper, n)
    _check_bounds(lower, upper)
    rows = _NO_CONSTRAINT_ROWS.get(n)
    if rows is None:  # no general constraints: every bound is a simple bound, all inequalities
        rows = _NO_CONSTRAINT_ROWS[n] = (np.zeros((0, n)), np.zeros(n, dtype=np.intc))
    x, _, flag, info = daqp.solve(H, f, rows[0], upper, lower, rows[1])
    if flag in _DAQP_OPTIMAL or flag == _DAQP_ITERATION_LIMIT:
        lam = info['lam']  # > 0: upper bound binds, < 0: lower bound binds
        if np.dot(lam, lam):
            # DAQP's x meets an active bound to ~1e-12; push it far past that bound so that the
            # clip below sets it exactly (a binding bound is finite; fewer calls than np.where)
            active = lam != 0.0
            push = np.sign(lam)
            push *= _FAR
            push += x
            x = push
        else:
            active = np.zeros(n, dtype=bool)
        q_dot = np.minimum(np.maximum(x, lower), upper)  # free joints: within, not to a tol.
        status = OPTIMAL if flag in _DAQP_OPTIMAL else ITERATION_LIMIT
    else:
        q_dot = np.minimum(np.maximum(np.zeros(n), lower), upper)
        status = SOLVER_FAILED
        active = np.zeros(n, dtype=bool)
    return QpResult(q_dot, active, int(info['iterations']), status)


_NO_WEIGHT = np.empty((0, 0))
_NO_VELOCITY = np.empty(0)
_NO_FLAGS = np.empty(0, dtype=np.int8)


def solve_velocity_qp_compiled(
    kernels: CompiledLoops,
    J: NDArray[np.float64],
    v: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    *,
    weight: Optional[NDArray[np.float64]] = None,
    damping: float = 0.0,
    nullspace_velocity: Optional[NDArray[np.float64]] = None,
    nullspace_weight: float = 1e-6,
    singularity_epsilon: float = 0.0,
    lambda_max: float = 0.0,
) -> Optional[QpResult]:
    """:func:`solve_velocity_qp` (without task weights) from machine code: the same QP, solved
    by kernels.loops.velocity_qp (a primal active-set method for bounds, Nocedal and Wright
    Alg. 16.3) instead of DAQP, the same unique minimiser up to rounding; the control period of
    ``solver: qp`` when ``compiled_kernels`` is on.

    Args:
        kernels: the compiled loops (kernels.loops.compiled()).
        J: (m, n) task Jacobian (rows already masked), float64.
        v: (m,) task velocity.
        lower: (n,) lower velocity bounds (rad/s or m/s).
        upper: (n,) upper velocity bounds.
        weight: (n, n) SPD joint metric W; None: identity.
        damping: the constant damping factor lambda (>= 0).
        nullspace_velocity: (n,) joint velocity z; None: 0.
        nullspace_weight: the weight of ||q_dot - z||^2 (> 0: H is then positive definite).
        singularity_epsilon: sigma_min below which adaptive damping starts (0: off).
        lambda_max: the adaptive damping at sigma_min = 0.

    Returns:
        QpResult(q_dot, active, iterations, OPTIMAL), or None where :func:`solve_velocity_qp`
        must answer: an input of another shape or type, terms that are not finite, bounds that
        admit no velocity (it names them) or a problem the active-set loop gives up on (DAQP
        solves it).
    """
    n = J.shape[-1]
    q_dot = np.empty(n)
    state = np.empty(n, dtype=np.int8)
    try:  # (the kernel has one signature: another dtype, rank or layout is a TypeError)
        solved, iterations = kernels.velocity_qp(
            J,
            v,
            _NO_WEIGHT if weight is None else weight,
            damping,
            singularity_epsilon,
            lambda_max,
            nullspace_weight,
            _NO_VELOCITY if nullspace_velocity is None else nullspace_velocity,
            lower,
            upper,
            q_dot,
            state,
        )
    except TypeError:
        return None
    if solved != loops.QP_SOLVED:  # shapes, terms or bounds it refuses, or a problem it
        return None  # gives up on
    return QpResult(q_dot, state != loops.QP_FREE, iterations, OPTIMAL)


def solve_velocity_qp_in_box_compiled(
    kernels: CompiledLoops,
    J: NDArray[np.float64],
    v: NDArray[np.float64],
    box: tuple,
    *,
    weight: Optional[NDArray[np.float64]] = None,
    damping: float = 0.0,
    nullspace_velocity: Optional[NDArray[np.float64]] = None,
    nullspace_weight: float = 1e-6,
    singularity_epsilon: float = 0.0,
    lambda_max: float = 0.0,
) -> Optional[tuple[NDArray[np.float64], NDArray[np.int8], int, int]]:
    """:func:`solve_velocity_qp_compiled` with the limiter's box computed in the same call
    (kernels.loops.qp_period without its limiter's step: qp_box, then velocity_qp; the same
    bits as the two calls).

    Args:
        kernels: the compiled loops (kernels.loops.compiled()).
        J: (m, n) task Jacobian (rows already masked), float64.
        v: (m,) task velocity.
        box: CommandLimiter.compiled_box(q): the box's inputs.
        weight: (n, n) SPD joint metric W; None: identity.
        damping: the constant damping factor lambda (>= 0).
        nullspace_velocity: (n,) joint velocity z; None: 0.
        nullspace_weight: the weight of ||q_dot - z||^2 (> 0).
        singularity_epsilon: sigma_min below which adaptive damping starts (0: off).
        lambda_max: the adaptive damping at sigma_min = 0.

    Returns:
        (q_dot, state, iterations, active): the solution, the bound states (kernels.loops
        QP_FREE ...), the active-set iterations and how many bounds bind; None where
        :func:`solve_velocity_qp` must answer (as for solve_velocity_qp_compiled).
    """
    n = J.shape[-1]
    q_dot = np.empty(n)
    state = np.empty(n, dtype=np.int8)
    try:  # (the kernel has one signature: another dtype, rank or layout is a TypeError)
        solved, iterations, active, _, _, _ = kernels.qp_period(
            J,
            v,
            _NO_WEIGHT if weight is None else weight,
            damping,
            singularity_epsilon,
            lambda_max,
            nullspace_weight,
            _NO_VELOCITY if nullspace_velocity is None else nullspace_velocity,
            *box,
            q_dot,
            state,
            False,  # (the limiter: its caller's)
            False,
            False,
            _NO_VELOCITY,
            _NO_FLAGS,
        )
    except TypeError:
        return None
    if solved != loops.QP_SOLVED:
        return None
    return q_dot, state, iterations, active
