"""The command policy and the motion pipeline without DDS: staleness, units, frames, pause, jog,
target pose, and on random event sequences (hypothesis) the limits on every consecutive pair of
commands, every stop ending at exactly zero, and a command every period (never silent)."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from ros_harness import urdf_path

import manipulator_kinematics as mk
from manipulator_kinematics.servo.commands import (
    JogCommand,
    PoseCommand,
    RefusalKind,
    TwistCommand,
)
from manipulator_kinematics.servo.joint_limits import limits_from
from manipulator_kinematics.servo.pipeline import MotionPipeline
from manipulator_kinematics.servo.policy import (
    MAX_COMMAND_SPEED,
    CommandPolicy,
    DecisionKind,
    scale_unitless,
)
from manipulator_kinematics.servo.settings import MotionSettings, PolicySettings
from manipulator_kinematics.servo.status import STATUS_MESSAGES, Status
from manipulator_kinematics.settings import build
from manipulator_kinematics.spatial import quaternion_from_rotation

DT = 0.01
MS = 10_000_000  # one period in ns
PANDA = mk.chain_from_urdf(urdf_path('panda'))
Q0 = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.8, 0.6])
ACCEL = 4.0


def accel_values(chain, a=ACCEL):
    values = {}
    for j in chain.variable_names:
        values[f'joint_limits.{j}.has_acceleration_limits'] = True
        values[f'joint_limits.{j}.max_acceleration'] = a
    return values


def make_pipeline(chain=PANDA, values=None, **overrides):
    s = build(MotionSettings, {'solver': 'pinv', **overrides})
    limits = limits_from(
        chain, accel_values(chain) if values is None else values, s.control.velocity_scale
    )
    return MotionPipeline(chain, s, limits, DT), limits


def test_status_values_are_stable():
    assert [
        int(s)
        for s in (
            Status.OK,
            Status.DECELERATE_SINGULARITY,
            Status.HALT_SINGULARITY,
            Status.JOINT_LIMIT,
            Status.VELOCITY_SCALED,
            Status.COMMAND_TIMEOUT,
            Status.INVALID_INPUT,
            Status.NO_MODEL,
        )
    ] == list(range(8))
    assert (
        min(int(s) for s in (Status.PAUSED, Status.TARGET_REACHED, Status.ACCELERATION_LIMITED))
        > 7
    )
    assert set(STATUS_MESSAGES) == set(Status) and all(STATUS_MESSAGES.values())


def test_unitless_scaling_clips_and_scales():
    v, clipped = scale_unitless([0.5, -2.0, 0, 1.0, 0, -0.5], 0.2, 0.4)
    assert clipped
    np.testing.assert_allclose(v, [0.1, -0.2, 0, 0.4, 0, -0.2])


@pytest.mark.parametrize('command_in_type', ['speed_units', 'unitless'])
def test_every_non_finite_or_wrong_length_twist_is_refused_in_both_units(command_in_type):
    """A NaN or an infinity in any component, or a twist of another length than 6, is refused
    (NON_FINITE_TWIST, the twist in the text) in m/s and in unitless commands alike; a component
    beyond MAX_COMMAND_SPEED is refused in m/s (COMMAND_OVERFLOW) and clipped when unitless;
    components each within the bound are accepted however large their sum."""
    unitless = command_in_type == 'unitless'
    p = CommandPolicy(PANDA, build(PolicySettings, {'command_in_type': command_in_type}))
    p.joint_state(Q0, 0)
    for bad in (math.nan, math.inf, -math.inf):
        for i in range(6):
            v = [0.0] * 6
            v[i] = bad
            for twist in (v, np.array(v)):
                refusal = p.submit(TwistCommand(twist), MS)
                assert refusal is not None and refusal.kind == RefusalKind.NON_FINITE_TWIST, v
                assert str(v[i]) in refusal.text, refusal.text
                assert p.decide(MS).status == Status.INVALID_INPUT
    for v in ([0.01] * 5, [0.01] * 7, []):
        refusal = p.submit(TwistCommand(v), MS)
        assert refusal is not None and refusal.kind == RefusalKind.NON_FINITE_TWIST, v
    bound = MAX_COMMAND_SPEED
    refusal = p.submit(TwistCommand([0.0, 0.0, 2.0 * bound, 0.0, 0.0, 0.0]), MS)
    if unitless:
        assert refusal is None and p.decide(MS).kind == DecisionKind.TWIST
    else:
        assert refusal is not None and refusal.kind == RefusalKind.COMMAND_OVERFLOW
    assert p.submit(TwistCommand([0.9 * bound] * 6), MS) is None  # sum 5.4x the bound
    assert p.decide(MS).kind == DecisionKind.TWIST


def test_policy_staleness_and_refusals_are_stop_reasons():
    p = CommandPolicy(PANDA, build(PolicySettings, {}))
    STOP = DecisionKind.STOP
    assert p.decide(0).kind == STOP and 'no joint state' in p.decide(0).reason
    p.joint_state(Q0, 0)
    assert p.decide(MS).reason == 'no command yet'
    assert p.submit(TwistCommand([0.01, 0, 0, 0, 0, 0]), MS) is None
    assert p.decide(2 * MS).kind == DecisionKind.TWIST
    d = p.decide(MS + 101 * MS // 10 * 10)  # 0.101 s after: timed out
    assert (d.kind, d.status) == (STOP, Status.COMMAND_TIMEOUT)
    refusal = p.submit(TwistCommand([math.nan, 0, 0, 0, 0, 0]), 3 * MS)
    assert refusal.kind == RefusalKind.NON_FINITE_TWIST and 'non-finite' in refusal.text
    assert p.decide(3 * MS).status == Status.INVALID_INPUT
    refusal = p.submit(TwistCommand([0.01, 0, 0, 0, 0, 0], 'moon'), 3 * MS)
    assert refusal.kind == RefusalKind.UNKNOWN_FRAME and "frame 'moon'" in refusal.text
    refusal = p.submit(JogCommand(['nope'], [0.1]), 3 * MS)
    assert refusal.kind == RefusalKind.INVALID_JOG and "unknown joints ['nope']" in refusal.text
    refusal = p.submit(PoseCommand((0, 0, 0.5), (0, 0, 0, 2.0)), 3 * MS)
    assert refusal.kind == RefusalKind.INVALID_TARGET_POSE and 'unit quaternion' in refusal.text
    assert p.submit(JogCommand(['panda_joint2'], [0.1]), 4 * MS) is None
    d = p.decide(4 * MS)
    assert d.kind == DecisionKind.JOG
    assert d.joint_velocity[1] == 0.1 and d.joint_velocity.sum() == 0.1
    p.pause(True)
    assert p.decide(4 * MS).status == Status.PAUSED
    p.pause(False)
    assert p.decide(4 * MS).kind == DecisionKind.JOG
    # a stale stamp counts as no command; stale joint states stop everything
    p.joint_state(Q0, 10**9)
    p.submit(TwistCommand([0.01, 0, 0, 0, 0, 0], stamp_ns=1), 10**9)
    assert p.decide(10**9).status == Status.COMMAND_TIMEOUT
    assert p.decide(2 * 10**9).reason == 'joint states are stale'


def _decision_fields(d):
    return (d.kind, d.status, d.reason, None if d.twist is None else d.twist.tolist(),
            None if d.joint_velocity is None else d.joint_velocity.tolist())  # fmt: skip


def test_decide_is_decide_checked_at_every_time_and_after_every_input():
    """decide answers a twist in base axes without its checks while only the clock moves: at
    every input of a random sequence (joint states valid and not, twists in base_link and in
    tip axes with and without stamps, jogs, refusals, pauses, new timeouts) and at the times
    around each timeout's exact edge (to the nanosecond, at a clock near 1.8e18 ns, where a
    deadline in floating point rounds by 256 ns), it is decide_checked's answer, the fast
    answer taken hundreds of times."""
    rng = np.random.default_rng(5)
    tip = PANDA.tip_link
    p = CommandPolicy(PANDA, build(PolicySettings, {}))
    clock = 1_797_000_000_000_000_000
    fast_answers = calls = 0
    for k in range(600):
        clock += int(rng.integers(1, 2 * MS))
        event = rng.integers(9)
        if event <= 2:
            p.joint_state(Q0 + rng.normal(0.0, 0.01, 7), clock)
        elif event == 3:
            p.joint_state([math.nan] * 7 if rng.random() < 0.5 else Q0[:3], clock)
        elif event <= 5:
            frame = str(rng.choice([PANDA.base_link, '', tip], p=[0.5, 0.3, 0.2]))
            stamp = None if rng.random() < 0.5 else clock - int(rng.integers(0, 50 * MS))
            p.submit(TwistCommand(rng.normal(0.0, 0.1, 6), frame, stamp), clock)
        elif event == 6:
            p.submit(
                TwistCommand([math.inf, 0, 0, 0, 0, 0]) if rng.random() < 0.5
                else JogCommand(['panda_joint1'], [0.1]), clock,
            )  # fmt: skip
        elif event == 7:
            p.pause(rng.random() < 0.3)
        else:
            p.settings = build(
                PolicySettings,
                {'command_timeout': float(rng.choice([0.001, 0.05, 0.1, 0.3])),
                 'joint_state_timeout': float(rng.choice([0.001, 0.05, 0.1, 1.0]))},
            )  # fmt: skip
        edges = [p._q_time + round(p.settings.joint_state_timeout * 1e9)]
        if p._command is not None:
            edges.append(p._command[2] + round(p.settings.command_timeout * 1e9))
            if p._command[3] is not None:
                edges.append(p._command[3] + round(p.settings.command_timeout * 1e9))
        times = [clock, clock + MS]
        for edge in edges:
            times += [edge + d for d in (-2000, -1001, -1000, -999, -300, -1, 0, 1, 300)]
        for t in times:
            calls += 1
            fast = p._fast is not None and t < p._fast_until
            fast_answers += fast
            assert _decision_fields(p.decide(t)) == _decision_fields(p.decide_checked(t)), (k, t)
    assert fast_answers > 300, (fast_answers, calls)


def test_twist_in_tip_frame_is_tracked_in_tip_axes_once_ramped():
    pipe, _ = make_pipeline()
    v_tip = np.array([0.02, -0.01, 0.03, 0.1, 0.0, -0.05])
    q, t = Q0.copy(), 0
    for _ in range(60):
        t += MS
        pipe.joint_state(q, t)
        pipe.submit(TwistCommand(v_tip, PANDA.tip_link), t)
        out = pipe.step(t)
        q = q + out.q_dot * DT
    assert out.status == Status.OK
    np.testing.assert_allclose(mk.jacobian_tip(PANDA, out.q) @ out.q_dot, v_tip, atol=1e-9)


def test_target_pose_converges_to_a_millimetre():
    pipe, limits = make_pipeline()
    q, t = Q0.copy(), 0
    pipe.joint_state(q, t)
    T = mk.forward_kinematics(PANDA, q).tip.copy()
    c, s = math.cos(0.2), math.sin(0.2)
    T_target = T.copy()
    T_target[:3, 3] += [0.06, -0.04, 0.03]
    T_target[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    pipe.submit(
        PoseCommand(T_target[:3, 3], quaternion_from_rotation(T_target[:3, :3]), 'base_link'), t
    )
    previous = np.zeros(PANDA.dof)
    for _ in range(1500):
        t += MS
        pipe.joint_state(q, t)
        out = pipe.step(t)
        assert np.all(np.abs(out.q_dot - previous) <= ACCEL * DT * (1 + 1e-9))
        previous = out.q_dot
        q = q + out.q_dot * DT
        if out.target_reached and not out.q_dot.any():
            break
    assert out.status == Status.TARGET_REACHED
    T_end = mk.forward_kinematics(PANDA, q).tip  # an independent FK, not the kernel
    assert np.linalg.norm(T_end[:3, 3] - T_target[:3, 3]) < 1e-3
    R_err = T_target[:3, :3] @ T_end[:3, :3].T
    assert math.acos(min(1.0, (np.trace(R_err) - 1) / 2)) < 0.01


EVENTS = st.one_of(
    st.tuples(
        st.just('twist'),
        st.lists(st.floats(-0.3, 0.3), min_size=6, max_size=6),
        st.sampled_from(['', PANDA.tip_link, PANDA.base_link, 'panda_link3', 'moon']),
    ),
    st.tuples(st.just('nan'), st.just(None), st.just('')),
    st.tuples(st.just('jog'), st.lists(st.floats(-3, 3), min_size=2, max_size=2), st.just('')),
    st.tuples(st.just('pause'), st.booleans(), st.just('')),
    st.tuples(st.just('silence'), st.integers(1, 40), st.just('')),
    st.tuples(st.just('stale_joints'), st.integers(11, 40), st.just('')),
)


@settings(max_examples=80, deadline=None)
@given(events=st.lists(EVENTS, min_size=1, max_size=10), periods=st.integers(1, 30))
def test_random_event_sequences_obey_the_limits_and_stop_at_exactly_zero(events, periods):
    pipe, limits = make_pipeline()
    band = limits.max_acceleration * DT * (1 + 1e-9)
    q, t = Q0.copy(), 0
    previous = np.zeros(PANDA.dof)

    def tick(fresh_joints=True):
        nonlocal q, t, previous
        t += MS
        if fresh_joints:
            pipe.joint_state(q, t)
        out = pipe.step(t)
        assert out.q_dot.shape == (PANDA.dof,) and np.all(np.isfinite(out.q_dot))
        assert np.all(np.abs(out.q_dot - previous) <= band), (out.status, out.q_dot - previous)
        assert np.all(np.abs(out.q_dot) <= limits.max_velocity * (1 + 1e-9))
        previous = out.q_dot
        q = q + out.q_dot * DT
        return out

    for kind, arg, frame in events:
        if kind == 'silence':
            for _ in range(arg):
                tick()
            continue
        if kind == 'stale_joints':
            for _ in range(arg):
                out = tick(fresh_joints=False)
            continue
        if kind == 'pause':
            pipe.pause(arg)
        for _ in range(periods):
            if kind == 'twist':
                pipe.submit(TwistCommand(arg, frame), t + MS)
            elif kind == 'nan':
                pipe.submit(TwistCommand([math.nan] * 6, frame), t + MS)
            elif kind == 'jog':
                pipe.submit(JogCommand(['panda_joint1', 'panda_joint4'], arg), t + MS)
            tick()
    # whatever came last: no more input; within the timeout (10 periods) plus the longest stop
    # from the velocity limits the arm is at exactly zero
    steps = 12 + math.ceil(np.max(limits.max_velocity / (limits.max_acceleration * DT))) + 2
    for _ in range(steps):
        out = tick()
    assert not out.q_dot.any()
    assert out.status in (Status.COMMAND_TIMEOUT, Status.PAUSED, Status.INVALID_INPUT)


def test_qp_solver_keeps_the_task_at_a_limit():
    """At a position limit qp loses no more of the task than the bounded least-squares optimum
    (scipy's lsq_linear, a reference used only here) and far less than the stopping joint of
    the pinv path."""
    pytest.importorskip('manipulator_kinematics.control.qp_velocity')
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(3)
    errors, references, stopped = [], [], []
    for _ in range(20):
        q = PANDA.lower_limits + (PANDA.upper_limits - PANDA.lower_limits) * rng.uniform(
            0.2, 0.8, PANDA.dof
        )
        k = int(rng.integers(PANDA.dof))
        q[k] = PANDA.upper_limits[k] - 0.05 - 1e-3  # joint k at its limit less the margin
        J = mk.jacobian_base(PANDA, q)
        v = J @ np.eye(PANDA.dof)[k] * 0.2
        for solver in ('qp', 'pinv'):
            pipe, _ = make_pipeline(values={}, solver=solver, damping=1e-6)
            pipe.joint_state(q, MS)
            pipe.submit(TwistCommand(v), MS)
            out = pipe.step(MS)
            assert q[k] + out.q_dot[k] * DT <= PANDA.upper_limits[k] - 0.05 + 1e-12
            err = np.linalg.norm(J @ out.q_dot - v) / np.linalg.norm(v)
            (errors if solver == 'qp' else stopped).append(err)
        hi = PANDA.velocity_limits.copy()
        hi[k] = (PANDA.upper_limits[k] - 0.05 - q[k]) / DT
        ref = lsq_linear(J, v, bounds=(-PANDA.velocity_limits, hi))
        references.append(np.linalg.norm(J @ ref.x - v) / np.linalg.norm(v))
    assert np.median(errors) <= np.median(references) + 0.01, (errors, references)
    assert np.median(errors) < 0.5 * np.median(stopped)


@pytest.mark.parametrize(
    'overrides',
    [
        {},
        {'weighting': 'inertia'},
        {'nullspace_objective': 'joint_centering', 'nullspace_gain': 1.0},
        {'task_mask': [True, True, True, False, False, False]},
        {'smoothing': 'ruckig'},
    ],
)
def test_compiled_qp_pipeline_is_the_daqp_pipeline(overrides):
    """solver: qp with compiled_kernels (its box and QP from machine code) against the same
    pipeline without (the Python box and DAQP): the same commands within rounding and the same
    statuses, period by period, through twists that push joints into their limits."""
    pytest.importorskip('daqp')
    values = accel_values(PANDA)
    if overrides.get('smoothing') == 'ruckig':
        pytest.importorskip('ruckig')
        for j in PANDA.variable_names:
            values[f'joint_limits.{j}.has_jerk_limits'] = True
            values[f'joint_limits.{j}.max_jerk'] = 200.0
    fast, _ = make_pipeline(values=values, solver='qp', compiled_kernels=True, **overrides)
    slow, _ = make_pipeline(values=values, solver='qp', compiled_kernels=False, **overrides)
    assert fast._qp_kernels is not None and slow._qp_kernels is None
    rng = np.random.default_rng(4)
    q = PANDA.upper_limits - 0.3
    limited = 0
    for k in range(1500):
        t = (k + 1) * MS
        if k % 100 == 0:
            twist = rng.normal(0.0, 0.3, 6)
        for pipe in (fast, slow):
            pipe.joint_state(q, t)
            pipe.submit(TwistCommand(twist), t)
        a, b = fast.step(t), slow.step(t)
        np.testing.assert_allclose(a.q_dot, b.q_dot, rtol=0, atol=1e-9, err_msg=str(k))
        assert a.status == b.status, k
        limited += a.status == Status.JOINT_LIMIT
        # both limiters carry the same state on (rounding apart): the command and, with
        # Ruckig, its acceleration (which a box that trims Ruckig's output by a rounding
        # error turns from Ruckig's into the period's mean: a state the other side may not share)
        slow.limiter.take_state(fast.limiter)
        q = np.clip(q + a.q_dot * DT, PANDA.lower_limits, PANDA.upper_limits)
    assert limited > 50


@pytest.mark.parametrize('compiled', [False, True])
@pytest.mark.parametrize(
    'bad, words',
    [
        ([np.nan, 0, 0, -1.5, 0, 1.5, 0], 'non-finite position'),
        ([0, 0, np.inf, -1.5, 0, 1.5, 0], 'non-finite position'),
        ([0.1, -0.4, 0.2], 'shape (3,)'),
        ([0.1] * 9, 'shape (9,)'),
    ],
)
def test_a_bad_joint_state_is_a_stop_not_an_exception(compiled, bad, words):
    """Joint positions that are not finite, or of another length than the chain's, reach the
    pipeline: every period is a stop (INVALID_INPUT, the text naming them) that ramps the
    moving command down within the limits, never an exception; valid positions resume."""
    pipe, limits = make_pipeline(solver='dls', compiled_kernels=compiled)
    twist = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.1])
    t = 0
    for _ in range(20):  # moving
        t += MS
        pipe.joint_state(Q0, t)
        pipe.submit(TwistCommand(twist), t)
        out = pipe.step(t)
    moving = np.abs(out.q_dot).max()
    assert moving > 0.0
    previous = out.q_dot
    for k in range(200):
        t += MS
        pipe.joint_state(np.array(bad, dtype=float), t)
        pipe.submit(TwistCommand(twist), t)
        out = pipe.step(t)
        assert out.status == Status.INVALID_INPUT, k
        text = out.text() if callable(out.text) else out.text
        assert words in text, text
        assert np.all(np.isfinite(out.q_dot))
        change = np.abs(out.q_dot - previous)
        assert np.all(change <= np.asarray(limits.max_acceleration) * DT * (1 + 1e-9)), k
        previous = out.q_dot
    assert not out.q_dot.any()  # stopped, at exactly zero
    t += MS
    pipe.joint_state(Q0, t)
    pipe.submit(TwistCommand(twist), t)
    assert pipe.step(t).status != Status.INVALID_INPUT
