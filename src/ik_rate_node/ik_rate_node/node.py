"""ik_rate_node: twist, jog and pose commands of the control point to joint velocity commands a
real arm can follow.

Subscribes ``joint_states``, ``~/twist_cmd`` (TwistStamped), ``~/joint_jog`` (JointState: names
and velocities) and ``~/target_pose`` (PoseStamped); serves ``~/pause`` (std_srvs/SetBool);
publishes, at ``rate`` Hz, ``~/joint_velocity_cmd`` (Float64MultiArray, command_joints order),
``~/joint_command`` (JointState), ``~/joint_trajectory`` (when command_out_type is
joint_trajectory), ``~/status`` (Int8, manipulator_kinematics.servo.status.Status),
``~/collision_distance`` (Float64, m, while collisions are checked), ``~/scene_state``
(MarkerArray, transient local: the scene in force) and /diagnostics; subscribes ``~/scene``
(MarkerArray: the scene at run time, manipulator_node_common.scene_markers). The callbacks
only store the latest input; one timer runs manipulator_kinematics.servo.pipeline (policy,
collision limit, solver, limiter), where all the math is.
"""

from array import array
import math
import time

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, Int8
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import MarkerArray

from manipulator_kinematics import FrameError
from manipulator_kinematics.collision.geometry import HAVE_COAL, NO_COAL
from manipulator_kinematics.kernels import ChainKernels, loops
from manipulator_kinematics.model.scene import Scene, SceneError, load_scene
from manipulator_kinematics.servo.commands import JogCommand, PoseCommand, TwistCommand
from manipulator_kinematics.servo.joint_limits import FIELD_NAMES, limits_from, settings_for
from manipulator_kinematics.servo.pipeline import MotionPipeline
from manipulator_kinematics.servo.settings import MotionSettings
from manipulator_kinematics.servo.status import Status
from manipulator_node_common.checked_input import create_checked_subscription
from manipulator_node_common.collision_geometry import collision_checker_for
from manipulator_node_common.compute_time import ComputeTimeMonitor
from manipulator_node_common.diagnostics import ERROR, OK, WARN, ProblemReporter
from manipulator_node_common.joint_state_input import JointStateInput
from manipulator_node_common.node_main import main_for
from manipulator_node_common.parameters import ParameterError, ParameterSet
from manipulator_node_common.robot_model import (
    ModelRejected,
    RobotModelSource,
    command_order,
    declare_model_parameters,
)
from manipulator_node_common.scene_markers import markers_from_scene, scene_update

from .parameters import IkRateNodeConfig

STATUS_LEVEL = {
    Status.OK: OK,
    Status.DECELERATE_SINGULARITY: WARN,
    Status.HALT_SINGULARITY: WARN,
    Status.JOINT_LIMIT: WARN,
    Status.VELOCITY_SCALED: OK,
    Status.COMMAND_TIMEOUT: OK,
    Status.INVALID_INPUT: ERROR,
    Status.NO_MODEL: ERROR,
    Status.PAUSED: OK,
    Status.TARGET_REACHED: OK,
    Status.ACCELERATION_LIMITED: OK,
    Status.DECELERATE_COLLISION: WARN,
    Status.HALT_COLLISION: WARN,
}


def _stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class IkRateNode(Node):
    NODE_NAME = 'ik_rate_node'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        p = self.params = ParameterSet(self)
        declare_model_parameters(p)
        p.declare_config(MotionSettings)
        p.declare_config(IkRateNodeConfig)
        try:
            self.settings = p.build(MotionSettings).check()
        except ValueError as e:
            raise ParameterError(str(e)) from None
        qos = QoSProfile(
            depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
        )
        self.pub_cmd = self.create_publisher(Float64MultiArray, '~/joint_velocity_cmd', qos)
        self.pub_js = self.create_publisher(JointState, '~/joint_command', qos)
        self.pub_traj = (
            self.create_publisher(JointTrajectory, '~/joint_trajectory', qos)
            if p['command_out_type'] == 'joint_trajectory'
            else None
        )
        self.pub_status = self.create_publisher(Int8, '~/status', qos)
        self._status_msg = Int8()
        self.reporter = ProblemReporter(self)
        self.reporter.set_status(ERROR, 'no robot model yet')
        self.chain = None
        self.pipeline = None
        self._declared_joints = set()
        self._warned = set()
        # the node clock's reading without an rclpy Time per call (the same rcl clock, so
        # use_sim_time holds): a Time costs more than the rest of the tick's Python
        self._clock_handle = self.get_clock().handle
        self._stamp_ns = None  # the tick's clock reading (ns), reused as the output stamp
        self.status = Status.NO_MODEL
        self._status_text = 'no robot model yet'
        self._status_source = self._status_values  # (one bound method, not one per period)
        self._paused = False  # ~/pause before the first model applies to it
        self.dt = 1.0 / p['rate']
        self.joint_input = JointStateInput(self, self.reporter, self._on_joint_state)
        for msg_type, topic, callback in (
            (TwistStamped, '~/twist_cmd', self._on_twist),
            (JointState, '~/joint_jog', self._on_jog),
            (PoseStamped, '~/target_pose', self._on_target_pose),
        ):
            create_checked_subscription(self, msg_type, topic, callback, qos, self.reporter)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.scene = Scene()
        self._collision_values = {}  # on /diagnostics: the collision geometry and pairs skipped
        self._collision_logged = None  # the last collision-geometry line logged
        self._backend_logged = None  # the last 'control period: ...' line logged
        if self.settings.collision.scene:
            try:
                self.scene = load_scene(self.settings.collision.scene)
            except SceneError as e:
                raise ParameterError(f"parameter 'scene': {e}") from None
        self.pub_distance = self.create_publisher(Float64, '~/collision_distance', qos)
        latched = QoSProfile(
            depth=1,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.pub_scene = self.create_publisher(MarkerArray, '~/scene_state', latched)
        self.pub_scene.publish(markers_from_scene(self.scene))
        create_checked_subscription(
            self, MarkerArray, '~/scene', self._on_scene, qos, self.reporter
        )
        self._distance_msg = Float64()
        self.model = RobotModelSource(
            self, p, self.reporter, self._on_model, prepare=self._prepare, with_description=True
        )
        p.on_change(self._on_parameters)
        self.compute_time = ComputeTimeMonitor(self.dt)
        self._tick_start_ns = None  # perf_counter_ns at the timer callback's start
        self._tick_cpu_ns = 0  # thread_time_ns at the same moment
        self.timer = self.create_timer(self.dt, self._tick)

    # ------------------------------------------------------------------ model and parameters
    def _prepare(self, chain):
        """On the model's worker thread (a model from the topic): the generated kernels and,
        with compiled_kernels, numba's machine code for them, the loops and the twist period
        (kernels.compiled.ChainKernels.compiled_twist_period), so that the
        executor, which keeps the old model's commands going out, never waits for a compile."""
        kernels = ChainKernels(chain)
        if self.settings.control.compiled_kernels:
            loops.compiled()
            kernels.compiled_jacobian()
            kernels.compiled_twist_period()  # (the pipeline's fused period; cached per chain)

    def _collision_checker(self, chain, description):
        """The chain's collision geometry and the scene, or None: without <collision> elements
        on the chain, and at the default check_collisions without coal (a check_collisions
        given true without coal refuses the model, naming coal). The allowed pairs are computed
        once per model; what is checked goes to the log (once per distinct line) and to
        /diagnostics."""
        if not HAVE_COAL and not self.params.given('check_collisions'):
            checker, summary, warn = None, f'{NO_COAL}: nothing is checked', True
        else:
            checker, summary = collision_checker_for(
                chain, description, self.scene, self.settings.collision.allowed_collision_pairs
            )
            warn = False
            if checker is None:
                summary = f'{summary}: nothing is checked'
        if summary != self._collision_logged:
            self._collision_logged = summary
            log = self.get_logger()
            (log.warning if warn else log.info)(summary)
        self._collision_values = {'collision_geometry': summary}
        return checker

    def _on_scene(self, msg):
        scene = scene_update(msg, self.scene, self.reporter)
        if scene is None:
            return
        self.scene = scene
        if self.pipeline is not None:
            self.pipeline.set_scene(scene)
        self.pub_scene.publish(markers_from_scene(scene))

    def _on_model(self, chain, description=None):
        checker = None
        if description and self.settings.collision.check_collisions:
            checker = self._collision_checker(chain, description)
        order, index = command_order(chain, self.params)
        new = [n for n in chain.variable_names if n not in self._declared_joints]
        try:
            self.params.declare_settings(settings_for(new))
        except ParameterError as e:
            raise ModelRejected(str(e)) from None
        self._declared_joints.update(new)
        self._warn_misspelled()
        try:
            chain.resolve_frame(self.settings.policy.command_frame or chain.base_link)
            limits = limits_from(chain, self.params.values, self.settings.control.velocity_scale)
            if self.pipeline is None:
                self.pipeline = MotionPipeline(
                    chain,
                    self.settings,
                    limits,
                    self.dt,
                    tuple(self.params['tcp_offset']),
                    collision_checker=checker,
                )
                self.pipeline.pause(self._paused)
            else:
                self.pipeline.rebuild(chain, limits, keep_previous=True, collision_checker=checker)
        except FrameError as e:
            raise ModelRejected(f"parameter 'command_frame': {e}") from None
        except ValueError as e:
            raise ModelRejected(str(e)) from None
        self.chain = chain
        self.order, self.index = order, np.asarray(index, dtype=int)
        # (command_joints in the chain's order, the usual case: no reindexing per period)
        self._in_chain_order = bool(np.array_equal(self.index, np.arange(chain.dof)))
        # (filled from float64 arrays only: its setter then takes their bytes, without the
        # per-element checks ROS_PYTHON_CHECK_FIELDS=1 would make)
        self._cmd_msg = Float64MultiArray(check_fields=False)
        self._js_msg = JointState(name=list(order))
        self.joint_input.set_chain(chain)
        self._warn_limits(limits)
        backend = self.pipeline.backend
        if backend != self._backend_logged:
            self._backend_logged = backend
            self.get_logger().info(f'control period: {backend}')

    def _warn_misspelled(self):
        """A warning, once per name, for each given joint_limits.* key that is not a declared
        parameter (ROS would ignore it silently), naming the nearest valid one."""
        for name, near in self.params.undeclared_overrides('joint_limits.'):
            if name in self._warned:
                continue
            self._warned.add(name)
            hint = f"; did you mean '{near}'?" if near else ''
            self.get_logger().warning(
                f"ignored parameter '{name}': not a joint_limits parameter of this model "
                f'(joint_limits.<chain joint>.<{"|".join(FIELD_NAMES)}>){hint}'
            )

    def _warn_limits(self, limits):
        """Once per node: the joints without an acceleration (or an unused jerk) limit."""
        smoothing = self.settings.limiter.smoothing
        missing = limits.joints_without('acceleration')
        if missing and 'acceleration' not in self._warned:
            self._warned.add('acceleration')
            self.get_logger().warning(
                f'no acceleration limit for joints {list(missing)}: their commands are not '
                'ramped and may jump; set joint_limits.<joint>.has_acceleration_limits and '
                'max_acceleration' + ('' if smoothing != 'none' else ' and smoothing')
            )
        jerk_set = len(limits.joints_without('jerk')) < len(limits.names)
        if jerk_set and smoothing != 'ruckig' and 'jerk' not in self._warned:
            self._warned.add('jerk')
            self.get_logger().warning(
                "jerk limits are set but enforced only with smoothing: "
                f"ruckig (smoothing is '{smoothing}')"
            )

    def _on_parameters(self, changes):
        """Every change re-checked against the model, as at start-up; a refusal keeps all."""
        try:
            settings = self.params.build(MotionSettings).check()
        except ValueError as e:
            raise ParameterError(str(e)) from None
        if self.chain is not None:
            try:
                self.chain.resolve_frame(settings.policy.command_frame or self.chain.base_link)
            except FrameError as e:
                raise ParameterError(f"parameter 'command_frame': {e}") from None
            limits = limits_from(self.chain, self.params.values, settings.control.velocity_scale)
            self.pipeline.configure(settings, limits)
        self.settings = settings

    # ------------------------------------------------------------------ inputs (store only)
    def _now(self):
        return self._clock_handle.get_now().nanoseconds

    def _on_joint_state(self, msg, merger):
        if self.pipeline is not None:  # (it copies both)
            self.pipeline.joint_state(merger.positions, self._now(), merger.velocities)

    def _submit(self, command):
        """Hand a command to the pipeline; a refusal is named in the log and /diagnostics."""
        refusal = self.pipeline.submit(command, self._now())
        if refusal is not None:
            self.reporter.problem(refusal.kind.value, refusal.text)

    def _on_twist(self, msg):
        if self.pipeline is None:
            return
        t = msg.twist
        v = [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]
        if self.settings.policy.command_in_type == 'unitless' and any(
            abs(x) > 1.0 for x in v if math.isfinite(x)
        ):
            self.reporter.problem(
                'unitless_range', f'unitless twist command {v} outside -1..1; clipped', level=WARN
            )
        self._submit(TwistCommand(v, msg.header.frame_id, _stamp_ns(msg.header.stamp)))

    def _on_jog(self, msg):
        if self.pipeline is None:
            return
        self._submit(JogCommand(tuple(msg.name), tuple(msg.velocity), _stamp_ns(msg.header.stamp)))

    def _on_target_pose(self, msg):
        if self.pipeline is None:
            return
        p, o = msg.pose.position, msg.pose.orientation
        self._submit(PoseCommand((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), msg.header.frame_id))

    def _on_pause(self, request, response):
        self._paused = request.data
        if self.pipeline is not None:
            self.pipeline.pause(request.data)
        response.success = True
        response.message = 'paused: stopping' if request.data else 'resumed'
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ control loop
    def _tick(self):
        self._tick_start_ns = time.perf_counter_ns()
        self._tick_cpu_ns = time.thread_time_ns()
        if self.pipeline is None:
            self._publish_status(Status.NO_MODEL, 'no robot model yet')
            return
        now_ns = self._stamp_ns = self._clock_handle.get_now().nanoseconds
        out = self.pipeline.step(now_ns)
        self._publish(out.q_dot, out.status, out.text, out.q)
        if out.collision is not None:
            self._distance_msg.data = float(out.collision.distance)
            self.pub_distance.publish(self._distance_msg)

    def _publish(self, q_dot, status, text, q):
        """~/joint_velocity_cmd, ~/joint_command (and ~/joint_trajectory), ~/status. The messages
        are built once per model and refilled; ``text`` (a string or a callable) is formatted
        only when /diagnostics goes out."""
        cmd = self._cmd_msg
        cmd.data = (q_dot if self._in_chain_order else q_dot[self.index]).tobytes()
        velocity = cmd.data  # (the array('d') the setter made of the bytes)
        if self._tick_start_ns is not None:  # compute time: tick start to the command handed over
            cpu = time.thread_time_ns() - self._tick_cpu_ns
            self.compute_time.record(self._tick_start_ns, time.perf_counter_ns(), cpu)
            self._tick_start_ns = None
        self.pub_cmd.publish(cmd)
        # (the stamp of the messages after the command, built once it is out)
        ns = self._stamp_ns if self._stamp_ns is not None else self._now()
        stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)  # (rclpy's to_msg)
        self._stamp_ns = None
        js = self._js_msg
        js.header.stamp = stamp
        js.velocity = velocity
        if q is not None:
            q_next = q + q_dot * self.dt
            if not self._in_chain_order:
                q_next = q_next[self.index]
            position = array('d', q_next.tobytes())
            js.position = position
            if self.pub_traj is not None:
                traj = JointTrajectory(joint_names=list(self.order))
                traj.header.stamp = stamp
                point = JointTrajectoryPoint(positions=position, velocities=velocity)
                point.time_from_start = Duration(sec=0, nanosec=int(self.dt * 1e9))
                traj.points = [point]
                self.pub_traj.publish(traj)
        else:
            js.position = array('d')
        self.pub_js.publish(js)
        self._publish_status(status, text)

    def _publish_status(self, status, text):
        self.status, self._status_text = status, text
        sm = self._status_msg
        sm.data = int(status)
        self.pub_status.publish(sm)
        self.reporter.set_status_source(self._status_source)

    def _status_values(self):
        """(level, message, values) of the latest period, for /diagnostics when it goes out."""
        status, text = self.status, self._status_text
        name = Status(status).name
        return (
            STATUS_LEVEL[status],
            f'{name}: {text() if callable(text) else text}',
            {
                'status': name,
                **self.compute_time.summary(time.perf_counter_ns()),
                'compute_backend': self._backend_logged or '',
                **self._collision_values,
            },
        )

    def _publish_stop(self, status, reason, immediately=False):
        out = self.pipeline.stop(status, reason, immediately)
        self._publish(out.q_dot, out.status, out.text, out.q)
        return out

    def on_shutdown(self):
        """The deceleration to zero, period by period (at most shutdown_stop_timeout), so a
        forward controller neither holds the last velocity nor sees a jump; then a zero."""
        if self.pipeline is None:
            return
        deadline = time.monotonic() + self.params['shutdown_stop_timeout']
        while time.monotonic() < deadline:
            out = self._publish_stop(Status.COMMAND_TIMEOUT, 'shutting down')
            if not out.q_dot.any():
                return
            time.sleep(self.dt)
        self._publish_stop(Status.COMMAND_TIMEOUT, 'shutting down (stop timeout)', True)

    def on_callback_error(self, error):
        self.reporter.problem('internal_error', repr(error))
        if self.pipeline is not None:
            self._publish_stop(Status.INVALID_INPUT, f'internal error {error!r}')


main = main_for(IkRateNode)
