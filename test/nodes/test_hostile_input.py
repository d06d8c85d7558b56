"""Hostile and heavy input through the nodes' public interfaces (huge models and messages,
floods, absurd parameters, callback errors), each node its own process over real shared-memory
DDS, real URDF files, a real flooding process. Expected values are closed forms or the URDF's
own numbers, never the node's output."""

import math
import os
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
import numpy as np
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_harness import LATCHED, ROOT, urdf_path
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

import manipulator_kinematics as mk
from nodes.jointstates import twist_stamped, wrench_stamped

POISON = 0.123  # test/faulty_node.py raises on it
TEST = ROOT / 'test'


# ------------------------------------------------------------------ helpers
def serial_urdf(n, mimic_previous=False):
    """n revolute joints l0 -> ... -> ln (0.01 m apart, axes z); with ``mimic_previous`` joint k
    mimics joint k-1."""
    links = ''.join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = ''.join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.01" rpy="0 0.1 0"/><axis xyz="0 0 1"/>'
        f'<limit lower="-3" upper="3" velocity="2" effort="10"/>'
        + (f'<mimic joint="j{i - 1}" multiplier="1"/>' if mimic_previous and i else '')
        + '</joint>'
        for i in range(n)
    )
    return f'<robot name="serial{n}">{links}{joints}</robot>'


def planar_urdf(velocity2='1.0', j3_extra='', velocity3='1.0', origin_tool='0.3 0 0'):
    """Planar 3R (link lengths 0.5, 0.4, 0.3 along x, axes z) with a fixed tool link."""
    return f'''<robot name="planar">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="10" effort="10"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="{velocity2}" effort="10"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="{velocity3}" effort="10"/>{j3_extra}
  </joint>
  <joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="{origin_tool}"/></joint>
</robot>'''


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def diagnostic_text(box, node):
    return ' | '.join(s.message for a in box for s in a.status if s.name == f'/{node}')


def stamps(msgs):
    return np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])


def largest_gap(msgs):
    t = stamps(msgs)
    return float(np.max(np.diff(t))) if len(t) > 1 else math.inf


def rss_mb(pid):
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return 0.0


def assert_one_line_refusal(node, text, code=1):
    assert node.wait(20.0) == code, node.output()
    out = node.output()
    assert text in out, out
    assert 'Traceback' not in out, out


# ------------------------------------------------------------------ case 1: big URDF on the topic
def _ik_rate_on_topic(launch, probe, env=None):
    description = probe.publisher(String, '/robot_description', LATCHED)
    node = launch('ik_rate_node', params={'rate': 100.0}, env=env)
    commands = probe.subscribe(JointState, '/ik_rate_node/joint_command')
    diagnostics = probe.subscribe(DiagnosticArray, '/diagnostics')
    description.publish(String(data=open(urdf_path('ur5e')).read()))
    assert probe.spin_until(lambda: 'model from topic' in node.output(), 20.0), node.output()
    assert probe.spin_until(lambda: len(commands) > 20, 10.0)
    return node, description, commands, diagnostics


def test_description_over_the_link_cap_is_refused_while_commands_go_on(launch, probe):
    node, description, commands, diagnostics = _ik_rate_on_topic(launch, probe)
    text = serial_urdf(2000)  # 0.4 MB, 2001 links: 20 s of build on main
    commands.clear()
    description.publish(String(data=text))
    probe.spin_for(4.0)
    assert len(commands) > 200, len(commands)
    assert largest_gap(commands) < 1.0, largest_gap(commands)  # the swap itself, not a build
    assert probe.spin_until(
        lambda: 'more than max_urdf_links 1000' in diagnostic_text(diagnostics, 'ik_rate_node'),
        5.0,
    )
    assert 'keeping the previous model' in diagnostic_text(diagnostics, 'ik_rate_node')
    assert node.alive()


def test_description_within_the_caps_is_built_off_the_executor(launch, probe):
    node, description, commands, _ = _ik_rate_on_topic(launch, probe)
    del commands[:-1]  # the gap is measured from the last command before the switch
    description.publish(String(data=serial_urdf(100)))  # at max_chain_joints
    assert probe.spin_until(lambda: commands and len(commands[-1].name) == 100, 30.0)
    probe.spin_for(0.5)
    assert list(commands[-1].name) == [f'j{i}' for i in range(100)]
    # the old model's zero commands kept going out while the new one was built
    assert largest_gap(commands) < 1.0, largest_gap(commands)  # the swap itself, not a build
    assert node.alive()


def test_a_new_model_is_compiled_off_the_executor(launch, probe, tmp_path):
    """With an empty kernel cache, a 20-joint model from the topic has its Jacobian and its
    twist period compiled by numba (several seconds) on the model's worker thread: the old
    model's commands keep going out, and the log says the new period is compiled."""
    node, description, commands, _ = _ik_rate_on_topic(
        launch, probe, env={'MANIPULATOR_KINEMATICS_CACHE': str(tmp_path)}
    )
    del commands[:-1]
    description.publish(String(data=serial_urdf(20)))
    assert probe.spin_until(lambda: commands and len(commands[-1].name) == 20, 60.0)
    assert largest_gap(commands) < 1.0, largest_gap(commands)
    assert any(tmp_path.glob('kernels/jacobian_*.py'))  # compiled, not found in a cache
    assert any(tmp_path.glob('kernels/period_*.py'))  # and the twist period too
    assert node.output().count('control period: compiled by numba') >= 1, node.output()
    assert node.alive()


# ------------------------------------------------------------------ case 2: paths and files
def test_topic_takes_xml_only_and_never_opens_a_path(launch, probe, tmp_path):
    fifo = tmp_path / 'fifo'
    os.mkfifo(fifo)
    node, description, commands, diagnostics = _ik_rate_on_topic(launch, probe)
    existing = urdf_path('panda')
    for text in (str(fifo), existing, '/no/such/file', '/dev/zero'):
        commands.clear()
        diagnostics.clear()
        description.publish(String(data=text))
        probe.spin_for(1.5)
        assert node.alive()
        assert len(commands) > 50 and largest_gap(commands) < 0.25, (text, largest_gap(commands))
        said = diagnostic_text(diagnostics, 'ik_rate_node')
        # the same words for a path that exists and one that does not
        assert 'robot_description topic is not URDF XML (it does not start with <)' in said, said
        assert 'panda' not in said and 'No such file' not in said
    assert commands[-1].name[0] == 'shoulder_pan_joint'  # still the UR5e
    assert rss_mb(node.proc.pid) < 400


@pytest.mark.parametrize('what', ['fifo', 'dev_zero', 'directory', 'over_the_cap', 'param_path'])
def test_urdf_path_must_be_a_regular_file_under_the_cap(launch, tmp_path, what):
    fifo = tmp_path / 'fifo'
    os.mkfifo(fifo)
    params, text = {
        'fifo': ({'urdf_path': str(fifo)}, f"URDF file '{fifo}' is not a regular file"),
        'dev_zero': ({'urdf_path': '/dev/zero'}, "URDF file '/dev/zero' is not a regular file"),
        'directory': ({'urdf_path': str(tmp_path)}, 'is not a regular file'),
        'over_the_cap': (
            {'urdf_path': urdf_path('ur5e'), 'max_description_bytes': 1000},
            'more than max_description_bytes 1000',
        ),
        'param_path': (
            {'robot_description': urdf_path('ur5e')},
            'parameter robot_description is not URDF XML',
        ),
    }[what]
    start = time.monotonic()
    node = launch('jacobian_node', params=params)
    assert_one_line_refusal(node, text)
    assert time.monotonic() - start < 20.0


# ------------------------------------------------------------------ case 3: floods
def _flood(launch, names, seconds, chain):
    return launch(
        'flood',
        command=[
            sys.executable,
            str(TEST / 'flood_joint_states.py'),
            '--seconds',
            str(seconds),
            '--names',
            str(names),
            '--chain',
            ','.join(chain.variable_names),
        ],
        ros_args=False,
    )


@pytest.mark.parametrize('names', [6, 100_000])
def test_joint_state_flood_does_not_starve_the_control_loop(launch, probe, names):
    chain = mk.chain_from_urdf(urdf_path('ur5e'))
    node = launch('ik_rate_node', params={'urdf_path': urdf_path('ur5e'), 'rate': 100.0})
    commands = probe.subscribe(JointState, '/ik_rate_node/joint_command')
    assert probe.spin_until(lambda: len(commands) > 20, 20.0)
    flood = _flood(launch, names, 5.0, chain)
    assert probe.spin_until(lambda: 'flooding' in flood.output(), 30.0)
    commands.clear()
    probe.spin_for(4.0)
    during = list(commands)
    flood.wait(30.0)
    sent = int(flood.output().split('sent ')[-1])
    assert sent > (20_000 if names == 6 else 300), sent
    # what latest-only input promises: the control loop keeps running with a bounded gap. How
    # many of the 400 periods it makes depends on the machine (the flood takes a core, and each
    # 2.4 MB message is copied once to be refused): it keeps at least three in eight
    assert len(during) > 150, len(during)
    assert largest_gap(during) < 0.25, largest_gap(during)
    assert node.alive()


def test_flood_of_huge_joint_states_keeps_jacobian_memory_bounded(launch, probe):
    chain = mk.chain_from_urdf(urdf_path('ur5e'))
    node = launch('jacobian_node', params={'urdf_path': urdf_path('ur5e')})
    jacobian = probe.subscribe(Float64MultiArray, '/jacobian_node/jacobian')
    diagnostics = probe.subscribe(DiagnosticArray, '/diagnostics')
    pub = probe.publisher(JointState, 'joint_states')
    probe.wait_for_subscribers(pub)
    q = JointState(name=list(chain.variable_names), position=[0.3] * 6)
    assert probe.spin_until(lambda: pub.publish(q) or len(jacobian) > 0, 20.0)
    before = rss_mb(node.proc.pid)
    flood = _flood(launch, 100_000, 8.0, chain)  # 2.4 MB per message
    assert probe.spin_until(lambda: 'flooding' in flood.output(), 30.0)
    peak = before
    while flood.alive():
        probe.spin_for(0.2)
        peak = max(peak, rss_mb(node.proc.pid))
    assert int(flood.output().split('sent ')[-1]) > 500
    assert peak - before < 150.0, (before, peak)
    assert 'max_joint_state_names' in diagnostic_text(diagnostics, 'jacobian_node')
    # fresh joint states are answered at once after the flood, not from a backlog
    probe.spin_for(0.5)
    jacobian.clear()
    q7 = np.array([0.5, -1.0, 1.2, -0.7, 0.9, 0.4])
    q.position = q7.tolist()
    start = time.monotonic()
    assert probe.spin_until(lambda: pub.publish(q) or len(jacobian) > 0, 3.0)
    assert time.monotonic() - start < 3.0
    J = np.array(jacobian[-1].data).reshape(6, 6)
    np.testing.assert_allclose(J, mk.jacobian_finite_difference(chain, q7), atol=1e-7)


# ------------------------------------------------------------------ case 4: overflowing wrench
def test_overflowing_finite_wrench_gives_zero_external_wrench(launch, probe):
    node = launch('wrench_node', params={'urdf_path': urdf_path('planar3')})
    chain = mk.chain_from_urdf(urdf_path('planar3'))
    torques = probe.subscribe(JointState, '/wrench_node/joint_torques')
    diagnostics = probe.subscribe(DiagnosticArray, '/diagnostics')
    js = probe.publisher(JointState, 'joint_states')
    wrench = probe.publisher(WrenchStamped, '/wrench_node/wrench')
    probe.wait_for_subscribers(js)
    probe.wait_for_subscribers(wrench)
    q = JointState(name=list(chain.variable_names), position=[0.4, -0.9, 1.3])
    assert probe.spin_until(lambda: js.publish(q) or len(torques) > 0, 20.0)
    wrench.publish(wrench_stamped([3.0, -2.0, 0, 0, 0, 0.7], 'tool0'))
    assert probe.spin_until(lambda: js.publish(q) or (torques and any(torques[-1].effort)), 5.0)
    wrench.publish(wrench_stamped([1.7e308] * 6, 'tool0'))
    probe.spin_for(0.3)  # outputs for joint states sent before it may still arrive
    torques.clear()
    end = time.monotonic() + 2.0
    sent = 0
    while time.monotonic() < end:
        wrench.publish(wrench_stamped([1.7e308] * 6, 'tool0'))
        probe.spin_for(0.05)
        js.publish(q)
        sent += 1
        probe.spin_for(0.05)
    assert len(torques) >= sent // 2, (len(torques), sent)
    for m in torques:
        assert list(m.effort) == [0.0, 0.0, 0.0], (list(m.effort), node.output())
    assert probe.spin_until(
        lambda: 'wrench_overflow' in diagnostic_text(diagnostics, 'wrench_node'), 3.0
    )
    assert node.alive()


# ------------------------------------------------------------------ case 5: far-future stamp
def test_far_future_stamp_does_not_silence_max_rate(launch, probe):
    node = launch('jacobian_node', params={'urdf_path': urdf_path('planar3'), 'max_rate': 50.0})
    chain = mk.chain_from_urdf(urdf_path('planar3'))
    jacobian = probe.subscribe(Float64MultiArray, '/jacobian_node/jacobian')
    diagnostics = probe.subscribe(DiagnosticArray, '/diagnostics')
    js = probe.publisher(JointState, 'joint_states')
    probe.wait_for_subscribers(js)
    t = [1000.0]

    def send(sec=None):
        t[0] += 0.05  # 20 Hz: every one is under max_rate
        msg = JointState(name=list(chain.variable_names), position=[0.1, 0.2, 0.3])
        s = t[0] if sec is None else sec
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(s), int((s % 1) * 1e9)
        js.publish(msg)
        probe.spin_for(0.05)

    assert probe.spin_until(lambda: send() or len(jacobian) > 0, 20.0)
    send(sec=2_000_000_000)  # 2033
    jacobian.clear()
    for _ in range(20):
        send()
    assert len(jacobian) >= 15, len(jacobian)
    assert probe.spin_until(
        lambda: (
            'rate_reset' in diagnostic_text(diagnostics, 'jacobian_node')
            or 'clock reset' in diagnostic_text(diagnostics, 'jacobian_node')
        ),
        3.0,
    )
    assert node.alive()


# ------------------------------------------------------------------ case 7: velocity limits
def _drive_ik(launch, probe, tmp_path, text, q):
    chain = mk.chain_from_urdf(text)
    node = launch(
        'ik_rate_node',
        params={
            'urdf_path': write(tmp_path, 'arm.urdf', text),
            'task_mask': [True, True, False, False, False, True],
            'solver': 'pinv',
        },
    )
    cmd = probe.subscribe(Float64MultiArray, '/ik_rate_node/joint_velocity_cmd')
    js = probe.publisher(JointState, 'joint_states')
    tw = probe.publisher(TwistStamped, '/ik_rate_node/twist_cmd')
    probe.wait_for_subscribers(js)
    probe.wait_for_subscribers(tw)
    state = JointState(name=list(chain.variable_names), position=list(q))
    assert probe.spin_until(lambda: js.publish(state) or len(cmd) > 0, 20.0), node.output()
    cmd.clear()
    for _ in range(100):  # 50 m/s along x and y
        js.publish(state)
        tw.publish(twist_stamped([50.0, 50.0, 0, 0, 0, 0]))
        probe.spin_for(0.01)
    moving = [np.array(m.data) for m in cmd if np.any(np.array(m.data) != 0.0)]
    return node, chain, cmd, moving


def test_zero_velocity_limit_is_a_locked_joint(launch, probe, tmp_path):
    node, chain, cmd, moving = _drive_ik(
        launch, probe, tmp_path, planar_urdf(velocity2='0'), [0.3, 0.8, 0.6]
    )
    assert chain.velocity_limits[1] == 0.0
    assert len(cmd) > 30
    for m in cmd:
        assert abs(m.data[1]) == 0.0 and abs(m.data[0]) <= 10.0 and abs(m.data[2]) <= 1.0
    assert 'velocity limit 0 in the URDF: joint(s) j2 will not move' in node.output()


def test_mimic_joint_velocity_limit_bounds_its_leader(launch, probe, tmp_path):
    # j3 follows j2 five times over; j3's own limit is 2 rad/s, so j2 may move 0.4 rad/s at most
    text = planar_urdf(
        velocity2='1.0', velocity3='2.0', j3_extra='<mimic joint="j2" multiplier="5" offset="0"/>'
    )
    node, chain, cmd, moving = _drive_ik(launch, probe, tmp_path, text, [0.3, 0.2])
    assert chain.variable_names == ('j1', 'j2')
    assert len(moving) > 30
    for v in moving:
        assert abs(v[1]) <= 2.0 / 5.0 + 1e-9 and abs(5.0 * v[1]) <= 2.0 + 1e-9, v
    assert max(abs(v[1]) for v in moving) > 0.3  # the bound is reached, not avoided


# ------------------------------------------------------------------ case 8: wrench_node ranges
@pytest.mark.parametrize(
    'params,text',
    [
        ({'wrench_timeout': 1e9}, 'wrench_timeout out of range Min: 0.001, Max: 10.0'),
        (
            {'gravity': [0.0, 0.0, -1e300]},
            "parameter 'gravity': the norm of [0.0, 0.0, -1e+300] is above 30.0 m/s^2",
        ),
    ],
)
def test_absurd_wrench_node_parameters_refused_at_start(launch, params, text):
    node = launch('wrench_node', params={'urdf_path': urdf_path('planar3'), **params})
    assert_one_line_refusal(node, text)


def test_absurd_wrench_node_parameters_refused_at_run_time(launch, probe):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    launch('wrench_node', params={'urdf_path': urdf_path('planar3')})
    client = probe.node.create_client(SetParameters, '/wrench_node/set_parameters')
    assert client.wait_for_service(timeout_sec=20.0)
    for name, value in (
        ('wrench_timeout', 1e9),
        ('gravity', [0.0, 0.0, -1e300]),
        ('wrench_timeout', 2.0),
        ('gravity', [0.0, 0.0, -9.81]),
    ):
        parameter = Parameter(name, value=value).to_parameter_msg()
        request = SetParameters.Request(parameters=[parameter])
        future = client.call_async(request)
        assert probe.spin_until(future.done, 10.0)
        ok = future.result().results[0].successful
        assert ok == (value in (2.0, [0.0, 0.0, -9.81])), (name, value, future.result())


# ------------------------------------------------------------------ cases 9, 10: bad models
@pytest.mark.parametrize(
    'what,text',
    [
        ('fixed_origin', "joint 'tool_joint': <origin> is not finite; refused"),
        ('mimic_multiplier', "joint 'j3' mimic multiplier is nan, not finite; refused"),
    ],
)
def test_non_finite_model_is_refused_at_start(launch, tmp_path, what, text):
    urdf = (
        planar_urdf(origin_tool='0.3 nan 0')
        if what == 'fixed_origin'
        else planar_urdf(j3_extra='<mimic joint="j2" multiplier="nan"/>')
    )
    node = launch('jacobian_node', params={'urdf_path': write(tmp_path, 'nan.urdf', urdf)})
    assert_one_line_refusal(node, text)


def test_1500_mimic_joints_refused_in_one_line(launch, tmp_path):
    path = write(tmp_path, 'mimic1500.urdf', serial_urdf(1500, mimic_previous=True))
    node = launch('jacobian_node', params={'urdf_path': path, 'max_urdf_links': 2000})
    assert_one_line_refusal(node, '1500 moving joints, more than max_chain_joints 100')


def test_deep_mimic_chain_within_raised_caps_runs(launch, probe, tmp_path):
    # 150 joints, each mimicking the one before: one variable, J = sum of the joint columns
    from manipulator_kinematics.model.urdf_input import ModelCaps

    text = serial_urdf(150, mimic_previous=True)
    chain = mk.chain_from_urdf(text, caps=ModelCaps(max_chain_joints=150))
    node = launch(
        'jacobian_node',
        params={'urdf_path': write(tmp_path, 'm.urdf', text), 'max_chain_joints': 150},
    )
    jacobian = probe.subscribe(Float64MultiArray, '/jacobian_node/jacobian')
    js = probe.publisher(JointState, 'joint_states')
    probe.wait_for_subscribers(js, timeout=30.0)
    state = JointState(name=['j0'], position=[0.01])
    assert probe.spin_until(lambda: js.publish(state) or len(jacobian) > 0, 20.0), node.output()
    J = np.array(jacobian[-1].data).reshape(6, 1)
    J_fd = mk.jacobian_finite_difference(chain, np.array([0.01]))
    np.testing.assert_allclose(J, J_fd, atol=1e-6)


# ------------------------------------------------------------------ case 11: best-effort publisher
@pytest.mark.parametrize('node_name', ['jacobian_node', 'ik_rate_node'])
def test_best_effort_joint_state_publisher_is_heard(launch, probe, node_name):
    chain = mk.chain_from_urdf(urdf_path('ur5e'))
    launch(node_name, params={'urdf_path': urdf_path('ur5e')})
    js = probe.publisher(JointState, 'joint_states', qos_profile_sensor_data)
    probe.wait_for_subscribers(js)
    q = np.array([0.2, -1.2, 1.5, -1.6, -1.4, 0.3])
    state = JointState(name=list(chain.variable_names), position=q.tolist())
    if node_name == 'jacobian_node':
        out = probe.subscribe(Float64MultiArray, '/jacobian_node/jacobian')
        assert probe.spin_until(lambda: js.publish(state) or len(out) > 0, 10.0)
        J = np.array(out[-1].data).reshape(6, 6)
        np.testing.assert_allclose(J, mk.jacobian_finite_difference(chain, q), atol=1e-7)
    else:
        out = probe.subscribe(JointState, '/ik_rate_node/joint_command')
        assert probe.spin_until(
            lambda: js.publish(state) or (out and len(out[-1].position) == 6), 10.0
        )
        np.testing.assert_allclose(out[-1].position, q, atol=1e-12)  # q + 0 * dt
    # a reliable publisher is heard as well
    rel = probe.publisher(
        JointState,
        'joint_states',
        QoSProfile(
            depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
        ),
    )
    probe.wait_for_subscribers(rel)
    out.clear()
    assert probe.spin_until(lambda: rel.publish(state) or len(out) > 0, 10.0)


# ------------------------------------------------------------------ callback errors
def _faulty(launch, kind, params):
    return launch(
        f'faulty_{kind}',
        command=[sys.executable, str(TEST / 'faulty_node.py'), kind],
        params=params,
    )


def test_callback_error_in_ik_rate_node_sends_zero_and_exits_nonzero(launch, probe):
    chain = mk.chain_from_urdf(urdf_path('ur5e'))
    node = _faulty(launch, 'ik_rate', {'urdf_path': urdf_path('ur5e')})
    cmd = probe.subscribe(Float64MultiArray, '/ik_rate_node/joint_velocity_cmd')
    js = probe.publisher(JointState, 'joint_states')
    tw = probe.publisher(TwistStamped, '/ik_rate_node/twist_cmd')
    probe.wait_for_subscribers(js)
    probe.wait_for_subscribers(tw)
    state = JointState(name=list(chain.variable_names), position=[0.2, -1.2, 1.5, -1.6, -1.4, 0.3])
    slow = twist_stamped([0.05, 0, 0, 0, 0, 0])
    assert probe.spin_until(
        lambda: js.publish(state) or tw.publish(slow) or (cmd and any(cmd[-1].data)), 20.0
    )
    tw.publish(twist_stamped([POISON, 0, 0, 0, 0, 0]))
    assert probe.spin_until(
        lambda: (
            not node.alive()
            or js.publish(state)
            or tw.publish(twist_stamped([POISON, 0, 0, 0, 0, 0]))
        ),
        10.0,
    )
    probe.spin_for(0.5)
    assert node.wait(10.0) == 2
    assert list(cmd[-1].data) == [0.0] * 6
    out = node.output()
    assert "callback failed: RuntimeError('injected fault') at faulty_node.py" in out, out
    assert 'safe command sent; exiting with code 2' in out


def test_callback_error_in_wrench_node_drops_the_wrench_and_exits_nonzero(launch, probe):
    chain = mk.chain_from_urdf(urdf_path('planar3'))
    node = _faulty(launch, 'wrench', {'urdf_path': urdf_path('planar3')})
    torques = probe.subscribe(JointState, '/wrench_node/joint_torques')
    js = probe.publisher(JointState, 'joint_states')
    wrench = probe.publisher(WrenchStamped, '/wrench_node/wrench')
    probe.wait_for_subscribers(js)
    probe.wait_for_subscribers(wrench)
    state = JointState(name=list(chain.variable_names), position=[0.4, -0.9, 1.3])
    push = wrench_stamped([3.0, 1, 0, 0, 0, 0])
    assert probe.spin_until(
        lambda: js.publish(state) or wrench.publish(push) or (torques and any(torques[-1].effort)),
        20.0,
    )
    wrench.publish(wrench_stamped([POISON, 0, 0, 0, 0, 0]))
    assert probe.spin_until(lambda: not node.alive(), 10.0)
    probe.spin_for(0.5)
    assert node.wait(10.0) == 2
    assert list(torques[-1].effort) == [0.0, 0.0, 0.0]
    assert 'safe command sent; exiting with code 2' in node.output()


def test_callback_error_in_jacobian_node_exits_nonzero(launch, probe):
    chain = mk.chain_from_urdf(urdf_path('planar3'))
    node = _faulty(launch, 'jacobian', {'urdf_path': urdf_path('planar3')})
    js = probe.publisher(JointState, 'joint_states')
    probe.wait_for_subscribers(js)
    state = JointState(name=list(chain.variable_names), position=[POISON, 0.2, 0.3])
    assert probe.spin_until(lambda: not node.alive() or js.publish(state), 20.0)
    assert node.wait(10.0) == 2
    out = node.output()
    assert "callback failed: RuntimeError('injected fault')" in out and 'Traceback' not in out
