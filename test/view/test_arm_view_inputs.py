"""arm_view against bad input, without a browser: the model from the robot_description topic,
then a broken description, malformed joint states and markers it cannot draw. It keeps
running, names each problem in its log and on /diagnostics, and publishes no command."""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from ros_harness import LATCHED, urdf_path
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from .viewing import start_view


def test_bad_input_is_named_and_never_moves_the_arm(probe):
    description = probe.publisher(String, '/robot_description', LATCHED)
    description.publish(String(data=open(urdf_path('ur5e')).read()))
    twists = probe.subscribe(TwistStamped, '/ik_rate_node/twist_cmd')
    jogs = probe.subscribe(JointState, '/ik_rate_node/joint_jog')
    diagnostics = probe.subscribe(DiagnosticArray, '/diagnostics')
    view, url = start_view()
    try:
        assert probe.spin_until(
            lambda: 'robot model from topic robot_description' in view.output(), 60.0
        ), view.output()[-2000:]
        states = probe.publisher(JointState, '/joint_states')
        scene = probe.publisher(MarkerArray, '/ik_rate_node/scene_state')
        probe.wait_for_subscribers(states)
        probe.wait_for_subscribers(scene)
        marker = Marker(type=Marker.CUBE, ns='obstacle', id=1)
        marker.header.frame_id = 'no_such_link'
        marker.scale.x = marker.scale.y = marker.scale.z = 0.1
        marker.pose.orientation.w = 1.0
        description.publish(String(data='<robot name="broken"><link name="a"/>'))
        wanted = ('non-finite positions', '2 names and 1 positions', 'no_such_link')
        wanted += ('invalid_model',)
        sent = [-math.inf]

        def named():
            # the bad messages again every 0.5 s until the view has named them all: a
            # best-effort message sent while the view's side of the match is still being
            # discovered is lost, and losing one is not what this test is about
            if time.monotonic() - sent[0] > 0.5:
                sent[0] = time.monotonic()
                states.publish(JointState(name=['shoulder_pan_joint'], position=[math.nan]))
                states.publish(
                    JointState(name=['shoulder_pan_joint', 'elbow_joint'], position=[0.1])
                )
                scene.publish(MarkerArray(markers=[marker]))
            return all(w in view.output() for w in wanted)

        assert probe.spin_until(named, 30.0), view.output()[-3000:]
        assert probe.spin_until(
            lambda: any(
                s.name.endswith('arm_view') and s.level[0] > 0
                for d in diagnostics
                for s in d.status
            ),
            15.0,
        ), 'no arm_view problem on /diagnostics'
        probe.spin_for(1.0)
        assert view.alive(), view.output()[-3000:]
        assert not twists and not jogs, 'an idle view published a command'
    finally:
        code = view.stop()
    assert code == 0, view.output()[-2000:]
