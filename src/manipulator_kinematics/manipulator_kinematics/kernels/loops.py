"""Compiled loops of the control period (numba, optional): the scalar work around the LAPACK
calls, run as machine code instead of Python bytecode.

Each function here is the twin of a Python method that stays the reference and the fallback:

* :func:`limit_ramp` — ``CommandLimiter._step_ramp`` with ``_stop_and_scale`` (servo/limiter.py):
  the same floating-point operations in the same order, so the same bits (numba compiles
  without fast-math: no reassociation, no fused multiply-add);
* :func:`certified_solve` — the Weyl-certificate test and the damped normal equations of
  ``ResolvedRateController._step_plain`` (control/resolved_rate.py), a Cholesky solve of
  J Jᵀ + λ²I: the same q_dot up to rounding, where the Python path calls
  ``damped_normal_solve`` (LAPACK's gesv);

numba is used when it imports (requirements.txt pins it) and the environment variable
``MANIPULATOR_KINEMATICS_COMPILED`` is not ``0``; otherwise :data:`COMPILED` is False and the
callers take their Python path (the functions here then are not called: they run as plain
Python too, only slower). The functions are compiled on first use and cached on disk
(numba's ``cache=True``: the next process loads them in milliseconds);
:func:`compiled` compiles them at model load, so that no control period pays for it.
"""

import importlib.util
import math
import os
from typing import Any, Callable, NamedTuple, Optional

import numpy as np

# numba itself is imported on first use (compiled(): it costs most of a second): a process
# that runs no control loop (jacobian_node, the bag tools) never pays for it
COMPILED = (
    os.environ.get('MANIPULATOR_KINEMATICS_COMPILED', '1') != '0'
    and importlib.util.find_spec('numba') is not None
)

# the rows of the limiter's parameter table (limit_ramp's ``table``), one column per joint
UPPER, LOWER, FAR, ACCELERATION, BAND, BAND_TOL, MAX_VELOCITY = range(7)
# limit_ramp's per-joint flags
STOPPED, BOUNDED, CLIPPED = 1, 2, 4


def stop_speed(d: float, a: float, dt: float) -> float:
    """The largest speed toward a limit ``d`` away from which a stop at ``a`` (changes of a dt
    per period) still ends inside it, for one joint on floats: 0 for d <= 0, else
    ``min(d / dt, max(sqrt(2 a d) - a dt / 2, min(a dt, d / dt)))`` (servo/limits.py
    ``stopping_speed`` on arrays; ``max(x, y)`` written as ``y if y > x else x``, as Python's).

    Args:
        d: distance to the limit (rad or m).
        a: the acceleration limit (rad/s^2 or m/s^2; inf: none).
        dt: the control period (s).

    Returns:
        The speed (rad/s or m/s, >= 0).
    """
    if d <= 0.0:
        return 0.0
    step_bound = d / dt
    if a == math.inf:
        return step_bound
    x = math.sqrt(2.0 * a * d) - 0.5 * a * dt
    y = a * dt
    if step_bound < y:
        y = step_bound
    if y > x:
        x = y
    return x if x < step_bound else step_bound


def ramp_factor(s: float, t: float, p: float, b: float, tolerance: float) -> float:
    """The acceleration ramp's factor so far, ``s``, lowered for one joint whose change
    ``|t - p|`` exceeds its band (up to the ramp's rounding ``tolerance``, the change is within
    it and the target is reached exactly): ``min(s, b / |t - p|)``.

    Args:
        s: the factor over the joints before this one (1.0 to start).
        t: the joint's target command.
        p: its last command.
        b: its band (the most a command may change in a period).
        tolerance: the band with the ramp's rounding tolerance.

    Returns:
        The factor in [0, 1].
    """
    size = t - p
    if size < 0.0:
        size = -size
    if size > tolerance:
        r = b / size
        if r < s:
            return r
    return s


def clip_in_band(x: float, lo: float, hi: float, p: float, b: float, v: float) -> float:
    """``x`` clipped to the velocity limit ``v``, the position bound [lo, hi] and the
    acceleration band [p - b, p + b] around the last command ``p``; where they conflict the
    band wins (a command never jumps by more than the band in one period).

    Args:
        x: the command (rad/s or m/s).
        lo, hi: the lowest and highest velocity the position bound allows.
        p: the last period's command.
        b: the band (the most a command may change in a period).
        v: the velocity limit.

    Returns:
        The clipped command.
    """
    bl = p - b
    bh = p + b
    h = v if v < hi else hi
    if bl > h:
        h = bl
    if bh < h:
        h = bh
    nv = -v
    m = nv if nv > lo else lo
    if bh < m:
        m = bh
    if bl > m:
        m = bl
    x = m if m > x else x
    return h if h < x else x


def limit_ramp(
    wanted: np.ndarray,
    q: np.ndarray,
    table: np.ndarray,
    prev: np.ndarray,
    dt: float,
    halt_all: bool,
    out: np.ndarray,
    flags: np.ndarray,
) -> tuple:
    """One period of CommandLimiter.step without Ruckig (its _stop_and_scale and _step_ramp):
    a joint at a position limit moving toward it stops, one factor scales the vector into the
    velocity limits, each joint near a limit is clipped to its braking bound, one factor ramps
    the change within the acceleration band, and the joints with a position bound are boxed
    within the band again.

    Args:
        wanted: the wanted joint velocity (a non-finite entry, or a length other than the
            table's: stop).
        q: the measured positions (a non-finite entry or another length: the position limits
            are left open).
        table: 7 x n, the rows UPPER, LOWER (the position limits less the margin), FAR (the
            distance beyond which the position bound is open), ACCELERATION (braking), BAND
            (the acceleration band per period), BAND_TOL (the band with the ramp's tolerance),
            MAX_VELOCITY.
        prev: the last period's command.
        dt: the control period (s).
        halt_all: a joint stopped at a limit stops every joint.
        out: this period's command (written).
        flags: per joint, STOPPED | BOUNDED | CLIPPED (written).

    Returns:
        (ramped: the acceleration factor was < 1, the velocity factor, how many joints are
        held: stopped at a limit or clipped by its bound).
    """
    n = table.shape[1]
    upper, lower, far = table[UPPER], table[LOWER], table[FAR]
    acc, band, band_tol, vmax = (
        table[ACCELERATION],
        table[BAND],
        table[BAND_TOL],
        table[MAX_VELOCITY],
    )
    target = np.zeros(n)
    finite = wanted.shape[0] == n
    if finite:
        for i in range(n):
            if not math.isfinite(wanted[i]):
                finite = False
                break
    if finite:
        target[:] = wanted
    known = q.shape[0] == n
    if known:
        for i in range(n):
            if not math.isfinite(q[i]):
                known = False
                break
    # 1. the stop at a limit and the velocity factor
    stopped = 0
    peak = 0.0
    for i in range(n):
        flags[i] = 0
        t = target[i]
        if known and ((t > 0.0 and q[i] >= upper[i]) or (t < 0.0 and q[i] <= lower[i])):
            flags[i] = STOPPED
            stopped += 1
            target[i] = 0.0
        elif t:
            v = vmax[i]
            ratio = ((t if t > 0.0 else -t) / v) if v > 0.0 else math.inf
            if ratio > peak:
                peak = ratio
    if stopped and halt_all:
        target[:] = 0.0
        peak = 0.0
    scale = 1.0
    if peak > 1.0:
        scale = 1.0 / peak
        for i in range(n):
            target[i] = target[i] * scale
    # 2. the position box (a bound only within `far` of a limit), the clip, the ramp factor
    s = 1.0
    held = stopped
    lows = np.empty(n)
    highs = np.empty(n)
    bounded = 0
    for i in range(n):
        t = target[i]
        if known:
            x = q[i]
            du = upper[i] - x
            dl = x - lower[i]
            f = far[i]
            if du < f or dl < f:
                hi = _stop_speed_c(du, acc[i], dt) if du < f else math.inf
                lo = -_stop_speed_c(dl, acc[i], dt) if dl < f else -math.inf
                lows[i] = lo
                highs[i] = hi
                flags[i] |= BOUNDED
                bounded += 1
                c = lo if lo > t else t
                if hi < c:
                    c = hi
                if c != t and not flags[i] & STOPPED:
                    flags[i] |= CLIPPED
                    held += 1
                t = c
        out[i] = t
        s = _ramp_factor_c(s, t, prev[i], band[i], band_tol[i])
    # 3. the ramp; the box again within the band for the joints with a position bound
    ramped = s < 1.0
    if ramped:
        for i in range(n):
            p = prev[i]
            out[i] = p + s * (out[i] - p)
    if bounded:
        for i in range(n):
            if not flags[i] & BOUNDED:
                continue
            out[i] = _clip_in_band_c(out[i], lows[i], highs[i], prev[i], band_tol[i], vmax[i])
    for i in range(n):
        if not math.isfinite(out[i]):  # cannot happen with finite limits; never NaN
            out[:] = 0.0
            break
    return ramped, scale, held


def certified_solve(
    J: np.ndarray, J_ref: np.ndarray, room: float, v: np.ndarray, lam2: float, q_dot: np.ndarray
) -> bool:
    """The Weyl certificate's test and solve of ResolvedRateController._step_plain: when
    ||J - J_ref||_F < room, q_dot = J^T (J J^T + lambda^2 I)^-1 v (m <= n; else
    (J^T J + lambda^2 I)^-1 J^T v) by a Cholesky factorisation of the normal matrix (Golub and
    Van Loan, Matrix Computations, 4th ed., Alg. 4.2.2), the SVD solve up to rounding
    (kinematics.solvers.damped_normal_solve, which solves it by LU, is the reference).

    Args:
        J: this period's m x n Jacobian.
        J_ref: the m x n Jacobian of the last SVD.
        room: how far J may move from J_ref with the certificate holding.
        v: the m-vector task velocity.
        lam2: lambda^2, the solver's constant damping under the certificate.
        q_dot: the n-vector solution (written when the result is True).

    Returns:
        True when the certificate holds and q_dot is finite (else False: take the SVD).
    """
    m, n = J.shape
    d = 0.0
    for i in range(m):
        for j in range(n):
            e = J[i, j] - J_ref[i, j]
            d += e * e
    if not math.sqrt(d) < room:
        return False
    wide = m <= n
    k = m if wide else n
    # the normal matrix's lower triangle, then its Cholesky factor in place
    L = np.empty((k, k))
    for i in range(k):
        for j in range(i + 1):
            acc = 0.0
            if wide:
                for c in range(n):
                    acc += J[i, c] * J[j, c]
            else:
                for r in range(m):
                    acc += J[r, i] * J[r, j]
            L[i, j] = acc
        L[i, i] += lam2
    for j in range(k):
        acc = L[j, j]
        for c in range(j):
            acc -= L[j, c] * L[j, c]
        if not acc > 0.0:
            return False
        pivot = math.sqrt(acc)
        L[j, j] = pivot
        for i in range(j + 1, k):
            acc = L[i, j]
            for c in range(j):
                acc -= L[i, c] * L[j, c]
            L[i, j] = acc / pivot
    # the right-hand side: v (wide) or J^T v
    y = np.empty(k)
    for i in range(k):
        if wide:
            y[i] = v[i]
        else:
            acc = 0.0
            for r in range(m):
                acc += J[r, i] * v[r]
            y[i] = acc
    for i in range(k):  # L y' = y
        acc = y[i]
        for c in range(i):
            acc -= L[i, c] * y[c]
        y[i] = acc / L[i, i]
    for i in range(k - 1, -1, -1):  # L^T x = y'
        acc = y[i]
        for c in range(i + 1, k):
            acc -= L[c, i] * y[c]
        y[i] = acc / L[i, i]
    for c in range(n):
        if wide:
            acc = 0.0
            for r in range(m):
                acc += J[r, c] * y[r]
        else:
            acc = y[c]
        if not math.isfinite(acc):
            return False
        q_dot[c] = acc
    return True


def _nan_max(a: float, b: float) -> float:
    """numpy.maximum of two floats (a NaN wins)."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


def _nan_min(a: float, b: float) -> float:
    """numpy.minimum of two floats (a NaN wins)."""
    if a != a or b != b:
        return math.nan
    return a if a <= b else b


def _fmin(a: float, b: float) -> float:
    """numpy.fmin of two floats (a NaN loses)."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a <= b else b


def collision_scale(
    G: np.ndarray,
    distances: np.ndarray,
    thresholds: np.ndarray,
    dq: np.ndarray,
    prev: np.ndarray,
    measured: np.ndarray,
    wanted: np.ndarray,
    inverse_amax: np.ndarray,
    constants: np.ndarray,
) -> tuple:
    """CollisionLimit.scale's arithmetic after its checks, pair by pair in one loop (the numpy
    version stacks the pairs; both are held to reference_scale within rounding): each pair's
    distance predicted to first order and shortened by the approach over the lag, then the
    factor min(1, (d - m) / (t - m), v_stop(d - m) / r) of the module docstring of
    servo/collision_limit.py.

    Args:
        G: the rate rows (pairs x variables), d_dot = G q_dot.
        distances: each pair's distance at the check (m).
        thresholds: each pair's proximity threshold (m).
        dq: q - q at the check.
        prev: the last command.
        measured: the measured joint velocity (empty: none).
        wanted: the wanted command (empty or not finite: a stop, nothing limits).
        inverse_amax: 1 / the acceleration limits (0: none).
        constants: [lag (s), dt (s), the loop's period (s), the stop margin (m), the check's
            minimum distance (m), the deceleration share, the least approach speed (m/s),
            the factor below which a halt is exact].

    Returns:
        (factor, index of the limiting pair or -1, index of the closest pair, the closest
        distance, halted).
    """
    lag, dt, period, margin, minimum = (
        constants[0],
        constants[1],
        constants[2],
        constants[3],
        constants[4],
    )
    share_of_limit, least_speed, halt_scale = constants[5], constants[6], constants[7]
    pairs, n = G.shape
    has_measured = measured.shape[0] == n
    has_wanted = wanted.shape[0] == n
    for i in range(n if has_wanted else 0):
        if not math.isfinite(wanted[i]):  # a command that is not finite: nothing limits
            has_wanted = False
            break
    stop_time = 0.0
    if has_wanted:
        for i in range(n):
            x = abs(wanted[i]) * inverse_amax[i]
            if x > stop_time or x != x:
                stop_time = x
    share = share_of_limit * dt / period
    timed = math.isfinite(stop_time) and stop_time > 0.0
    closest = 0
    closest_value = math.inf
    closest_nan = False
    best = 1.0
    limiting = -1
    for k in range(pairs):
        rate = 0.0
        rate_measured = 0.0
        change = 0.0
        approach = 0.0
        for i in range(n):
            g = G[k, i]
            rate += g * prev[i]
            change += g * dq[i]
            if has_measured:
                rate_measured += g * measured[i]
            if has_wanted:
                approach += g * wanted[i]
        if has_measured:
            rate = _fmin(rate, rate_measured)
        d = distances[k] + change + _fmin(rate, 0.0) * lag
        # numpy.argmin: the first NaN, else the first least
        if not closest_nan:
            if d != d:
                closest, closest_nan = k, True
            elif d < closest_value:
                closest, closest_value = k, d
        if not has_wanted:
            continue
        r = -approach
        if r <= least_speed:
            continue
        room = d - margin
        proximity = room / (thresholds[k] - margin)
        proximity = min(proximity if proximity >= 0.0 else 0.0, 1.0)  # fmax(NaN, 0) is 0
        if timed:
            a = share * r / stop_time
            dd = _nan_max(room, 0.0)
            step_bound = dd / period
            ramp = math.sqrt(2.0 * a * dd) - 0.5 * a * period if math.isfinite(a) else math.inf
            ramp = _nan_max(ramp, _nan_min(a * period, step_bound))
            v = _nan_max(_nan_min(step_bound, ramp), 0.0)
        else:
            v = _nan_max(room, 0.0) / period
        factor = _fmin(proximity, v / r)
        if factor < halt_scale:
            factor = 0.0
        if factor < best:
            best, limiting = factor, k
    closest_d = minimum
    if pairs:
        dc = closest_value if not closest_nan else math.nan
        if dc < minimum:
            closest_d = dc
        if not (closest == 0 or dc < minimum):
            closest = 0
    return max(best, 0.0), limiting, closest, closest_d, best <= 0.0


# what limit_ramp calls: the functions above, or their compiled versions once compiled() ran
_stop_speed_c, _clip_in_band_c, _ramp_factor_c = stop_speed, clip_in_band, ramp_factor


class CompiledLoops(NamedTuple):
    """The loops of this module compiled by numba."""

    limit_ramp: Callable[..., tuple]
    certified_solve: Callable[..., bool]
    collision_scale: Callable[..., tuple]


_COMPILED: Optional[CompiledLoops] = None


def backend() -> str:
    """What runs the control period's loops, for the log: 'numba <version>' or why Python.

    Returns:
        One phrase.
    """
    if compiled() is not None:
        import numba

        return f'compiled by numba {numba.__version__}'
    if os.environ.get('MANIPULATOR_KINEMATICS_COMPILED', '1') == '0':
        return 'Python (MANIPULATOR_KINEMATICS_COMPILED=0)'
    return "Python (the 'numba' package is not installed)"


def compiled() -> Optional[CompiledLoops]:
    """The compiled loops, compiled (or loaded from numba's on-disk cache) and run once on the
    first call, so that no control period pays for it; None when :data:`COMPILED` is False.

    Returns:
        The compiled functions, or None.
    """
    global COMPILED, _COMPILED, _stop_speed_c, _clip_in_band_c, _ramp_factor_c
    global _nan_max, _nan_min, _fmin
    if _COMPILED is not None or not COMPILED:
        return _COMPILED
    try:
        import numba
    except ImportError:  # found but not importable (a broken install): the Python paths run
        COMPILED = False
        return None

    def jit(function: Callable[..., Any]) -> Any:
        return numba.njit(cache=True, nogil=True)(function)

    _stop_speed_c, _clip_in_band_c = jit(stop_speed), jit(clip_in_band)
    _ramp_factor_c = jit(ramp_factor)
    _nan_max, _nan_min, _fmin = jit(_nan_max), jit(_nan_min), jit(_fmin)
    loops = CompiledLoops(jit(limit_ramp), jit(certified_solve), jit(collision_scale))
    n = 2
    loops.limit_ramp(
        np.zeros(n),
        np.zeros(n),
        np.ones((7, n)),
        np.zeros(n),
        0.01,
        False,
        np.zeros(n),
        np.zeros(n, dtype=np.int8),
    )
    J = np.eye(2, 3)
    loops.certified_solve(J, J, 1.0, np.ones(2), 0.0, np.zeros(3))
    z, e = np.zeros(n), np.zeros(0)
    loops.collision_scale(np.ones((1, n)), np.ones(1), np.ones(1), z, z, e, z, z, np.ones(8))
    _COMPILED = loops
    return loops
