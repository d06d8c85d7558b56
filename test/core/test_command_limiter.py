"""The command limiter on random input sequences (hypothesis): every consecutive pair of
commands within the acceleration (and jerk) bound, the velocity limits kept, no position limit
crossed by a joint that follows its command, every stop ending at exactly zero."""

import math

from hypothesis import example, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from ros_harness import joint_limit_values, urdf_path

import manipulator_kinematics as mk
from manipulator_kinematics.control import resolved_rate as rr
from manipulator_kinematics.kernels.loops import jerk_stop_speed, stop_speed
from manipulator_kinematics.servo.joint_limits import JointLimits, limits_from, settings_for
from manipulator_kinematics.servo.limiter import CommandLimiter
from manipulator_kinematics.servo.limits import stopping_speed

DT = 0.01
N = 4
LIMITS = JointLimits(
    ('a', 'b', 'c', 'd'),
    np.array([-1.0, -2.0, -0.5, -3.0]),
    np.array([1.0, 2.0, 0.5, 3.0]),
    np.array([1.0, 2.0, 0.5, 3.0]),
    np.array([5.0, 10.0, 2.0, 20.0]),
    np.array([100.0, 200.0, 50.0, 400.0]),
)
TOL = 1e-9

wanted = st.one_of(
    st.none(),
    st.lists(st.floats(-5, 5), min_size=N, max_size=N).map(np.array),
    st.just(np.array([math.nan, 0.0, 0.0, 0.0])),
)
sequence = st.lists(st.tuples(wanted, st.integers(1, 40)), min_size=1, max_size=12)


def run(limiter, seq, q0, follow=True):
    """Drive the limiter with (wanted, periods) pairs, the joints following each command."""
    q = np.array(q0, dtype=float)
    out, qs = [np.zeros(N)], [q.copy()]
    for w, periods in seq:
        for _ in range(periods):
            cmd = limiter.step(w, q).q_dot
            assert cmd.shape == (N,) and np.all(np.isfinite(cmd))
            out.append(cmd)
            if follow:
                q = q + cmd * DT
            qs.append(q.copy())
    return np.array(out), np.array(qs)


def assert_bounds(v, limits, jerk=False):
    accel = np.abs(np.diff(v, axis=0)) / DT
    assert np.all(accel <= limits.max_acceleration * (1 + TOL) + TOL), accel.max(axis=0)
    assert np.all(np.abs(v) <= limits.max_velocity * (1 + TOL))
    if jerk:
        j = np.abs(np.diff(v, 2, axis=0)) / DT**2
        assert np.all(j <= limits.max_jerk * (1 + 1e-6) + 1e-6), j.max(axis=0)


@settings(max_examples=150, deadline=None)
@given(seq=sequence, q0=st.lists(st.floats(-0.45, 0.45), min_size=N, max_size=N))
def test_acceleration_bound_on_every_pair_and_no_limit_crossed(seq, q0):
    limiter = CommandLimiter(LIMITS, DT, 'acceleration', position_margin=0.02)
    v, q = run(limiter, seq, q0)
    assert_bounds(v, LIMITS)
    margin = 0.02
    assert np.all(q <= LIMITS.max_position - margin + 1e-9)
    assert np.all(q >= LIMITS.min_position + margin - 1e-9)


@settings(max_examples=150, deadline=None)
@given(seq=sequence, q0=st.lists(st.floats(-0.45, 0.45), min_size=N, max_size=N))
def test_every_stop_reaches_exactly_zero_in_the_shortest_time(seq, q0):
    limiter = CommandLimiter(LIMITS, DT, 'acceleration')
    v, q = run(limiter, seq, q0)
    moving = v[-1]
    periods = math.ceil(np.max(np.abs(moving) / (LIMITS.max_acceleration * DT)) - 1e-9)
    # the stop itself away from the position limits (near one, the braking bound of the test
    # above wins over the direction; that case is the position-limit test's)
    stop = [limiter.step(None, np.zeros(N)).q_dot for _ in range(periods + 1)]
    assert not stop[-1].any()  # exactly zero
    if periods:
        assert not stop[periods - 1].any()  # after `periods` periods
    if periods >= 2:  # not earlier than the limits allow
        assert stop[periods - 2].any()
    # the direction of motion is kept on the way down
    for cmd in stop:
        if cmd.any():
            assert np.allclose(cmd / np.linalg.norm(cmd), moving / np.linalg.norm(moving))
    assert_bounds(np.vstack([v, stop]), LIMITS)


def test_start_from_rest_keeps_direction_and_tracks_once_ramped():
    limiter = CommandLimiter(LIMITS, DT, 'acceleration')
    w = np.array([0.5, -1.0, 0.2, 2.0])
    cmds = [limiter.step(w, np.zeros(N)).q_dot for _ in range(30)]
    for c in cmds:
        assert np.allclose(np.cross(c[:3], w[:3]), 0.0) and np.dot(c, w) > 0
    # the slowest joint to ramp (c: 0.2 at 2 rad/s^2) needs 10 periods; then the command is w
    assert np.array_equal(cmds[9], w) and not np.array_equal(cmds[8], w)
    assert np.array_equal(cmds[-1], w)


def test_reversal_passes_through_zero_within_the_bound():
    limiter = CommandLimiter(LIMITS, DT, 'acceleration')
    w = np.array([0.4, 0.0, 0.0, 0.0])
    v, _ = run(limiter, [(w, 20), (-w, 40)], np.zeros(N), follow=False)
    assert_bounds(v, LIMITS)
    assert np.array_equal(v[-1], -w)
    assert np.min(np.abs(v[:, 0])) == 0.0  # it went through exactly zero


def test_position_limit_with_large_period_never_crossed():
    """At 10 Hz with no margin the joint that follows its command stays inside the limit (the
    integrated target q + q_dot dt never passes it)."""
    for smoothing, margin in (('none', 0.0), ('acceleration', 0.0), ('none', 0.05)):
        limiter = CommandLimiter(LIMITS, 0.1, smoothing, position_margin=margin)
        q = np.array([0.9, 0.0, 0.0, 0.0])
        for _ in range(100):
            q = q + limiter.step(np.array([1.0, 0.0, 0.0, 0.0]), q).q_dot * 0.1
            assert q[0] <= 1.0 - margin + 1e-12
        assert q[0] == pytest.approx(1.0 - margin, abs=1e-3)


def test_stopping_speed_is_the_discrete_stop_bound():
    # the discrete stop from v at a*dt per period covers dt * sum_k (v - k a dt)
    a, dt = 4.0, 0.01
    for d in (1e-4, 0.003, 0.05, 0.7, 3.0):
        v = float(stopping_speed(d, a, dt))
        k = np.arange(0, math.ceil(v / (a * dt)) + 1)
        covered = dt * np.sum(np.maximum(v - k * a * dt, 0.0))
        assert covered <= d + 1e-12
        # and it is not far below the true largest speed (within one period's change)
        v2 = v + a * dt
        k = np.arange(0, math.ceil(v2 / (a * dt)) + 1)
        assert dt * np.sum(np.maximum(v2 - k * a * dt, 0.0)) > d


@settings(max_examples=60, deadline=None)
@given(seq=sequence)
def test_ruckig_acceleration_and_jerk_bounds_away_from_limits(seq):
    pytest.importorskip('ruckig')
    far = JointLimits(
        LIMITS.names,
        np.full(N, -1e6),
        np.full(N, 1e6),
        LIMITS.max_velocity,
        LIMITS.max_acceleration,
        LIMITS.max_jerk,
    )
    limiter = CommandLimiter(far, DT, 'ruckig')
    v, q = run(limiter, seq, np.zeros(N))
    assert_bounds(v, far, jerk=True)
    # a stop ends at exactly zero
    for _ in range(400):
        last = limiter.step(None, q[-1]).q_dot
    assert not last.any()


@settings(max_examples=100, deadline=None)
@given(seq=sequence, q0=st.lists(st.floats(-0.45, 0.45), min_size=N, max_size=N))
def test_ruckig_near_limits_keeps_acceleration_bound_and_limits(seq, q0):
    """Near a limit the position and acceleration bounds win over the jerk bound (several
    joints phase-synchronised can exceed it there: e.g. 103 against 50 rad/s^3)."""
    pytest.importorskip('ruckig')
    limiter = CommandLimiter(LIMITS, DT, 'ruckig', position_margin=0.02)
    v, q = run(limiter, seq, q0)
    assert_bounds(v, LIMITS)
    assert np.all(q <= LIMITS.max_position - 0.02 + 1e-9)
    assert np.all(q >= LIMITS.min_position + 0.02 - 1e-9)


def test_limits_from_ros2_control_parameters_override_the_urdf():
    chain = mk.chain_from_urdf(urdf_path('panda'))
    names = chain.variable_names
    declared = {s.name for s in settings_for(names)}
    assert f'joint_limits.{names[0]}.max_acceleration' in declared and len(declared) == 9 * 7
    values = {
        f'joint_limits.{names[1]}.has_velocity_limits': True,
        f'joint_limits.{names[1]}.max_velocity': 0.5,
        f'joint_limits.{names[2]}.has_position_limits': True,
        f'joint_limits.{names[2]}.min_position': -0.25,
        f'joint_limits.{names[2]}.max_position': 0.75,
        f'joint_limits.{names[0]}.has_acceleration_limits': True,
        f'joint_limits.{names[0]}.max_acceleration': 7.5,
        f'joint_limits.{names[3]}.has_jerk_limits': False,
        f'joint_limits.{names[3]}.max_jerk': 3.0,
    }
    lim = limits_from(chain, values)
    assert lim.max_velocity[1] == 0.5 and lim.max_velocity[0] == chain.velocity_limits[0]
    assert (lim.min_position[2], lim.max_position[2]) == (-0.25, 0.75)
    assert lim.max_position[4] == chain.upper_limits[4]
    assert lim.max_acceleration[0] == 7.5 and math.isinf(lim.max_acceleration[1])
    assert math.isinf(lim.max_jerk[3])  # has_jerk_limits false: the value is not read
    assert lim.joints_without('acceleration') == names[1:]
    with pytest.raises(ValueError, match=f'joint_limits.{names[0]}.max_acceleration'):
        limits_from(chain, {f'joint_limits.{names[0]}.has_acceleration_limits': True})
    with pytest.raises(ValueError, match='min_position'):
        limits_from(
            chain,
            {
                f'joint_limits.{names[0]}.has_position_limits': True,
                f'joint_limits.{names[0]}.min_position': 1.0,
                f'joint_limits.{names[0]}.max_position': 0.0,
            },
        )


@settings(max_examples=200, deadline=None)
@given(
    d=st.floats(-1.0, 5.0),
    a=st.floats(0.1, 100.0),
    j=st.floats(1.0, 1e4),
    dt=st.sampled_from([0.001, 0.01, 0.1]),
)
# 2 d / a far below the rounding of b^2: the root's form without cancellation
@example(d=5.960464477539063e-08, a=14.0, j=1.0, dt=0.001)
def test_scalar_stop_speeds_meet_their_definitions(d, a, j, dt):
    assert stop_speed(d, a, dt) == pytest.approx(float(stopping_speed(d, a, dt)), abs=1e-12)
    assert stop_speed(d, math.inf, dt) == pytest.approx(max(d, 0.0) / dt, abs=1e-12)
    # the jerk-limited stop: the largest v >= 0 whose stop distance
    # v^2 / (2 a) + v (2 a / j + dt) fits in d, and at most d / dt
    v = jerk_stop_speed(d, a, j, dt)
    assert 0.0 <= v <= max(d, 0.0) / dt + 1e-12

    def distance(x):
        return x * x / (2.0 * a) + x * (2.0 * a / j + dt)

    assert distance(v) <= max(d, 0.0) + 1e-9 * (1.0 + d)
    if d > 1e-9 and v < d / dt * (1.0 - 1e-9):  # not capped: a faster joint would not stop
        assert distance(v * (1.0 + 1e-6)) > d


def jerk_stop_bound(d, a, j, dt):
    """The jerk-limited speed bound on arrays, the root of the quadratic written out here."""
    d = np.maximum(d, 0.0)
    b = 2.0 * a / j + dt
    return np.maximum(np.minimum(a * (np.sqrt(b * b + 2.0 * d / a) - b), d / dt), 0.0)


@settings(max_examples=200, deadline=None)
@given(
    q=st.lists(st.floats(-1.2, 1.2), min_size=N, max_size=N),
    smoothing=st.sampled_from(['none', 'acceleration', 'ruckig']),
)
def test_fast_caps_equal_the_array_bounds_within_the_velocity_limits(q, smoothing):
    if smoothing == 'ruckig':
        pytest.importorskip('ruckig')
    limiter = CommandLimiter(LIMITS, DT, smoothing, position_margin=0.02)
    low, high = limiter._target_position.box(q, [0.0] * N)
    # the array formulas, on the limits less the margin
    qa = np.array(q)
    up, lo = LIMITS.max_position - 0.02 - qa, qa - (LIMITS.min_position + 0.02)
    if smoothing == 'ruckig':
        ref_high = jerk_stop_bound(up, LIMITS.max_acceleration, LIMITS.max_jerk, DT)
        ref_low = -jerk_stop_bound(lo, LIMITS.max_acceleration, LIMITS.max_jerk, DT)
    else:
        a = LIMITS.max_acceleration if smoothing == 'acceleration' else np.full(N, np.inf)
        ref_high, ref_low = stopping_speed(up, a, DT), -stopping_speed(lo, a, DT)
    vmax = LIMITS.max_velocity
    np.testing.assert_allclose(np.minimum(high, vmax), np.minimum(ref_high, vmax), atol=1e-12)
    np.testing.assert_allclose(np.maximum(low, -vmax), np.maximum(ref_low, -vmax), atol=1e-12)


def test_ruckig_brakes_into_a_position_limit_within_the_jerk_bound():
    """One joint braking into its limit: the jerk bound holds too (the box after Ruckig is the
    acceleration-limited one, so Ruckig's lag behind its jerk-aware cap is not cut off)."""
    pytest.importorskip('ruckig')
    for a, j, start, speed in (
        (5.0, 100.0, 0.3, 1.0),
        (5.0, 20.0, 1.0, 3.0),
        (20.0, 200.0, 1.0, 3.0),
    ):
        lim = JointLimits(
            ('a',),
            np.array([-10.0]),
            np.array([2.0]),
            np.array([3.0]),
            np.array([a]),
            np.array([j]),
        )
        limiter = CommandLimiter(lim, DT, 'ruckig', position_margin=0.05)
        q = np.array([2.0 - start])
        out = [np.zeros(1)]
        for _ in range(600):
            out.append(limiter.step(np.array([speed]), q).q_dot)
            q = q + out[-1] * DT
            assert q[0] <= 2.0 - 0.05 + 1e-12
        assert_bounds(np.array(out), lim, jerk=True)
        assert q[0] > 2.0 - 0.05 - 2e-3  # and it got there (within 2 mm)
        assert abs(out[-1][0]) < 1e-3  # held there (creeping at d / dt)


PANDA_Q0 = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.5, 0.3])


@pytest.fixture(scope='module')
def panda():
    return mk.chain_from_urdf(urdf_path('panda'))


def _unlimited_controller(panda):
    return rr.ResolvedRateController(
        panda,
        rr.ControllerConfig(singularity_slowdown_threshold=1e6, singularity_stop_threshold=1e7),
    )


def test_velocity_limits_scale_uniformly(panda):
    ctl = _unlimited_controller(panda)
    limiter = CommandLimiter(limits_from(panda, {}), DT, 'none')
    twist = np.array([2.0, 0, 0, 0, 0, 3.0])  # far beyond the limits
    raw, _ = ctl.raw_velocity(PANDA_Q0, twist)
    out = limiter.step(ctl.step(PANDA_Q0, twist, DT).q_dot, PANDA_Q0)
    assert out.velocity_scale < 1.0
    assert np.all(np.abs(out.q_dot) <= panda.velocity_limits + 1e-12)
    np.testing.assert_allclose(
        out.q_dot / np.linalg.norm(out.q_dot), raw / np.linalg.norm(raw), atol=1e-12
    )
    assert max(np.abs(out.q_dot) / panda.velocity_limits) == pytest.approx(1.0)


@pytest.mark.parametrize('halt_all', [False, True])
def test_position_limit_stops_joint_moving_toward_it(panda, halt_all):
    ctl = _unlimited_controller(panda)
    limits = limits_from(panda, {})
    q = PANDA_Q0.copy()
    q[3] = panda.upper_limits[3] - 0.01  # joint 4 at its upper limit (-0.0698)
    twist = np.array([0.05, 0, 0.05, 0, 0, 0])
    raw, _ = ctl.raw_velocity(q, twist)
    limiter = CommandLimiter(limits, DT, 'none', 0.05, halt_all_on_limit=halt_all)
    out = limiter.step(ctl.step(q, twist, DT).q_dot, q)
    if raw[3] > 0:
        assert out.position_limited == ('panda_joint4',)
        assert out.q_dot[3] == 0.0
        if halt_all:
            assert np.all(out.q_dot == 0)
        else:
            np.testing.assert_allclose(np.delete(out.q_dot, 3), np.delete(raw, 3))
    raw_away, _ = ctl.raw_velocity(q, -twist)  # moving away is allowed
    limiter = CommandLimiter(limits, DT, 'none', 0.05, halt_all_on_limit=halt_all)
    out_away = limiter.step(ctl.step(q, -twist, DT).q_dot, q)
    if raw_away[3] < 0:
        assert out_away.position_limited == ()


@pytest.mark.parametrize('smoothing', ['none', 'acceleration', 'ruckig'])
@pytest.mark.parametrize('path', ['python', 'compiled', 'reference'])
def test_halt_all_ignores_a_rounding_speed_toward_a_limit(panda, smoothing, path):
    """With halt_all_on_limit, panda_joint4 at its upper limit: a command of 1e-16 rad/s toward
    it (a zero that the solver rounded, on either side of 0) stops that joint alone, and the
    others move as commanded; 1e-6 rad/s toward it stops them all. Python, compiled and
    reference_step alike (before, the sign of the rounding halted the arm or not)."""
    values = joint_limit_values(panda, 1e3, 1e6)
    limits = limits_from(panda, values)
    q = PANDA_Q0.copy()
    q[3] = panda.upper_limits[3]
    for toward, halts in ((1e-16, False), (1e-6, True)):
        limiter = CommandLimiter(
            limits, DT, smoothing, 0.0, halt_all_on_limit=True, compiled=path == 'compiled'
        )
        step = limiter.reference_step if path == 'reference' else limiter.step
        wanted = np.array([0.1, 0.0, 0.0, toward, 0.0, 0.0, 0.0])
        out = step(wanted, q)
        assert out.q_dot[3] == 0.0 and out.position_limited == ('panda_joint4',)
        assert (out.q_dot[0] == 0.0) == halts, (toward, out.q_dot)


def test_ruckig_takes_an_acceleration_past_its_limit_by_the_ramp_tolerance():
    """The bounds can leave the acceleration max_acceleration (1 + RAMP_TOLERANCE) (a joint
    boxed at the band's edge); Ruckig's phase synchronisation raised on this state (found by
    bench_control_cycle.py: qp with ruckig near the UR5e's limits). The step then goes on from
    the acceleration at the limit, within the bounds."""
    n = 6
    limits = JointLimits(
        tuple('abcdef'),
        np.full(n, -math.inf),
        np.full(n, math.inf),
        np.full(n, 3.0),
        np.full(n, 5.0),
        np.full(n, 100.0),
    )
    limiter = CommandLimiter(limits, DT, 'ruckig')
    previous = [0.0470464607714837, 0.0521635171786129, -0.109057258325391]
    previous += [0.0299934052491266, -0.000271977390806, 0.0277947304710873]
    limiter.previous = previous
    acceleration = [0.0723292909588225, -5.0000000005, 0.0789833487279221]
    acceleration += [-5.0000000005, -0.219430935846900, -4.500000000499999]
    limiter._ruckig._acc = np.array(acceleration)
    limiter.jerk.follow(acceleration)
    wanted = [0.0577697536810720, 0.0121635171736129, 0.0, -0.0100065947558734]
    wanted += [0.0075337132507246, -0.0072052695339127]
    out = limiter.step(np.array(wanted), None).q_dot
    change = np.abs(out - previous)
    assert np.all(change <= 5.0 * DT * (1 + 1e-9))
    # the jerk bound holds from the acceleration at its limit
    clipped = np.clip(acceleration, -5.0, 5.0)
    assert np.all(np.abs((out - previous) / DT - clipped) <= 100.0 * DT * (1 + 1e-6))


@pytest.mark.parametrize('lists', [True, False])
def test_ruckig_state_survives_a_trim_by_rounding(lists):
    """After the box, Ruckig's own acceleration stays the state where the box moved its output
    by no more than rounding (RUCKIG_TRIM_ROUNDING): two limiters whose boxes differ by one
    rounding error carry the same state on. A real trim makes the state the period's mean
    acceleration, (command - previous) / dt."""
    pytest.importorskip('ruckig')
    from manipulator_kinematics.servo.limiter import RUCKIG_TRIM_ROUNDING

    ruckig = CommandLimiter(LIMITS, DT, 'ruckig')._ruckig
    assert ruckig is not None
    previous = [0.1, -0.2, 0.05, 0.0]
    q_dot = [0.13, -0.21, 0.05, 0.02]
    ruckig_acc = [2.4, -0.9, 0.0, 1.7]  # Ruckig's end-of-period acceleration, not the mean
    for trim, expected in (
        (0.0, ruckig_acc),
        (2.0**-52 * 0.13, ruckig_acc),  # one unit of rounding of 0.13
        (0.5 * RUCKIG_TRIM_ROUNDING, ruckig_acc),
        (1e-6, None),  # a real trim
    ):
        bounded = list(q_dot)
        bounded[0] -= trim
        ruckig._next_acc = list(ruckig_acc)
        if lists:
            ruckig.follow_list(previous, q_dot, bounded)
        else:
            ruckig.follow(np.array(previous), np.array(q_dot), np.array(bounded))
        if expected is None:
            expected = [(b - p) / DT for b, p in zip(bounded, previous)]
        np.testing.assert_allclose(ruckig.acceleration, expected, rtol=0, atol=1e-9)
