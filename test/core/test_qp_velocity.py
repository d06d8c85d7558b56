"""solve_velocity_qp (solver: qp): optimality (KKT) and agreement with an independent bounded
least-squares solver (scipy's BVLS) on random problems, bounds that always hold, the closed
forms of the unconstrained case, malformed input refused by name, and the Panda at a position
limit keeping its task through the other six joints (checked against the exact 6-joint
sub-problem)."""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from ros_harness import joint_limit_values
from scipy.optimize import lsq_linear

import manipulator_kinematics as mk
from manipulator_kinematics import robots
from manipulator_kinematics.control.qp_velocity import (
    OPTIMAL,
    SOLVER_FAILED,
    solve_velocity_qp,
    solve_velocity_qp_compiled,
)
from manipulator_kinematics.kernels import ChainKernels, loops

SEEDS = st.integers(0, 2**32 - 1)


def compiled_qp(J, v, lower, upper, task_weights=None, **options):
    """solve_velocity_qp_compiled (kernels.loops.velocity_qp, an active-set loop of our own)
    on the same problem; task weights folded into J and v (sqrt(Wt) J, sqrt(Wt) v: the same
    objective), since the pipeline passes none."""
    kernels = loops.compiled()
    assert kernels is not None  # numba is pinned
    J, v = np.asarray(J, dtype=float), np.asarray(v, dtype=float)
    if task_weights is not None:
        root = np.sqrt(task_weights)
        J, v = root[:, None] * J, root * v
    contiguous = {
        k: np.ascontiguousarray(x)
        for k, x in options.items()
        if k in ('weight', 'nullspace_velocity')
    }
    result = solve_velocity_qp_compiled(
        kernels,
        np.ascontiguousarray(J),
        np.ascontiguousarray(v),
        np.ascontiguousarray(lower, dtype=float),
        np.ascontiguousarray(upper, dtype=float),
        **{**options, **contiguous},
    )
    assert result is not None
    return result


# DAQP behind solve_velocity_qp, and the compiled active-set loop of the control period
QP_SOLVES = [
    pytest.param(solve_velocity_qp, id='daqp'),
    pytest.param(
        compiled_qp, id='compiled', marks=pytest.mark.skipif(not loops.COMPILED, reason='numba')
    ),
]


def random_problem(seed, tight=True):
    """J (m x n), v, bounds around the unconstrained solution so that some bind, and the cost
    options, from one seed."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 9))
    m = int(rng.integers(1, min(n, 6) + 1))
    J = rng.normal(size=(m, n))
    v = rng.normal(size=m)
    lower = -rng.uniform(0.0, 1.5, n) if tight else np.full(n, -1e6)
    upper = rng.uniform(0.0, 1.5, n) if tight else np.full(n, 1e6)
    shift = rng.normal(size=n) * 0.5 * (rng.random(n) < 0.3)  # some boxes exclude 0
    lower, upper = lower + shift, upper + shift
    pinned = rng.random(n) < 0.1  # lower == upper
    lower[pinned] = upper[pinned]
    options = dict(
        damping=float(rng.choice([0.0, 0.05, 0.3])),
        nullspace_weight=float(rng.choice([1e-3, 1e-2, 0.1])),
    )
    if rng.random() < 0.5:
        options['task_weights'] = rng.uniform(0.1, 3.0, m)
    if rng.random() < 0.5:
        A = rng.normal(size=(n, n))
        options['weight'] = A @ A.T + n * np.eye(n)
    if rng.random() < 0.5:
        options['nullspace_velocity'] = rng.normal(size=n)
    return J, v, lower, upper, options


def objective_terms(J, v, options):
    """H and f of 1/2 x^T H x + f^T x written out from the definition (not qp_velocity's)."""
    m, n = J.shape
    Wt = np.diag(options.get('task_weights', np.ones(m)))
    W = options.get('weight', np.eye(n))
    lam = options['damping']
    mu = options['nullspace_weight']
    z = options.get('nullspace_velocity', np.zeros(n))
    return J.T @ Wt @ J + lam**2 * W + mu * np.eye(n), -(J.T @ Wt @ v + mu * z)


def bvls_reference(J, v, lower, upper, options):
    """The same problem as bounded least squares ||A x - b||^2 solved by scipy's BVLS:
    A = [Wt^1/2 J; lambda L^T; sqrt(mu) I] with W = L L^T, b = [Wt^1/2 v; 0; sqrt(mu) z]."""
    m, n = J.shape
    sw = np.sqrt(options.get('task_weights', np.ones(m)))
    L = np.linalg.cholesky(options.get('weight', np.eye(n)))
    mu = options['nullspace_weight']
    z = options.get('nullspace_velocity', np.zeros(n))
    A = np.vstack([sw[:, None] * J, options['damping'] * L.T, np.sqrt(mu) * np.eye(n)])
    b = np.concatenate([sw * v, np.zeros(n), np.sqrt(mu) * z])
    pinned = lower == upper  # BVLS wants lower < upper: substitute them out
    free = ~pinned
    b_free = b - A[:, pinned] @ lower[pinned]
    x = lower.copy()
    x[free] = lsq_linear(
        A[:, free],
        b_free,
        bounds=(lower[free], upper[free]),
        method='bvls',
        tol=1e-15,
        lsmr_tol=None,
    ).x
    return x


@pytest.mark.parametrize('solve', QP_SOLVES)
@settings(max_examples=300, deadline=None)
@given(seed=SEEDS)
def test_kkt_conditions_and_agreement_with_bvls(solve, seed):
    J, v, lower, upper, options = random_problem(seed)
    result = solve(J, v, lower, upper, **options)
    assert result.status == OPTIMAL
    x = result.q_dot
    assert np.all(lower <= x) and np.all(x <= upper)
    H, f = objective_terms(J, v, options)
    g = H @ x + f
    tol = 1e-8 * (1.0 + np.abs(H).max() * np.abs(x).max() + np.abs(f).max())
    at_lower = x <= lower + 1e-12
    at_upper = x >= upper - 1e-12
    free = ~(at_lower | at_upper)
    assert np.all(np.abs(g[free]) <= tol), g[free]
    assert np.all(g[at_lower & ~at_upper] >= -tol)  # pushing below: the bound holds it
    assert np.all(g[at_upper & ~at_lower] <= tol)
    # a strictly convex QP has one minimiser: an independent solver finds the same one
    np.testing.assert_allclose(x, bvls_reference(J, v, lower, upper, options), atol=1e-8)
    # a bound reported binding holds its joint there, and a joint pushed hard against its
    # bound is reported binding
    assert np.all((at_lower | at_upper)[result.active])
    pushed = (at_lower & (g > 1e3 * tol)) | (at_upper & (g < -1e3 * tol))
    assert np.all(result.active[pushed & (lower < upper)])


@pytest.mark.parametrize('solve', QP_SOLVES)
@settings(max_examples=300, deadline=None)
@given(seed=SEEDS, twist_scale=st.sampled_from([1.0, 1e3, 1e6]))
def test_bounds_always_hold_exactly(solve, seed, twist_scale):
    """Huge twists, boxes that exclude zero, pinned joints, infinite sides: never outside."""
    J, v, lower, upper, options = random_problem(seed)
    rng = np.random.default_rng(seed + 1)
    lower = np.where(rng.random(len(lower)) < 0.15, -np.inf, lower)
    upper = np.where(rng.random(len(upper)) < 0.15, np.inf, upper)
    result = solve(J, v * twist_scale, lower, upper, **options)
    assert np.isfinite(result.q_dot).all()
    assert np.all(lower <= result.q_dot) and np.all(result.q_dot <= upper)
    assert result.status == OPTIMAL


def test_strided_inputs_are_read_correctly():
    """Views with strides (a column of a matrix, every other entry) give the same answer as
    their contiguous copies: DAQP's wrapper reads raw buffers as contiguous, so
    solve_velocity_qp must hand it contiguous ones."""
    rng = np.random.default_rng(77)
    J = rng.normal(size=(6, 7))
    v = np.full(6, 10.0)  # every bound binds
    lower, upper = np.full(7, -0.1), np.full(7, 0.1)
    lo_rows = np.stack([lower, lower - 5.0], axis=1)  # lower is column 0: stride 2
    up_rows = np.stack([upper, upper + 5.0], axis=1)
    v_strided = np.repeat(v, 2)[::2]
    a = solve_velocity_qp(J, v, lower, upper)
    b = solve_velocity_qp(np.asfortranarray(J), v_strided, lo_rows[:, 0], up_rows[:, 0])
    assert np.all(np.abs(b.q_dot) <= 0.1)
    np.testing.assert_array_equal(a.q_dot, b.q_dot)


def test_unconstrained_is_damped_least_squares():
    rng = np.random.default_rng(5)
    wide = np.full(7, 1e9)
    for m in (6, 4, 3):
        J = rng.normal(size=(m, 7))
        v = rng.normal(size=m)
        lam = 0.08
        # q_dot = J^T (J J^T + lambda^2 I)^-1 v: the m x m form, not the n x n one the QP uses
        expected = J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(m), v)
        result = solve_velocity_qp(J, v, -wide, wide, damping=lam, nullspace_weight=0.0)
        np.testing.assert_allclose(result.q_dot, expected, rtol=1e-9, atol=1e-12)
        assert not result.active.any()
        # weighted: W^-1 J^T (J W^-1 J^T + lambda^2 I)^-1 v (push-through identity)
        A = rng.normal(size=(7, 7))
        W = A @ A.T + 7 * np.eye(7)
        Wi = np.linalg.inv(W)
        expected = Wi @ J.T @ np.linalg.solve(J @ Wi @ J.T + lam**2 * np.eye(m), v)
        result = solve_velocity_qp(J, v, -wide, wide, weight=W, damping=lam, nullspace_weight=0)
        np.testing.assert_allclose(result.q_dot, expected, rtol=1e-9, atol=1e-12)


def test_nullspace_velocity_is_followed_in_the_null_space():
    """mu ||q_dot - z||^2 alone in the null space of J: there q_dot's component is z's."""
    rng = np.random.default_rng(8)
    J = rng.normal(size=(6, 7))
    v = rng.normal(size=6)
    z = rng.normal(size=7)
    wide = np.full(7, 1e9)
    mu = 1e-8
    result = solve_velocity_qp(J, v, -wide, wide, nullspace_velocity=z, nullspace_weight=mu)
    null = np.linalg.svd(J)[2][-1]  # unit vector spanning the null space
    assert np.dot(null, result.q_dot) == pytest.approx(np.dot(null, z), abs=1e-6)
    # elsewhere mu costs a task error of about mu |z| / sigma^2: small, not zero
    np.testing.assert_allclose(J @ result.q_dot, v, atol=1e-5)
    # closed form (J^T J + mu I)^-1 (J^T v + mu z)
    expected = np.linalg.solve(J.T @ J + mu * np.eye(7), J.T @ v + mu * z)
    np.testing.assert_allclose(result.q_dot, expected, rtol=1e-6)  # H's condition ~ 1/mu


def test_no_regularisation_still_solves_the_task():
    """damping = nullspace_weight = 0 on a redundant arm: H is singular, the task still exact."""
    rng = np.random.default_rng(9)
    J = rng.normal(size=(6, 7))
    v = rng.normal(size=6) * 0.1
    wide = np.full(7, 1e3)
    result = solve_velocity_qp(J, v, -wide, wide, nullspace_weight=0.0)
    assert result.status == OPTIMAL
    np.testing.assert_allclose(J @ result.q_dot, v, atol=1e-6)


def test_a_failed_solve_returns_the_feasible_point_nearest_to_rest():
    """A weight that is not positive definite makes the QP non-convex: DAQP refuses it, and the
    answer is clip(0, lower, upper) with status solver_failed, never NaN or a bound crossed."""
    J = np.random.default_rng(1).normal(size=(6, 7))
    lower = np.r_[0.2, -np.ones(5), -0.5]
    upper = np.r_[np.ones(6), -0.3]
    result = solve_velocity_qp(J, np.ones(6), lower, upper, weight=-50 * np.eye(7), damping=1.0)
    assert result.status == SOLVER_FAILED
    np.testing.assert_array_equal(result.q_dot, [0.2, 0, 0, 0, 0, 0, -0.3])
    assert not result.active.any()


@pytest.mark.parametrize(
    'case, words',
    [
        (dict(J=np.full((6, 7), np.nan)), 'J has a non-finite entry'),
        (dict(v=np.array([0, 0, np.inf, 0, 0, 0.0])), 'v has a non-finite entry at index [2]'),
        (dict(v=np.zeros(5)), 'v must have shape (6,)'),
        (dict(J=np.zeros(7)), 'J must be a 2-D'),
        (dict(lower=np.r_[np.zeros(6), np.nan]), 'velocity bounds of joint 6'),
        (dict(lower=np.r_[2.0, np.zeros(6)]), 'velocity bounds of joint 0'),
        (dict(upper=np.r_[np.ones(3), -np.inf, np.ones(3)]), 'velocity bounds of joint 3'),
        (dict(upper=np.ones(6)), 'upper must have shape (7,)'),
        (dict(weight=np.eye(6)), 'weight must have shape (7, 7)'),
        (dict(weight=np.diag([1, 1, 1, np.nan, 1, 1, 1.0])), 'weight has a non-finite entry'),
        (
            dict(nullspace_velocity=np.r_[np.nan, np.zeros(6)]),
            'nullspace_velocity has a non-finite',
        ),
        (dict(task_weights=-np.ones(6)), 'task_weights must be >= 0'),
        (dict(task_weights=np.r_[np.nan, np.ones(5)]), 'task_weights'),
        (dict(damping=-0.1), 'damping must be finite and >= 0'),
        (dict(nullspace_weight=np.nan), 'nullspace_weight must be finite'),
    ],
)
def test_malformed_input_is_refused_by_name(case, words):
    J = np.random.default_rng(3).normal(size=(6, 7))
    args = dict(J=J, v=np.ones(6), lower=-np.ones(7), upper=np.ones(7), damping=0.1)
    args.update(case)
    with pytest.raises(ValueError) as err:
        solve_velocity_qp(
            args.pop('J'), args.pop('v'), args.pop('lower'), args.pop('upper'), **args
        )
    assert words in str(err.value)
    assert '\n' not in str(err.value)


def panda_at_limit_trials(count, seed=2024, dt=0.01):
    """The issue's scenario: a random Panda configuration (condition number < 30), one joint
    1e-3 rad from a limit, a twist whose minimum-norm q_dot drives that joint past the limit
    within one period while every q_dot stays under 80 % of its velocity limit."""
    chain = robots.load('panda')
    kin = ChainKernels(chain)
    lo, hi, vmax = chain.lower_limits, chain.upper_limits, chain.velocity_limits
    rng = np.random.default_rng(seed)
    while count:
        q = rng.uniform(lo + 0.05, hi - 0.05)
        i = int(rng.integers(7))
        q[i] = hi[i] - 1e-3 if rng.random() < 0.5 else lo[i] + 1e-3
        J = kin.jacobian(q)
        s = np.linalg.svd(J, compute_uv=False)
        if s[0] / s[-1] > 30.0:
            continue
        v = np.r_[rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.3]
        q_dot = np.linalg.pinv(J) @ v
        toward = 1.0 if hi[i] - q[i] < q[i] - lo[i] else -1.0
        if q_dot[i] * toward < 0.0:
            v, q_dot = -v, -q_dot
        if abs(q_dot[i]) * dt <= 1e-3 or np.any(np.abs(q_dot) > 0.8 * vmax):
            continue
        lower = np.maximum(-vmax, (lo - q) / dt)
        upper = np.minimum(vmax, (hi - q) / dt)
        # the independent answer: joint i at its bound, the other six solve J_-i x = v - J_i b
        b = upper[i] if toward > 0 else lower[i]
        others = np.arange(7) != i
        exact = np.empty(7)
        exact[i] = b
        exact[others] = np.linalg.solve(J[:, others], v - J[:, i] * b)
        if np.any(exact < lower) or np.any(exact > upper):
            continue  # another bound would bind too
        count -= 1
        yield q, J, v, lower, upper, i, exact, lo, hi


def test_panda_at_a_position_limit_keeps_the_task():
    dt = 0.01
    mu = 1e-8
    errors = []
    for q, J, v, lower, upper, i, exact, lo, hi in panda_at_limit_trials(40, dt=dt):
        result = solve_velocity_qp(J, v, lower, upper, nullspace_weight=mu)
        assert result.status == OPTIMAL
        assert result.active[i] and result.active.sum() == 1
        assert result.q_dot[i] == exact[i]  # held exactly at its bound
        # the same active set solved by hand: the six others minimise
        # ||J_-i x - (v - J_i b)||^2 + mu ||x||^2, x = (J_-i^T J_-i + mu I)^-1 J_-i^T (v - J_i b)
        others = np.arange(7) != i
        Jo = J[:, others]
        damped = np.linalg.solve(Jo.T @ Jo + mu * np.eye(6), Jo.T @ (v - J[:, i] * exact[i]))
        np.testing.assert_allclose(result.q_dot[others], damped, rtol=1e-6, atol=1e-9)
        # and the task is kept: within 1e-3 of the exact 6-joint solution (mu's bias)
        np.testing.assert_allclose(result.q_dot, exact, atol=1e-3 * np.abs(exact).max())
        q_next = q + result.q_dot * dt
        assert np.all(q_next >= lo) and np.all(q_next <= hi)  # no position limit left
        errors.append(np.linalg.norm(J @ result.q_dot - v) / np.linalg.norm(v))
        # what the node did before: the minimum-norm q_dot with the limited joint stopped
        clamped = np.linalg.pinv(J) @ v
        clamped[i] = 0.0
        assert np.linalg.norm(J @ clamped - v) / np.linalg.norm(v) > 0.05
    # Pink (bench/bench_qp_limits.py) keeps this task to ~1e-12; the issue asks <= Pink + 0.01
    assert np.median(errors) < 1e-6 and max(errors) < 1e-4


def test_docs_example():
    """The worked example of docs/motion_pipeline.md "solver: qp" runs and its assertions hold."""
    import pathlib

    page = pathlib.Path(__file__).resolve().parents[2] / 'docs' / 'motion_pipeline.md'
    text = page.read_text()
    section = text[text.index('## solver: qp') :]
    code = section[section.index('```python\n') + 10 :]
    code = code[: code.index('```')]
    assert 'solve_velocity_qp' in code and 'assert' in code
    exec(compile(code, 'docs/motion_pipeline.md (solver: qp)', 'exec'), {})


def test_default_nullspace_weight_keeps_the_task():
    """The default mu is 1e-6 (<< sigma_min^2): without bounds the solution is the closed form
    (J^T J + mu I)^-1 J^T v with mu = 1e-6, and the task error stays below mu / sigma_min^2
    (a weight of 1e-3 would cost ~mu / (sigma^2 + mu) = 1 % and more here)."""
    chain = robots.load('panda')
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.5, 0.3])
    J = mk.jacobian_base(chain, q)
    s_min = np.linalg.svd(J, compute_uv=False)[-1]
    v = np.array([0.05, -0.02, 0.03, 0.1, -0.2, 0.05])
    wide = np.full(7, 1e9)
    result = solve_velocity_qp(J, v, -wide, wide)
    expected = np.linalg.solve(J.T @ J + 1e-6 * np.eye(7), J.T @ v)
    np.testing.assert_allclose(result.q_dot, expected, rtol=1e-7, atol=1e-10)
    task_error = np.linalg.norm(J @ result.q_dot - v) / np.linalg.norm(v)
    assert task_error < 1e-6 / s_min**2


@pytest.mark.parametrize('shape', [(6, 7), (6, 6), (2, 3), (7, 3), (1, 1)])
def test_smallest_singular_value_is_numpys(shape):
    """sigma_min from the Gram matrix's lowest eigenvalue (the LAPACK routine called directly)
    agrees with numpy.linalg.svd on random, rank-deficient and badly scaled matrices."""
    from manipulator_kinematics.control.qp_velocity import smallest_singular_value

    rng = np.random.default_rng(sum(shape))
    for k in range(200):
        J = rng.normal(size=shape) * 10.0 ** rng.uniform(-3, 3)
        if k % 4 == 0 and min(shape) > 1:  # rank deficient: sigma_min ~ 0
            J[-1] = J[0]
        s = np.linalg.svd(J, compute_uv=False)
        # through J J^T the smallest singular value is exact to ~eps * sigma_max^2 / sigma_min
        assert abs(smallest_singular_value(J) - s[-1]) <= 1e-7 * s[0] + 1e-12 * s[-1]


def test_smallest_singular_value_of_a_non_finite_matrix_fails_like_numpy():
    """A NaN in J does not become a silent sigma_min: it is NaN or numpy's LinAlgError."""
    from manipulator_kinematics.control.qp_velocity import smallest_singular_value

    J = np.ones((6, 7))
    J[2, 3] = np.nan
    try:
        sigma = smallest_singular_value(J)
    except np.linalg.LinAlgError:
        return
    assert not np.isfinite(sigma)


@pytest.mark.skipif(not loops.COMPILED, reason='numba')
@pytest.mark.parametrize('robot', ['ur5e', 'panda'])
def test_compiled_qp_is_daqps_minimiser_near_singularities_and_limits(robot):
    """The control period's compiled QP against DAQP on the robots' own problems: random
    configurations, the 5 % nearest a singularity (sigma_min below and around the adaptive
    damping's epsilon, where the compiled Cholesky proof of sigma_min >= epsilon must fail and
    the eigenvalues be taken), a third of them with one joint at a position limit; the
    defaults of solver: qp."""
    from manipulator_kinematics.servo.settings import ControlSettings

    chain = robots.load(robot)
    kin = ChainKernels(chain)
    defaults = ControlSettings()
    eps, lam = defaults.singularity_epsilon, defaults.lambda_max
    rng = np.random.default_rng(7)
    lo, hi, vmax = chain.lower_limits, chain.upper_limits, chain.velocity_limits
    pool = lo + (hi - lo) * rng.random((4000, chain.dof))
    sigma = np.array([np.linalg.svd(kin.jacobian(q), compute_uv=False)[-1] for q in pool])
    near = pool[np.argsort(sigma)[:200]]
    dt, damped, worst = 0.01, 0, 0.0
    for k, q in enumerate(np.vstack([pool[:400], near])):
        q = q.copy()
        if k % 3 == 0:  # one joint at a limit, less than a period's motion away
            i = int(rng.integers(chain.dof))
            q[i] = hi[i] - 1e-3 if rng.random() < 0.5 else lo[i] + 1e-3
        J = kin.jacobian(q)
        v = rng.normal(0.0, 0.3, 6)
        lower = np.maximum(-vmax, (lo - q) / dt)
        upper = np.minimum(vmax, (hi - q) / dt)
        options = dict(singularity_epsilon=eps, lambda_max=lam, nullspace_weight=1e-6)
        a = solve_velocity_qp(J, v, lower, upper, **options)
        b = compiled_qp(J, v, lower, upper, **options)
        assert b.status == OPTIMAL
        assert np.all(lower <= b.q_dot) and np.all(b.q_dot <= upper)
        error = np.abs(a.q_dot - b.q_dot).max() / (1.0 + np.abs(a.q_dot).max())
        worst = max(worst, error)
        damped += np.linalg.svd(J, compute_uv=False)[-1] < eps
    assert worst < 1e-8, worst
    assert 100 < damped < 500  # both regimes: sigma_min below epsilon and above it


@pytest.mark.skipif(not loops.COMPILED, reason='numba')
def test_compiled_qp_hands_what_it_cannot_solve_to_solve_velocity_qp():
    """Non-finite terms, bounds that admit no velocity, inputs of another type or layout and
    a zero secondary weight: the compiled QP answers None, so that solve_velocity_qp names the
    input (or DAQP solves it)."""
    kernels = loops.compiled()
    J, v = np.eye(2, 3), np.ones(2)
    lower, upper = -np.ones(3), np.ones(3)
    assert solve_velocity_qp_compiled(kernels, J, v, lower, upper) is not None
    bad_J = J.copy()
    bad_J[0, 1] = np.nan
    for args, options in (
        ((bad_J, v, lower, upper), {}),
        ((J, np.array([np.inf, 0.0]), lower, upper), {}),
        ((J, v, np.array([-1.0, 2.0, -1.0]), upper), {}),  # lower > upper
        ((J, v, np.full(3, np.inf), np.full(3, np.inf)), {}),
        ((J, v, lower, upper), {'nullspace_weight': 0.0}),
        ((np.asfortranarray(np.eye(3))[:2], v, lower, upper), {}),
        ((J.astype(np.float32), v, lower, upper), {}),
        ((J, v, lower[:2], upper[:2]), {}),
        ((J, v, lower, upper), {'weight': np.eye(2)}),
    ):
        assert solve_velocity_qp_compiled(kernels, *args, **options) is None, (args, options)


@pytest.mark.parametrize('solve', QP_SOLVES)
@pytest.mark.parametrize('saturating', [1.0, 100.0, 1e4])
def test_a_weak_joint_leaves_its_bound_whatever_the_other_terms(solve, saturating):
    """Joint 1 barely moves the task (column eps) and is weighed by mu = 1e-6 alone otherwise,
    so its multiplier at its lower bound is small; joint 2 saturates on a task row of any
    size. With joint 0 held at its upper bound the minimiser over joint 1 is, in closed form,
    x1 = eps (v0 - 1) / (eps^2 + mu): chosen 2e-4 inside its band. (A release test on one
    scale for all joints held joint 1 at its bound once the other row was large.)"""
    eps, mu, x1 = 1e-3, 1e-6, 0.5002
    J = np.array([[1.0, eps, 0.0], [0.0, 0.0, 1.0]])
    v = np.array([1.0 + x1 * (eps * eps + mu) / eps, saturating])
    lower, upper = np.array([-1.0, 0.5, -1.0]), np.array([1.0, 0.6, 1.0])
    # x0 unconstrained, given x1: (v0 - eps x1) / (1 + mu) > 1, so it rests at its bound
    assert (v[0] - eps * x1) / (1.0 + mu) > 1.0
    result = solve(J, v, lower, upper, nullspace_weight=mu)
    assert result.status == OPTIMAL
    expected_x2 = min(1.0, saturating / (1.0 + mu))
    np.testing.assert_allclose(result.q_dot, [1.0, x1, expected_x2], rtol=0, atol=1e-9)
    assert result.active.tolist() == [True, False, saturating / (1.0 + mu) > 1.0]


@pytest.mark.skipif(not loops.COMPILED, reason='numba')
def test_compiled_qp_edge_cases_are_solve_velocity_qps():
    """No task row under adaptive damping (sigma_min of an empty J is 0: lambda_max), a pinned
    joint whose bound carries no force (not reported binding, as DAQP does not), a
    non-symmetric weight (its symmetric part, as the objective sees it) and a negative
    damping (refused: solve_velocity_qp names it)."""
    z = np.array([0.5, -0.5, 0.2])
    options = dict(
        nullspace_weight=1e-3, nullspace_velocity=z, singularity_epsilon=0.04, lambda_max=0.1
    )
    empty = (np.zeros((0, 3)), np.zeros(0), -np.ones(3), np.ones(3))
    np.testing.assert_allclose(
        compiled_qp(*empty, **options).q_dot,
        solve_velocity_qp(*empty, **options).q_dot,
        rtol=1e-12,
    )
    J, v = np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([0.1, 0.0])
    pinned = (J, v, np.array([-1.0, 0.0]), np.array([1.0, 0.0]))
    a, b = compiled_qp(*pinned), solve_velocity_qp(*pinned)
    assert a.active.tolist() == b.active.tolist() == [False, False]
    np.testing.assert_allclose(a.q_dot, b.q_dot, rtol=0, atol=1e-12)
    W = np.array([[2.0, 0.4], [0.0, 1.0]])  # its symmetric part [[2, 0.2], [0.2, 1]] is SPD
    bounded = (np.array([[1.0, 1.0]]), np.array([1.0]), -np.ones(2), np.ones(2))
    np.testing.assert_allclose(
        compiled_qp(*bounded, weight=W, damping=1.0).q_dot,
        solve_velocity_qp(*bounded, weight=0.5 * (W + W.T), damping=1.0).q_dot,
        rtol=1e-12,
    )
    kernels = loops.compiled()
    assert solve_velocity_qp_compiled(kernels, *pinned, damping=-1.0) is None
    with pytest.raises(ValueError, match='damping'):
        solve_velocity_qp(*pinned, damping=-1.0)


@pytest.mark.skipif(not loops.COMPILED, reason='numba')
@pytest.mark.parametrize('smoothing', ['acceleration', 'ruckig'])
def test_compiled_qp_in_the_box_is_the_box_then_the_qp(smoothing):
    """The period of solver: qp in one compiled call (kernels.loops.qp_period) against the
    limiter's box (CommandLimiter.bounds) and then the compiled QP in it: the same bits, the
    same bound states and iterations, and the count of active bounds those states give; along
    a Panda motion that reaches its position limits, from a moving previous command."""
    from manipulator_kinematics.control.qp_velocity import solve_velocity_qp_in_box_compiled
    from manipulator_kinematics.servo.joint_limits import limits_from
    from manipulator_kinematics.servo.limiter import CommandLimiter

    chain = robots.load('panda')
    kin = ChainKernels(chain)
    kernels = loops.compiled()
    values = joint_limit_values(chain, 5.0, 100.0)
    limiter = CommandLimiter(limits_from(chain, values), 0.01, smoothing, compiled=True)
    rng = np.random.default_rng(3)
    lo, hi = chain.lower_limits, chain.upper_limits
    active_seen = 0
    for k in range(300):
        q = lo + (hi - lo) * rng.random(chain.dof)
        if k % 2 == 0:  # a joint at its limit
            i = int(rng.integers(chain.dof))
            q[i] = hi[i] - 1e-4 if rng.random() < 0.5 else lo[i] + 1e-4
        J, v = kin.jacobian(q), rng.normal(0.0, 0.5, 6)
        if k % 6 == 3:  # from rest, a slow twist, no joint at a limit: no bound binds
            limiter.reset()
            v *= 1e-4
        options = dict(singularity_epsilon=0.04, lambda_max=0.1, nullspace_weight=1e-6)
        lower, upper = limiter.bounds(q)
        expected = solve_velocity_qp_compiled(kernels, J, v, lower, upper, **options)
        fused = solve_velocity_qp_in_box_compiled(
            kernels, J, v, limiter.compiled_box(q), **options
        )
        assert expected is not None and fused is not None
        q_dot, state, iterations, active = fused
        assert np.array_equal(q_dot, expected.q_dot)
        assert np.array_equal(state != loops.QP_FREE, expected.active)
        assert iterations == expected.iterations
        assert active == int(expected.active.sum())
        active_seen += active > 0
        limiter.step(q_dot, q)  # the next box from a moving command
    assert 20 < active_seen < 280, active_seen  # bounds active in some periods, not all
