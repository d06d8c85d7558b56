"""The collision limit in the motion pipeline, ROS-free: UR5e twisting straight down at a table
at full speed with the arm following its command exactly (q += q_dot dt). The distances are
checked with coal called directly on Pinocchio's collision model of the same URDF."""

import os

import coal
import numpy as np
import pinocchio as pin
import pytest

import manipulator_kinematics as mk
from manipulator_kinematics.collision.allowed_pairs import compute_allowed_pairs
from manipulator_kinematics.collision.distance import CollisionChecker
from manipulator_kinematics.collision.geometry import link_geometries
from manipulator_kinematics.model.scene import scene_from_dict
import manipulator_kinematics.robots as robots
from manipulator_kinematics.servo.commands import JogCommand, TwistCommand
from manipulator_kinematics.servo.joint_limits import limits_from
from manipulator_kinematics.servo.pipeline import MotionPipeline
from manipulator_kinematics.servo.settings import MotionSettings
from manipulator_kinematics.servo.status import Status
from manipulator_kinematics.settings import build

DT = 0.01
MS = 10_000_000
ACCEL = 3.0
PATH = os.path.join(os.path.dirname(robots.__file__), 'ur5e.urdf')
CHAIN = mk.chain_from_urdf(PATH)
LINKS = link_geometries(PATH, CHAIN)
ALLOWED = compute_allowed_pairs(CHAIN, LINKS, samples=300).pairs
Q0 = np.array([0.0, -1.2, 1.6, -1.97, -1.5708, 0.0])  # tool pointing down, above the table
MARGIN = 0.01


def _table_top(q):
    """The lowest point of the arm's collision geometry is above the table by ... : the
    distance from Pinocchio's geometry to the table with coal, directly."""
    model = pin.buildModelFromUrdf(PATH)
    geom = pin.buildGeomFromUrdf(model, PATH, pin.GeometryType.COLLISION)
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.updateGeometryPlacements(model, data, geom, gdata, np.asarray(q))
    return model, geom, gdata


def _reference_distance(q, table_z):
    model, geom, gdata = _table_top(q)
    box = coal.Box(2.0, 2.0, 0.05)
    T = coal.Transform3s(np.eye(3), np.array([0.0, 0.0, table_z - 0.025]))
    return min(
        coal.distance(
            go.geometry,
            coal.Transform3s(gdata.oMg[k].rotation, gdata.oMg[k].translation),
            box,
            T,
            coal.DistanceRequest(),
            coal.DistanceResult(),
        )
        for k, go in enumerate(geom.geometryObjects)
    )


def _pipeline(check, table_z, check_rate=0.0):
    values = {}
    for j in CHAIN.variable_names:
        values[f'joint_limits.{j}.has_acceleration_limits'] = True
        values[f'joint_limits.{j}.max_acceleration'] = ACCEL
    s = build(
        MotionSettings,
        {
            'check_collisions': check,
            'collision_stop_margin': MARGIN,
            'collision_check_rate': check_rate,
            **values,
        },
    )
    limits = limits_from(CHAIN, values, s.control.velocity_scale)
    scene = scene_from_dict(
        {'objects': [{'name': 'table', 'box': [2.0, 2.0, 0.05],
                      'pose': {'xyz': [0.0, 0.0, table_z - 0.025]}}]}
    )  # fmt: skip
    checker = CollisionChecker(CHAIN, LINKS, ALLOWED, scene)
    return MotionPipeline(CHAIN, s, limits, DT, collision_checker=checker), limits


def _run(pipeline, q, twist, periods, t0=0):
    qs, cmds, statuses = [], [], []
    for k in range(periods):
        now = (t0 + k) * MS
        pipeline.joint_state(q, now)
        assert pipeline.submit(TwistCommand(twist), now) is None
        out = pipeline.step(now)
        cmds.append(out.q_dot.copy())
        statuses.append(out.status)
        q = q + out.q_dot * DT
        qs.append(q.copy())
    return q, qs, cmds, statuses


# collision_check_rate 0: a check every period; 20 Hz: every fifth period of the 100 Hz loop,
# the distances predicted in between and the thresholds widened by the distance covered
@pytest.mark.parametrize('check_rate', [0.0, 20.0])
def test_twist_down_at_a_table_stops_at_the_margin_and_backs_away(check_rate):
    start = _reference_distance(Q0, 0.0)
    table_z = -(0.20 - start)  # the arm's lowest point 20 cm above the table top
    assert abs(_reference_distance(Q0, table_z) - 0.20) < 1e-6
    pipeline, _ = _pipeline(True, table_z, check_rate)
    checker = pipeline.collision_checker
    calls = []
    real_check = checker.check
    checker.check = lambda *a, **k: (calls.append(1), real_check(*a, **k))[1]  # counts calls
    q, qs, cmds, statuses = _run(pipeline, Q0.copy(), [0, 0, -0.5, 0, 0, 0], 300)
    expected_calls = 300 if check_rate == 0.0 else 300 * check_rate * DT
    assert abs(len(calls) - expected_calls) <= 2, len(calls)
    distances = [_reference_distance(x, table_z) for x in qs[::5]] + [
        _reference_distance(q, table_z)
    ]
    assert min(distances) >= MARGIN - 1e-3, min(distances)
    assert distances[-1] < 0.03  # it did go down to the table, not freeze far from it
    assert Status.HALT_COLLISION in statuses[-20:] or Status.DECELERATE_COLLISION in statuses
    assert np.abs(cmds[-1]).max() < 1e-4  # (nearly) at rest at the margin
    # the acceleration limit holds throughout
    steps = np.diff(np.vstack([np.zeros(6)] + cmds), axis=0)
    assert np.abs(steps).max() <= ACCEL * DT * (1 + 1e-6)
    # a twist up is followed from the next period, ramping within the limits
    q2, _, up, up_status = _run(pipeline, q, [0, 0, 0.2, 0, 0, 0], 30, t0=300)
    assert np.abs(up[0]).max() > 0.0
    assert np.abs(np.diff(np.vstack([cmds[-1]] + up), axis=0)).max() <= ACCEL * DT * (1 + 1e-6)
    assert _reference_distance(q2, table_z) > distances[-1] + 0.02


def test_without_check_collisions_the_same_twist_goes_through_the_table():
    start = _reference_distance(Q0, 0.0)
    table_z = -(0.20 - start)
    pipeline, _ = _pipeline(False, table_z)
    q, qs, _, _ = _run(pipeline, Q0.copy(), [0, 0, -0.5, 0, 0, 0], 150)
    assert min(_reference_distance(x, table_z) for x in qs[::5]) < 0.0


def _self_distance(q, pairs):
    """Smallest distance over the checked link pairs, with coal on Pinocchio's model."""
    model, geom, gdata = _table_top(q)
    by_link = {}
    for k, go in enumerate(geom.geometryObjects):
        by_link.setdefault(model.frames[go.parentFrame].name, []).append(k)
    best = np.inf
    for a, b in pairs:
        for i in by_link[a]:
            for j in by_link[b]:
                d = coal.distance(
                    geom.geometryObjects[i].geometry,
                    coal.Transform3s(gdata.oMg[i].rotation, gdata.oMg[i].translation),
                    geom.geometryObjects[j].geometry,
                    coal.Transform3s(gdata.oMg[j].rotation, gdata.oMg[j].translation),
                    coal.DistanceRequest(),
                    coal.DistanceResult(),
                )
                best = min(best, d)
    return best


def _jog(pipeline, q, names, velocities, periods):
    qs, cmds = [], []
    for k in range(periods):
        now = k * MS
        pipeline.joint_state(q, now)
        assert pipeline.submit(JogCommand(tuple(names), tuple(velocities)), now) is None
        out = pipeline.step(now)
        cmds.append(out.q_dot.copy())
        q = q + out.q_dot * DT
        qs.append(q.copy())
    return qs, cmds


def test_elbow_folding_into_the_base_stops_before_self_contact():
    checker = CollisionChecker(CHAIN, LINKS, ALLOWED)
    checked = [(LINKS[i].link, LINKS[j].link) for i, j in checker.self_pairs]
    q0 = np.array([0.0, -2.6, 1.0, -1.97, -1.5708, 0.0])
    for check, expect_contact in ((True, False), (False, True)):
        pipeline, _ = _pipeline(check, -5.0)
        qs, cmds = _jog(pipeline, q0.copy(), ['elbow_joint'], [1.0], 400)
        d = min(_self_distance(x, checked) for x in qs[::4])
        if expect_contact:
            assert d < 0.0, d
        else:
            assert d >= MARGIN - 1e-3, d
            steps = np.abs(np.diff(np.vstack([np.zeros(6)] + cmds), axis=0)).max()
            assert steps <= ACCEL * DT * (1 + 1e-6)


def _run_lagging(pipeline, q, twist, periods, period, drive_lag, with_velocity):
    """The arm as a drive would move it: each command acts for ``period`` (longer than the
    pipeline's dt: a late loop) through a first-order speed loop of time constant ``drive_lag``
    (exact discretisation in 1 ms steps); the joint state carries the drive's velocity when
    ``with_velocity``."""
    qd = np.zeros_like(q)
    qs, cmds = [], []
    h = 0.001
    for k in range(periods):
        now = int(round(k * period * 1e9))
        pipeline.joint_state(q, now, qd.copy() if with_velocity else None)
        assert pipeline.submit(TwistCommand(twist), now) is None
        out = pipeline.step(now)
        cmds.append(out.q_dot.copy())
        for _ in range(int(round(period / h))):
            qd = out.q_dot + (qd - out.q_dot) * np.exp(-h / drive_lag)
            q = q + qd * h
        qs.append(q.copy())
    return qs, cmds


# late periods (each command acts 1.6 dt) and a drive lagging its command by 20 ms: the stop
# still ends at the margin, from the measured periods and the measured velocity
@pytest.mark.parametrize('period, drive_lag', [(1.6 * DT, 0.002), (DT, 0.02), (1.3 * DT, 0.02)])
def test_a_late_loop_and_a_lagging_drive_still_stop_at_the_margin(period, drive_lag):
    start = _reference_distance(Q0, 0.0)
    table_z = -(0.20 - start)
    pipeline, _ = _pipeline(True, table_z)
    qs, cmds = _run_lagging(
        pipeline, Q0.copy(), [0, 0, -0.5, 0, 0, 0], 300, period, drive_lag, True
    )
    distances = [_reference_distance(x, table_z) for x in qs[::3]]
    assert min(distances) >= MARGIN - 1e-3, min(distances)
    assert distances[-1] < 0.04  # it went down to the table
    steps = np.diff(np.vstack([np.zeros(6)] + cmds), axis=0)
    assert np.abs(steps).max() <= ACCEL * DT * (1 + 1e-6)


def test_the_longest_recent_period_is_the_maximum_over_the_window():
    """tick keeps the longest period of the last PERIOD_WINDOW without scanning the window: at
    every period it equals the maximum taken directly over the recorded periods of the window
    (random periods, bursts of late ones, a long pause, equal periods)."""
    from manipulator_kinematics.servo import collision_limit as cl

    checker = CollisionChecker(CHAIN, LINKS, ALLOWED)
    settings = MotionSettings().collision
    limit = cl.CollisionLimit(checker, settings, [ACCEL] * 6, [1.0] * 6, 0.001)
    rng = np.random.default_rng(3)
    now, seen = 0, []  # (time ns, period s) of every tick
    for k in range(12000):
        gap = int(rng.choice([1_000_000, 1_000_000, 1_300_000, int(rng.uniform(0.5e6, 9e6))]))
        if k % 3000 == 2999:
            gap = 700_000_000  # a pause: counts as MAX_PERIOD
        now += gap
        limit.tick(now)
        if k:
            seen.append((now, min(gap * 1e-9, cl.MAX_PERIOD)))
            seen = [(t, p) for t, p in seen if t >= now - cl.PERIOD_WINDOW * 1e9]
            in_window = [p for _, p in seen]
            assert limit._longest_period == max(0.001, max(in_window)), k
    assert len(limit._periods) < 100  # the maxima only, not the 2000 periods of the window


@pytest.mark.parametrize('check_rate', [0.0, 20.0])
@pytest.mark.parametrize('compiled', [False, True])
def test_all_pairs_at_once_is_the_pair_by_pair_reference(check_rate, compiled):
    """CollisionLimit.scale (numpy over the stacked rate rows, or the compiled loop of
    kernels.loops.collision_scale) gives reference_scale's factor, pair, distance and halt (the
    plain loop over the pairs) within rounding, over a random walk of the UR5e near a table,
    two boxes and its own links, with and without a measured velocity, with stops, and with
    the distances predicted between checks."""
    from manipulator_kinematics.servo.collision_limit import CollisionLimit

    scene = scene_from_dict(
        {'objects': [
            {'name': 'table', 'box': [2.0, 2.0, 0.05], 'pose': {'xyz': [0.0, 0.0, -0.1]}},
            {'name': 'post', 'box': [0.1, 0.1, 1.0], 'pose': {'xyz': [0.45, 0.2, 0.3]}},
            {'name': 'ball', 'sphere': {'radius': 0.08}, 'pose': {'xyz': [0.3, -0.35, 0.25]}},
        ]}
    )  # fmt: skip
    settings = build(
        MotionSettings,
        {'collision_check_rate': check_rate, 'scene_collision_proximity_threshold': 0.3},
    ).collision
    limits = dict(max_acceleration=[ACCEL] * 6, max_velocity=[1.0] * 6, dt=DT)
    fast = CollisionLimit(
        CollisionChecker(CHAIN, LINKS, ALLOWED, scene), settings, **limits, compiled=compiled
    )
    assert (fast._loop is not None) == compiled
    reference = CollisionLimit(CollisionChecker(CHAIN, LINKS, ALLOWED, scene), settings, **limits)
    rng = np.random.default_rng(11)
    down = np.linalg.pinv(mk.jacobian_base(CHAIN, Q0)) @ np.array([0.0, 0.0, -0.4, 0.0, 0.0, 0.0])
    q, previous, limited, halted, rows, ties = Q0.copy(), np.zeros(6), 0, 0, 0, 0
    for k in range(1500):
        if k % 250 == 0:  # approach again from the start, toward the table and the objects
            q, previous = Q0 + rng.normal(0.0, 0.3, 6), np.zeros(6)
        now = k * MS + int(rng.integers(0, 3 * MS))
        wanted = None if k % 37 == 0 else down + rng.normal(0.0, 0.3, 6)
        velocity = None if k % 3 == 0 else previous + rng.normal(0.0, 0.05, 6)
        for limit in (fast, reference):
            limit.tick(now)
        a = fast.scale(wanted, q, previous, velocity)
        b = reference.reference_scale(wanted, q, previous, velocity)
        assert a.scale == pytest.approx(b.scale, abs=1e-12), k
        assert a.distance == pytest.approx(b.distance, abs=1e-12), k
        assert a.halted == b.halted, k
        assert (a.pair is None) == (b.pair is None), k
        if a.pair is not None and (a.pair.first, a.pair.second) != (b.pair.first, b.pair.second):
            # only a tie within rounding may name another pair (two links over one plane)
            assert a.pair.distance == pytest.approx(b.pair.distance, abs=1e-12), k
            ties += 1
        limited += a.scale < 1.0
        halted += a.halted
        rows += len(fast._rows)
        step = (wanted if wanted is not None else np.zeros(6)) * a.scale
        previous = np.clip(step, -1.0, 1.0)
        q = q + previous * DT
    print('LIMITED', limited, halted, rows, ties)
    # pairs near, limiting and halting: not a vacuous walk
    assert limited > 300 and halted > 20 and rows > 3000 and ties < 20


def _limit_pair(check_rate, dt=DT, compiled=False):
    """Two collision limits of the UR5e above a table (one to call scale, one reference_scale)."""
    from manipulator_kinematics.servo.collision_limit import CollisionLimit

    scene = scene_from_dict(
        {
            'objects': [
                {'name': 'table', 'box': [2.0, 2.0, 0.05], 'pose': {'xyz': [0.0, 0.0, -0.1]}}
            ]
        }
    )
    settings = build(
        MotionSettings,
        {'collision_check_rate': check_rate, 'scene_collision_proximity_threshold': 0.3},
    ).collision
    return [
        CollisionLimit(CollisionChecker(CHAIN, LINKS, ALLOWED, scene), settings, [ACCEL] * 6,
                       [1.0] * 6, dt, compiled=compiled and k == 0)
        for k in range(2)
    ]  # fmt: skip


@pytest.mark.parametrize('compiled', [False, True])
def test_a_nan_in_the_last_command_or_a_distance_still_limits(compiled):
    """Between checks a NaN in the last command drops only its lag term (the command is still
    scaled, as the reference scales it), and a pair whose distance is NaN is no room: a halt."""
    down = np.linalg.pinv(mk.jacobian_base(CHAIN, Q0)) @ np.array([0, 0, -0.4, 0, 0, 0])
    q = Q0 + down * 0.6
    fast, reference = _limit_pair(20.0, compiled=compiled)
    assert (fast._loop is not None) == compiled
    for limit in (fast, reference):
        limit.tick(0)
        limit.tick(MS)
    assert fast.scale(down, q, down * 0.5).scale < 1.0  # the check: pairs near the table
    reference.reference_scale(down, q, down * 0.5)
    broken = down * 0.5
    broken[2] = np.nan
    a, b = fast.scale(down, q, broken), reference.reference_scale(down, q, broken)
    assert 0.0 < a.scale < 1.0 and a.scale == pytest.approx(b.scale, abs=1e-12)
    fast._distances[:] = np.nan  # distances that are not numbers
    assert fast.scale(down, q, down * 0.5).halted


def test_a_clock_that_goes_back_keeps_the_longest_period_for_a_window():
    """A simulation reset sends the node's clock back: the longest recent period is kept for
    PERIOD_WINDOW of the new clock, then forgotten."""
    from manipulator_kinematics.servo import collision_limit as cl

    limit, _ = _limit_pair(100.0, dt=0.001)
    ms = 1_000_000
    for k in range(3000):
        limit.tick(k * ms)
    limit.tick(2999 * ms + 300 * ms)  # one late period of 0.3 s
    assert limit._longest_period == pytest.approx(0.3)
    for t in (1000 * ms,) + tuple(1000 * ms + k * ms for k in range(1, 1900)):  # back to 1 s
        limit.tick(t)
        assert limit._longest_period == pytest.approx(0.3)
    for k in range(1900, 2200):
        limit.tick(1000 * ms + k * ms)
    assert limit._longest_period == 0.001
    assert cl.PERIOD_WINDOW == 2.0  # the window the stamps above assume
