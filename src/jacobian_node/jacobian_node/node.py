"""jacobian_node: for every sensor_msgs/JointState, the Jacobian and what people read off it.

Subscribes ``joint_states``; publishes ``~/jacobian``, ``~/pose``, ``~/twist``,
``~/manipulability``, ``~/singular_values``, ``~/ellipsoids`` and ``/diagnostics``.
See README.md for the topic and parameter tables and layout.py for the Jacobian layout.
"""
import math

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import MarkerArray

from manipulator_kinematics import forward_kinematics
from manipulator_kinematics.codegen import FastJacobian
from manipulator_kinematics.singularity import rank_tolerance
from manipulator_kinematics.spatial import quaternion_from_rotation
from manipulator_node_common.diagnostics import ERROR, OK, WARN, ProblemReporter
from manipulator_node_common.joint_state_input import JointStateInput, stamp_seconds
from manipulator_node_common.node_main import main_for
from manipulator_node_common.parameters import ParameterSet
from manipulator_node_common.robot_model import RobotModelSource, check_frame, declare_model_parameters

from .ellipsoids import ellipsoid_axes, ellipsoid_marker
from .layout import JacobianLayout


class JacobianNode(Node):
    NODE_NAME = 'jacobian_node'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        p = self.params = ParameterSet(self)
        declare_model_parameters(p)
        p.declare('reference_frame', 'base', "Axes the Jacobian and twist are expressed in: 'base' "
                  "(base_link), 'tip' (tip_link) or any link of the chain. The reference point is "
                  'always the tip plus tcp_offset.', read_only=True)
        p.declare('singularity_warn_threshold', 100.0, 'Condition number above which /diagnostics '
                  'reports WARN (near a singularity).', low=1.0)
        p.declare('publish_ellipsoids', True, 'Publish ~/ellipsoids (velocity and force '
                  'manipulability ellipsoids, linear part) for RViz.')
        p.declare('ellipsoid_max_axis', 1.0, 'Cap (m) on a drawn ellipsoid semi-axis (the force '
                  'ellipsoid is unbounded at a singularity).', low=1e-3)
        p.declare('max_rate', 0.0, 'Most outputs per second (Hz, by joint-state stamp); 0: one '
                  'output set per accepted joint state.', low=0.0, high=100000.0)
        qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_jacobian = self.create_publisher(Float64MultiArray, '~/jacobian', qos)
        self.pub_pose = self.create_publisher(PoseStamped, '~/pose', qos)
        self.pub_twist = self.create_publisher(TwistStamped, '~/twist', qos)
        self.pub_w = self.create_publisher(Float64, '~/manipulability', qos)
        self.pub_sv = self.create_publisher(Float64MultiArray, '~/singular_values', qos)
        self.pub_ellipsoids = self.create_publisher(MarkerArray, '~/ellipsoids', 10)
        self.reporter = ProblemReporter(self)
        self.reporter.set_status(ERROR, 'no robot model yet')
        self.chain = None
        self._last_output_stamp = -math.inf
        self.joint_input = JointStateInput(self, self.reporter, self._on_joint_state)
        self.model = RobotModelSource(self, p, self.reporter, self._on_model)

    # ------------------------------------------------------------------ model
    def _on_model(self, chain):
        check_frame(chain, self.params, 'reference_frame')
        frame = self.params['reference_frame']
        self.chain = chain
        self.fast = FastJacobian(chain)
        self.tcp = np.array(self.params['tcp_offset'], dtype=float)
        self._tcp_list = tuple(float(x) for x in self.tcp)
        self.frame_name = {'base': chain.base_link, 'tip': chain.tip_link}.get(frame, frame)
        self.layout = JacobianLayout(self.frame_name, chain.tip_link, tuple(self.tcp), chain.variable_names)
        self._jacobian_msg = Float64MultiArray()
        n = chain.dof
        self._jacobian_msg.layout.dim = [
            MultiArrayDimension(label=self.layout.row_label(), size=6, stride=6 * n),
            MultiArrayDimension(label=self.layout.col_label(), size=n, stride=n)]
        self._sv_layout = [MultiArrayDimension(label='singular_values', size=min(6, n), stride=min(6, n))]
        self.joint_input.set_chain(chain)
        self.reporter.set_status(OK, 'model loaded, waiting for joint states')

    # ------------------------------------------------------------------ per joint state
    def _on_joint_state(self, msg, merger):
        stamp_s = stamp_seconds(msg.header.stamp)
        max_rate = self.params['max_rate']
        if max_rate > 0.0 and stamp_s and stamp_s - self._last_output_stamp < 1.0 / max_rate:
            return
        self._last_output_stamp = stamp_s
        chain = self.chain
        q = merger.positions.copy()
        J_base, R_tip, point = self.fast(q, self._tcp_list)
        if self.frame_name == chain.base_link:
            J = J_base
        else:
            R = R_tip if self.frame_name == chain.tip_link else \
                forward_kinematics(chain, q).frame(self.frame_name)[:3, :3]
            J = np.vstack((R.T @ J_base[:3], R.T @ J_base[3:]))
        s = np.linalg.svd(J_base, compute_uv=False)
        w = float(np.prod(s))
        tol = rank_tolerance(J_base, s)
        rank = int(np.sum(s > tol))
        cond = float(s[0] / s[-1]) if s[-1] > tol else math.inf
        if not (np.all(np.isfinite(J)) and math.isfinite(w)):
            self.reporter.problem('non_finite', 'the Jacobian is not finite for joint positions '
                                  f'{q.tolist()}; nothing published')
            return
        header_stamp = msg.header.stamp

        jm = self._jacobian_msg
        jm.data = J.ravel().tolist()
        self.pub_jacobian.publish(jm)

        pose = PoseStamped()
        pose.header.stamp = header_stamp
        pose.header.frame_id = chain.base_link
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in point)
        qx, qy, qz, qw = quaternion_from_rotation(R_tip)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = float(qx), float(qy), float(qz), float(qw)
        self.pub_pose.publish(pose)

        v = J @ merger.velocities if merger.has_velocities() else None
        if v is not None and not np.all(np.isfinite(v)):
            self.reporter.problem('non_finite', 'the twist J q_dot overflows for joint velocities '
                                  f'{merger.velocities.tolist()}; no twist published')
            v = None
        if v is not None:
            tw = TwistStamped()
            tw.header.stamp = header_stamp
            tw.header.frame_id = self.frame_name
            tw.twist.linear.x, tw.twist.linear.y, tw.twist.linear.z = (float(x) for x in v[:3])
            tw.twist.angular.x, tw.twist.angular.y, tw.twist.angular.z = (float(x) for x in v[3:])
            self.pub_twist.publish(tw)

        self.pub_w.publish(Float64(data=w))
        self.pub_sv.publish(Float64MultiArray(data=s.tolist(), layout=self._sv_layout_msg()))

        if self.params['publish_ellipsoids']:
            self._publish_ellipsoids(header_stamp, point, J_base[:3])

        level = WARN if cond > self.params['singularity_warn_threshold'] else OK
        text = ('near a singularity: condition number %.4g above %.4g' %
                (cond, self.params['singularity_warn_threshold'])) if level == WARN else 'ok'
        self.reporter.set_status(level, text, {
            'singular_values': ' '.join(f'{x:.6g}' for x in s), 'manipulability': f'{w:.6g}',
            'condition_number': f'{cond:.6g}', 'rank': str(rank),
            'joint_states_accepted': str(self.joint_input.accepted),
            'joint_states_refused': str(self.joint_input.refused)})

    def _sv_layout_msg(self):
        from std_msgs.msg import MultiArrayLayout
        return MultiArrayLayout(dim=self._sv_layout)

    def _publish_ellipsoids(self, stamp, point, J_linear):
        U, sigma = ellipsoid_axes(J_linear)
        cap = self.params['ellipsoid_max_axis']
        with np.errstate(divide='ignore'):
            force_axes = np.where(sigma > 1e-9, 1.0 / np.maximum(sigma, 1e-300), cap)
        base = self.chain.base_link
        arr = MarkerArray(markers=[
            ellipsoid_marker('velocity_ellipsoid', 0, base, stamp, point, U, sigma, (0.1, 0.6, 1.0, 0.4), cap),
            ellipsoid_marker('force_ellipsoid', 1, base, stamp, point, U, force_axes, (1.0, 0.4, 0.1, 0.4), cap)])
        self.pub_ellipsoids.publish(arr)


main = main_for(JacobianNode)
