"""The control period's fast paths against their references on random inputs: the controller's
default configuration (ResolvedRateController.step) against reference_step (raw_velocity and
numpy.linalg.svd), the fused CommandLimiter.step against reference_step (limits.py's boxes
composed stage by stage), and svd_thin / singular_values against numpy.linalg.svd; each fast
path in Python and compiled by numba (compiled_kernels: the generated Jacobian kernel,
kernels.loops). The fast paths do the same floating-point operations in the same order, so the
results are compared exactly (to 0, inside the 1e-12 allowed), except the controller's steps
under the Weyl certificate (the normal equations instead of the SVD: LU in Python, Cholesky
compiled), held to 1e-10 relative along joint sweeps."""

import math

import numpy as np
import pytest
from ros_harness import urdf_path

import manipulator_kinematics as mk
from manipulator_kinematics.control.resolved_rate import (
    ControllerConfig,
    ResolvedRateController,
    Singularity,
)
from manipulator_kinematics.kernels import ChainKernels
from manipulator_kinematics.kinematics.solvers import (
    SolverConfig,
    damped_normal_solve,
    singular_values,
    svd_thin,
)
from manipulator_kinematics.servo.joint_limits import JointLimits
from manipulator_kinematics.servo.limiter import CommandLimiter
from manipulator_testing.motions import joint_sweep

DT = 0.01


@pytest.mark.parametrize('shape', [(6, 6), (6, 7), (3, 7), (6, 3), (1, 1)])
def test_svd_helpers_are_numpys_svd(shape):
    rng = np.random.default_rng(sum(shape))
    for k in range(200):
        A = rng.normal(size=shape) * 10.0 ** rng.uniform(-8, 3)
        if k % 4 == 0 and min(shape) > 1:  # rank-deficient
            A[-1] = A[0] * 0.5
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
        U2, s2, Vt2 = svd_thin(A)
        assert np.array_equal(U, U2) and np.array_equal(s, s2) and np.array_equal(Vt, Vt2)
        assert np.array_equal(np.linalg.svd(A, compute_uv=False), singular_values(A))


@pytest.mark.parametrize('shape', [(6, 6), (6, 7), (6, 3), (3, 7)])
def test_damped_normal_solve_is_the_svd_solve(shape):
    """J^T (J J^T + lambda^2 I)^-1 v (or (J^T J + lambda^2 I)^-1 J^T v) against numpy's SVD
    sum sigma_i / (sigma_i^2 + lambda^2) v_i u_i^T v, and against numpy.linalg.pinv at
    lambda = 0, on well-conditioned random J."""
    rng = np.random.default_rng(sum(shape) + 1)
    m, n = shape
    for k in range(200):
        J = rng.normal(size=shape)
        v = rng.normal(size=m)
        lam2 = float(rng.choice([0.0, 1e-4, 0.0025, 0.3]))
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        expected = Vt.T @ (s / (s * s + lam2) * (U.T @ v))
        damping = lam2 if k % 2 else lam2 * np.eye(min(m, n))
        _assert_close(damped_normal_solve(J, v, damping), expected, k, rtol=1e-11)
        if lam2 == 0.0:
            _assert_close(damped_normal_solve(J, v), np.linalg.pinv(J) @ v, k, rtol=1e-11)


@pytest.mark.parametrize('robot', ['ur5e', 'panda', 'iiwa14', 'planar3'])
def test_compiled_jacobian_is_the_generated_kernels_bits(robot):
    """The numba-compiled jacobian_into runs the generated kernel's expressions: its J is the
    Python kernel's to the bit (random configurations and control points), and it reports a
    non-finite J as the Python path's sum test does."""
    chain = mk.chain_from_urdf(urdf_path(robot))
    kernels = ChainKernels(chain)
    jacobian_into = kernels.compiled_jacobian()
    assert jacobian_into is not None
    rng = np.random.default_rng(len(robot))
    out = np.empty(6 * chain.dof)
    for _ in range(300):
        q = rng.uniform(-4.0, 4.0, chain.dof)
        tcp = rng.normal(0.0, 0.2, 3)
        assert jacobian_into(q, tcp, out)
        expected = kernels.evaluate(q.tolist(), tcp.tolist())[0]
        assert out.tolist() == list(expected)
    q[0] = math.nan
    assert not jacobian_into(q, tcp, out)
    q[0] = 1e308
    assert jacobian_into(q, tcp, out) == math.isfinite(sum(kernels.evaluate(q.tolist())[0]))


def test_svd_helpers_take_numpys_path_for_empty_matrices():
    A = np.zeros((0, 4))
    assert singular_values(A).shape == np.linalg.svd(A, compute_uv=False).shape
    assert [x.shape for x in svd_thin(A)] == [
        x.shape for x in np.linalg.svd(A, full_matrices=False)
    ]


def _near_singular(chain, rng, n):
    """Random configurations and ones with a joint near the UR5e / Panda wrist and elbow
    singularities (q = 0 or pi on the joint that aligns the axes)."""
    lo = np.where(np.isfinite(chain.lower_limits), chain.lower_limits, -np.pi)
    hi = np.where(np.isfinite(chain.upper_limits), chain.upper_limits, np.pi)
    qs = lo + (hi - lo) * rng.random((n, chain.dof))
    for q in qs[::2]:
        j = int(rng.integers(chain.dof))
        q[j] = np.clip(rng.choice([0.0, np.pi, -np.pi]) + rng.normal(0, 1e-3), lo[j], hi[j])
    return qs


def _assert_compiled(controller, compiled):
    """The compiled kernel and loops are in use exactly when asked for (numba is pinned in
    requirements.txt: a missing numba fails here rather than testing the Python path twice)."""
    assert (controller._jacobian_into is not None) == compiled
    assert (controller._loops is not None) == (compiled and controller._certifiable)


@pytest.mark.parametrize('robot', ['ur5e', 'panda'])
@pytest.mark.parametrize('solver', ['pinv', 'dls', 'adaptive_dls'])
@pytest.mark.parametrize('compiled', [False, True])
def test_controller_fast_step_is_the_reference_step(robot, solver, compiled):
    chain = mk.chain_from_urdf(urdf_path(robot))
    rng = np.random.default_rng(len(robot) + len(solver))
    config = ControllerConfig(
        solver=SolverConfig(solver=solver),
        singularity_slowdown_threshold=float(rng.uniform(5, 30)),
        singularity_stop_threshold=float(rng.uniform(40, 120)),
        tcp_offset=(0.0, 0.0, 0.1),
        compiled_kernels=compiled,
    )
    fast, reference = ResolvedRateController(chain, config), ResolvedRateController(chain, config)
    assert fast._fast
    _assert_compiled(fast, compiled)
    qs = _near_singular(chain, rng, 400)
    states = set()
    for k, q in enumerate(qs):
        twist = rng.normal(0.0, 10.0 ** rng.uniform(-3, 0), 6)
        if k % 50 == 7:
            twist[int(rng.integers(6))] = 1e200  # past NO_OVERFLOW_TWIST: the errstate path
        dt = float(rng.choice([1e-4, DT, 0.1]))
        certified = fast.certified_steps
        a, b = fast.step(q, twist, dt), reference.reference_step(q, twist, dt)
        if fast.certified_steps == certified:  # the SVD taken: the same operations
            assert np.array_equal(a.q_dot, b.q_dot), k
        else:  # the Weyl certificate (rare between independent configurations): rounding
            _assert_close(a.q_dot, b.q_dot, k)
        assert (a.singularity, a.condition_number, a.scale, a.valid) == (
            b.singularity,
            b.condition_number,
            b.scale,
            b.valid,
        )
        assert fast._halted == reference._halted
        states.add(a.singularity)
    assert len(states) == 3  # clear, decelerate and halt all reached


def _assert_close(a, b, k, rtol=1e-10):
    scale = max(float(np.linalg.norm(b)), 1e-300)
    assert float(np.linalg.norm(a - b)) <= rtol * scale, (k, a, b)


@pytest.mark.parametrize('robot', ['ur5e', 'panda', 'iiwa14', 'planar3'])
@pytest.mark.parametrize('solver', ['pinv', 'dls', 'adaptive_dls'])
@pytest.mark.parametrize('compiled', [False, True])
def test_controller_certified_step_is_the_reference_step_along_a_sweep(robot, solver, compiled):
    """Along consecutive sweep states the Weyl certificate skips most SVDs; the command is the
    reference's up to rounding (the normal equations instead of the SVD), the singularity stage
    and the condition number (computed when read) exactly the reference's. The sweep crosses
    singularity slowdowns, so the SVD path and the certificate alternate."""
    chain = mk.chain_from_urdf(urdf_path(robot))
    rng = np.random.default_rng([len(robot), len(solver)])
    config = ControllerConfig(
        solver=SolverConfig(solver=solver, singularity_epsilon=0.05),
        singularity_slowdown_threshold=30.0,
        singularity_stop_threshold=80.0,
        tcp_offset=(0.0, 0.0, 0.1),
        compiled_kernels=compiled,
    )
    fast, reference = ResolvedRateController(chain, config), ResolvedRateController(chain, config)
    _assert_compiled(fast, compiled)
    n = 4000
    states = set()
    well_conditioned = 0  # periods far from the slowdown (cond below half its threshold)
    for k, q in enumerate(joint_sweep(chain, n, rng)):
        twist = rng.normal(0.0, 0.1, 6)
        a, b = fast.step(q, twist, 1e-3), reference.reference_step(q, twist, 1e-3)
        _assert_close(a.q_dot, b.q_dot, k)
        assert (a.singularity, a.scale, a.valid) == (b.singularity, b.scale, b.valid), k
        assert a.condition_number == b.condition_number, k
        assert fast._halted == reference._halted
        states.add(a.singularity)
        well_conditioned += b.condition_number < 0.5 * config.singularity_slowdown_threshold
    # the certificate holds in most well-conditioned periods (a sweep moves J little from one
    # period to the next)
    assert well_conditioned > 0.1 * n
    assert fast.certified_steps > 0.6 * well_conditioned, (fast.certified_steps, well_conditioned)
    assert states == {Singularity.CLEAR, Singularity.DECELERATE, Singularity.HALT}


def _wrist_sweep(config, start, stop, seed):
    """The UR5e's q5 from ``start`` to ``stop`` over 3000 periods of 1 ms toward its wrist
    singularity (q5 = 0), a random twist each period, through a fast and a reference
    controller of ``config``; yields (k, fast, q, whether the period was certified, fast
    step, reference step), the two commands already held equal."""
    chain = mk.chain_from_urdf(urdf_path('ur5e'))
    fast, reference = ResolvedRateController(chain, config), ResolvedRateController(chain, config)
    rng = np.random.default_rng(seed)
    q0 = np.array([0.3, -1.2, 1.5, -0.8, 0.6, 0.4])
    for k, q5 in enumerate(np.linspace(start, stop, 3000)):
        q = q0.copy()
        q[4] = q5
        twist = rng.normal(0.0, 0.05, 6)
        certified = fast.certified_steps
        a, b = fast.step(q, twist, 1e-3), reference.reference_step(q, twist, 1e-3)
        _assert_close(a.q_dot, b.q_dot, k)
        yield k, fast, q, fast.certified_steps > certified, a, b


def test_controller_certificate_never_skips_a_decision_near_a_threshold():
    """Sweep states approaching the UR5e's wrist singularity (q5 -> 0) slowly: the condition
    number crosses the slowdown threshold while the certificate is in use; every period's
    singularity state and scale are the reference's, and the certificate stops before the
    threshold (no certified step has cond above the certified cap)."""
    config = ControllerConfig(solver=SolverConfig(solver='adaptive_dls'))
    seen, states = [], set()
    for k, _, _, certified, a, b in _wrist_sweep(config, 0.6, 1e-4, seed=5):
        assert (a.singularity, a.scale) == (b.singularity, b.scale), k
        states.add(b.singularity)
        if certified:
            assert b.condition_number < config.singularity_slowdown_threshold, k
            seen.append(b.condition_number)
    assert seen and max(seen) > 0.5 * config.singularity_slowdown_threshold
    assert states == {Singularity.CLEAR, Singularity.DECELERATE, Singularity.HALT}


@pytest.mark.parametrize('solver', ['adaptive_dls', 'pinv'])
def test_controller_certificate_stops_before_the_solver_regime_changes(solver):
    """With singularity thresholds out of the way (slowdown 1000, stop 2000: the certificate's
    own cap, cond 100, governs) and a large adaptive_dls epsilon / pinv cutoff, sigma_min
    crosses the solver's floor while the certificate is in use: no certified step has
    sigma_min (numpy.linalg.svd) below it, the damping / truncation the reference applies below
    it is followed exactly, and the command is the reference's throughout."""
    floor = 0.2
    config = ControllerConfig(
        solver=SolverConfig(solver=solver, singularity_epsilon=floor, pinv_cutoff=floor),
        singularity_slowdown_threshold=1000.0,
        singularity_stop_threshold=2000.0,
    )
    certified_sigma, below = [], 0
    for k, fast, q, certified, _, _ in _wrist_sweep(config, 1.2, 1e-3, seed=11):
        sigma = np.linalg.svd(fast.jacobian(q), compute_uv=False)
        below += sigma[-1] < floor
        if certified:
            assert sigma[-1] > floor, k
            assert sigma[0] / sigma[-1] < 100.0, k
            certified_sigma.append(sigma[-1])
    assert below > 100  # the sweep goes below the floor
    assert len(certified_sigma) > 500 and min(certified_sigma) < 1.5 * floor


@pytest.mark.parametrize('compiled', [False, True])
def test_controller_fast_step_takes_the_reference_path_for_a_non_finite_configuration(compiled):
    chain = mk.chain_from_urdf(urdf_path('ur5e'))
    ctl = ResolvedRateController(chain, ControllerConfig(compiled_kernels=compiled))
    q = np.full(chain.dof, np.nan)
    with pytest.raises(np.linalg.LinAlgError):
        ctl.reference_step(q, np.ones(6), DT)
    with pytest.raises(np.linalg.LinAlgError):
        ctl.step(q, np.ones(6), DT)
    # a q of the wrong length: the reference path's error, never a read past the array
    with pytest.raises(TypeError):
        ctl.step(np.zeros(chain.dof + 1), np.ones(6), DT)


N = 4
LIMITS = JointLimits(
    ('a', 'b', 'c', 'd'),
    np.array([-1.0, -2.0, -0.5, -math.inf]),
    np.array([1.0, 2.0, 0.5, math.inf]),
    np.array([1.0, 2.0, 0.5, 3.0]),
    np.array([5.0, 10.0, 2.0, 20.0]),
    np.array([100.0, 200.0, 50.0, 400.0]),
)


def _wanted(rng, k):
    choice = k % 11
    if choice == 0:
        return None
    if choice == 1:
        return np.array([math.nan, 0.0, 0.0, 0.0])
    if choice == 2:
        return [0.0] * N  # a list, not an array
    return rng.normal(0.0, float(rng.choice([0.1, 1.0, 5.0])), N)


def _positions(rng, k, q):
    choice = k % 13
    if choice == 0:
        return None
    if choice == 1:
        return np.array([math.nan, 0.0, 0.0, 0.0])
    if choice == 2:  # at, inside the margin of, or past a limit
        q = q.copy()
        j = int(rng.integers(3))
        edge = LIMITS.max_position[j] if rng.random() < 0.5 else LIMITS.min_position[j]
        q[j] = edge + rng.normal(0.0, 0.01)
        return q
    return q


@pytest.mark.parametrize('smoothing', ['none', 'acceleration', 'ruckig'])
@pytest.mark.parametrize('margin', [0.0, 0.02])
@pytest.mark.parametrize('halt_all', [False, True])
@pytest.mark.parametrize('compiled', [False, True])
def test_limiter_fused_step_is_the_reference_step(smoothing, margin, halt_all, compiled):
    """The fused Python step and, without Ruckig, its compiled twin (kernels.loops.limit_ramp)
    against the reference: the same bits."""
    rng = np.random.default_rng([len(smoothing), int(margin * 100), int(halt_all)])
    fast = CommandLimiter(LIMITS, DT, smoothing, margin, halt_all, compiled=compiled)
    reference = CommandLimiter(LIMITS, DT, smoothing, margin, halt_all)
    assert (fast._loop is not None) == (compiled and smoothing != 'ruckig')
    q = np.zeros(N)
    for k in range(3000):
        w = _wanted(rng, k)
        for _ in range(int(rng.integers(1, 6))):
            qm = _positions(rng, k, q)
            a, b = fast.step(w, qm), reference.reference_step(w, qm)
            assert np.array_equal(a.q_dot, b.q_dot), k
            assert (a.acceleration_limited, a.position_limited, a.velocity_scale) == (
                b.acceleration_limited,
                b.position_limited,
                b.velocity_scale,
            )
            # the joints follow the command, with a slip now and then
            q = np.clip(q + a.q_dot * DT * rng.uniform(0.9, 1.1), -2.5, 2.5)
