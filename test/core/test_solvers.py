"""Solvers against their closed forms; null-space motion leaves the task untouched; the
resolved-rate safety stages."""

import numpy as np
import pytest

import manipulator_kinematics as mk
from manipulator_kinematics import robots
from manipulator_kinematics.control import resolved_rate as rr
from manipulator_kinematics.dynamics.gravity import mass_matrix
from manipulator_kinematics.kinematics.solvers import SolverConfig, adaptive_damping_squared, solve


@pytest.fixture(scope='module')
def panda():
    return robots.load('panda')


Q0 = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.5, 0.3])


def test_pinv_and_dls_closed_forms(panda):
    J = mk.jacobian_base(panda, Q0)
    v = np.array([0.1, -0.05, 0.02, 0.1, 0.0, -0.2])
    sol = solve(J, v, SolverConfig('pinv'))
    np.testing.assert_allclose(sol.q_dot, J.T @ np.linalg.solve(J @ J.T, v), atol=1e-12)
    np.testing.assert_allclose(J @ sol.q_dot, v, atol=1e-12)
    lam = 0.07
    sol = solve(J, v, SolverConfig('dls', damping=lam))
    np.testing.assert_allclose(
        sol.q_dot, J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(6), v), atol=1e-12
    )


@pytest.mark.parametrize('weighting', ['joint', 'inertia'])
def test_weighted_pinv_closed_form_and_nullspace(panda, weighting):
    J = mk.jacobian_base(panda, Q0)
    W = np.diag([1, 2, 3, 4, 5, 6, 7.0]) if weighting == 'joint' else mass_matrix(panda, Q0)
    v = np.array([0.1, -0.05, 0.02, 0.1, 0.0, -0.2])
    Wi = np.linalg.inv(W)
    expected = Wi @ J.T @ np.linalg.solve(J @ Wi @ J.T, v)
    z = np.random.default_rng(0).normal(size=7)
    sol = solve(J, v, SolverConfig('pinv'), W)
    np.testing.assert_allclose(sol.q_dot, expected, atol=1e-10)
    with_null = solve(J, v, SolverConfig('pinv'), W, z)
    np.testing.assert_allclose(J @ with_null.q_dot, v, atol=1e-10)  # task untouched
    assert not np.allclose(with_null.q_dot, sol.q_dot)  # but the joints move
    # the weighted solution is the W-smallest among all solutions
    assert sol.q_dot @ W @ sol.q_dot <= with_null.q_dot @ W @ with_null.q_dot + 1e-12


def test_adaptive_damping_is_continuous_in_sigma_min():
    eps, lmax = 0.04, 0.1
    assert adaptive_damping_squared(eps, eps, lmax) == 0.0
    assert adaptive_damping_squared(eps * (1 - 1e-9), eps, lmax) == pytest.approx(0.0, abs=1e-10)
    assert adaptive_damping_squared(0.0, eps, lmax) == pytest.approx(lmax**2)
    xs = np.linspace(0, 2 * eps, 2001)
    ys = np.array([adaptive_damping_squared(x, eps, lmax) for x in xs])
    assert np.max(np.abs(np.diff(ys))) < 1e-4


def test_adaptive_dls_output_continuous_through_singularity():
    chain = robots.load('planar3')
    v = np.array([0.1, 0.05, 0, 0, 0, 0.0])
    mask = np.array([1, 1, 0, 0, 0, 1], dtype=bool)

    def largest_jump(steps):
        prev, jump = None, 0.0
        for t2 in np.linspace(0.3, -0.3, steps):  # through the stretched-out singularity
            J = mk.jacobian_base(chain, [0.2, t2, 0.1])[mask]
            qd = solve(J, v[mask], SolverConfig('adaptive_dls')).q_dot
            assert np.all(np.isfinite(qd))
            if prev is not None:
                jump = max(jump, float(np.max(np.abs(qd - prev))))
            prev = qd
        return jump

    # continuity: ten times finer sampling gives (about) ten times smaller jumps, no step
    coarse, fine = largest_jump(601), largest_jump(6001)
    assert fine < coarse / 5


def test_the_controller_alone_never_clips_a_velocity(panda):
    """The limits have one owner, the command limiter: the controller returns the solver's
    q_dot (times its singularity scale) even far beyond the velocity limits and into a position
    limit."""
    ctl = rr.ResolvedRateController(
        panda,
        rr.ControllerConfig(singularity_slowdown_threshold=1e6, singularity_stop_threshold=1e7),
    )
    q = Q0.copy()
    q[3] = panda.upper_limits[3] + 0.5  # joint 4 past its upper limit
    # a twist that drives joint 4 further up at 50 rad/s (its limit is 2.175 rad/s)
    twist = mk.jacobian_base(panda, q) @ (50.0 * np.eye(7)[3])
    raw, _ = ctl.raw_velocity(q, twist)
    out = ctl.step(q, twist, 0.01)
    assert raw[3] > panda.velocity_limits[3]
    assert out.singularity == rr.Singularity.CLEAR and out.scale == 1.0
    np.testing.assert_array_equal(out.q_dot, raw)
    assert np.max(np.abs(out.q_dot) / panda.velocity_limits) > 10.0


def _masked_condition(chain, q, mask):
    s = np.linalg.svd(mk.jacobian_base(chain, q)[np.asarray(mask, dtype=bool)], compute_uv=False)
    return s[0] / s[-1]


def test_singularity_slowdown_stop_and_hysteresis():
    """The guarantee: driven into a singularity, the controller decelerates linearly to zero at
    stop_threshold, so its own motion never takes the arm past it (it approaches it
    asymptotically, HALT is not reached by its own steps); an arm found at or past it (a step
    that overshoots) is halted, stays halted, and is released by a command back."""
    chain = robots.load('planar3')
    mask = (1, 1, 0, 0, 0, 0)
    cfg = rr.ControllerConfig(
        task_mask=mask,
        singularity_slowdown_threshold=10,
        singularity_stop_threshold=40,
        singularity_hysteresis=0.2,
    )
    ctl = rr.ResolvedRateController(chain, cfg)
    out_dir = np.array([1.0, 0, 0, 0, 0, 0]) * 0.05  # pull the tip outwards, along the arm
    q = np.array([0.0, 0.8, 0.6])
    outs = []
    for _ in range(1500):
        out = ctl.step(q, out_dir, 0.01)
        outs.append(out)
        q = q + out.q_dot * 0.01
    statuses = [o.singularity for o in outs]
    assert rr.Singularity.DECELERATE in statuses and rr.Singularity.HALT not in statuses
    assert max(o.condition_number for o in outs) < cfg.singularity_stop_threshold
    assert _masked_condition(chain, q, mask) < cfg.singularity_stop_threshold  # independent SVD
    first = statuses.index(rr.Singularity.DECELERATE)
    speed_in = np.linalg.norm(outs[first].q_dot)
    assert outs[-1].condition_number > 39.9  # it got to the threshold ...
    assert np.linalg.norm(outs[-1].q_dot) < 1e-3 * speed_in  # ... and all but stopped there
    # a step that overshoots: along the raw (unscaled) command until past stop_threshold
    raw = ctl.raw_velocity(q, out_dir)[0]
    q_over = q
    for k in range(1, 60):
        q_over = q + raw * 0.01 * k
        if _masked_condition(chain, q_over, mask) >= cfg.singularity_stop_threshold:
            break
    assert _masked_condition(chain, q_over, mask) >= cfg.singularity_stop_threshold
    halted = ctl.step(q_over, out_dir, 0.01)
    assert halted.singularity == rr.Singularity.HALT and not np.any(halted.q_dot)
    # halted: the same command keeps it halted (no jitter) ...
    for _ in range(20):
        assert ctl.step(q_over, out_dir, 0.01).singularity == rr.Singularity.HALT
    # ... and a command back towards the workspace lowers the condition number: released
    back = ctl.step(q_over, -out_dir, 0.01)
    assert back.singularity != rr.Singularity.HALT and np.linalg.norm(back.q_dot) > 0


@pytest.mark.parametrize('compiled', [False, True])
@pytest.mark.parametrize('speed', [0.1, 1.0, 10.0, 1e3, 1e5])
def test_a_fast_command_toward_a_singularity_stays_halted(compiled, speed):
    """The UR5e at cond(J) = 201 (above the stop threshold, 100) near its wrist singularity,
    commanded straight at it: halted at every speed. The look-ahead's probe moves no joint by
    more than MAX_PROBE_DISPLACEMENT, so a fast command cannot put the probe past the
    singularity, where cond(J) is lower again, and read as moving away (it did from 10 rad/s
    on, in the fast step and in reference_step alike); the same command away is released."""
    chain = robots.load('ur5e')
    cfg = rr.ControllerConfig(
        solver=SolverConfig(solver='adaptive_dls'), compiled_kernels=compiled
    )
    q = np.array([0.3, -1.2, 1.4, -0.6, 0.02, 0.1])
    toward = rr.ResolvedRateController(chain, cfg).jacobian(q) @ -np.eye(6)[4]
    toward *= speed / np.abs(toward).max()
    for step in ('step', 'reference_step'):
        ctl = rr.ResolvedRateController(chain, cfg)
        go = getattr(ctl, step)
        assert go(q, toward, 0.01).singularity == rr.Singularity.HALT, step
        assert go(q, toward, 0.01).singularity == rr.Singularity.HALT, step
        away = go(q, -toward, 0.01)
        assert away.singularity == rr.Singularity.CLEAR and away.scale == 1.0, step


def test_absurd_but_finite_twist_gives_zero_not_an_exception(panda):
    ctl = rr.ResolvedRateController(panda)
    out = ctl.step(Q0, np.array([1e308, 0, 0, 0, 0, -1e308]), 0.01)
    assert not out.valid and not np.any(out.q_dot)
    q = Q0.copy()
    q[0] = 1e308  # finite, absurd joint position
    out = ctl.step(q, np.array([0.01, 0, 0, 0, 0, 0]), 0.01)
    assert np.all(np.isfinite(out.q_dot)) and np.all(np.abs(out.q_dot) <= panda.velocity_limits)


def test_weighted_adaptive_damping_is_decided_on_the_task_jacobian():
    """UR5e with the wrist singular (theta5 = 0.01) and weighting inertia: J L^-T's sigma_min is
    above epsilon (its joints are rescaled by M), J's is far below. The damping is decided on J,
    as the slowdown is: same lambda^2 as unweighted, and a twist along the singular direction
    does not make the joints run away (26.8 rad/s when decided on J L^-T at this pose)."""
    chain = robots.load('ur5e')
    q = np.array([1.905, -2.294, -0.251, -1.625, 0.01, -0.338])
    J = mk.jacobian_base(chain, q)
    M = mass_matrix(chain, q)
    config = SolverConfig('adaptive_dls')
    U, s_J, _ = np.linalg.svd(J)
    L_inv_T = np.linalg.inv(np.linalg.cholesky(M)).T
    s_weighted = np.linalg.svd(J @ L_inv_T, compute_uv=False)
    assert (
        s_J[-1] < 0.1 * config.singularity_epsilon and s_weighted[-1] > config.singularity_epsilon
    )
    v = 0.1 * U[:, -1]
    weighted = solve(J, v, config, M)
    unweighted = solve(J, v, config)
    assert unweighted.damping_squared == pytest.approx(
        adaptive_damping_squared(s_J[-1], config.singularity_epsilon, config.lambda_max), rel=1e-12
    )
    assert weighted.damping_squared > 0.0  # damped although J L^-T's sigma_min > epsilon
    # the closed form of the damped weighted least squares: min |J q_dot - v|^2 + lam^2 |q_dot|_M^2
    lam2 = weighted.damping_squared
    np.testing.assert_allclose(
        weighted.q_dot, np.linalg.solve(J.T @ J + lam2 * M, J.T @ v), atol=1e-9
    )
    undamped = L_inv_T @ np.linalg.pinv(J @ L_inv_T) @ v  # what lambda^2 = 0 gives here
    assert np.linalg.norm(undamped) > 20.0
    assert np.linalg.norm(weighted.q_dot) < np.linalg.norm(undamped) / 5


def _worst_speed(J, config, weight, directions, speed=0.1):
    return max(np.linalg.norm(solve(J, speed * d, config, weight).q_dot) for d in directions)


@pytest.mark.parametrize('theta5', [0.05, 0.01, 0.0])
def test_weighted_adaptive_damping_acts_on_the_unweighted_scale(theta5):
    """UR5e near / at the wrist singularity, 0.1 m/s twists in 200 directions: under the inertia
    weighting the worst |q_dot| stays within 2x the unweighted one (it was 3.2-3.9 rad/s against
    0.34-0.44, ~10x, when lambda_max acted on J M^-1/2's scale)."""
    chain = robots.load('ur5e')
    q = np.array([1.905, -2.294, -0.251, -1.625, theta5, -0.338])
    J = mk.jacobian_base(chain, q)
    M = mass_matrix(chain, q)
    config = SolverConfig('adaptive_dls')
    rng = np.random.default_rng(5)
    directions = rng.normal(size=(200, 6))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    unweighted = _worst_speed(J, config, None, directions)
    weighted = _worst_speed(J, config, M, directions)
    assert unweighted < 0.5
    assert weighted < 2.0 * unweighted
    # the weighted solution is still the damped weighted least squares (closed form, any lambda)
    v = 0.1 * directions[0]
    sol = solve(J, v, config, M)
    np.testing.assert_allclose(
        sol.q_dot, np.linalg.solve(J.T @ J + sol.damping_squared * M, J.T @ v), atol=1e-9
    )


@pytest.mark.parametrize(
    'robot, q', [('ur5e', [1.905, -2.294, -0.251, -1.625, 0.8, -0.338]), ('panda', list(Q0))]
)
def test_weighted_adaptive_dls_away_from_singularities_is_the_weighted_pinv(robot, q):
    """sigma_min(J) >= epsilon: no damping, the exact W^-1 J^T (J W^-1 J^T)^-1 v (closed form)."""
    chain = robots.load(robot)
    J = mk.jacobian_base(chain, q)
    M = mass_matrix(chain, q)
    config = SolverConfig('adaptive_dls')
    assert np.linalg.svd(J, compute_uv=False)[-1] > config.singularity_epsilon
    v = np.array([0.05, -0.02, 0.03, 0.1, -0.2, 0.05])
    sol = solve(J, v, config, M)
    M_inv = np.linalg.inv(M)
    expected = M_inv @ J.T @ np.linalg.solve(J @ M_inv @ J.T, v)
    assert sol.damping_squared == 0.0
    np.testing.assert_allclose(sol.q_dot, expected, atol=1e-10)
