"""ik_rate_node's settings, declared once (see settings.py): each field is a ROS parameter.

:class:`MotionSettings` is the whole table of the motion pipeline (command policy, pose tracking,
solver and safety stages, limiter); the node declares it with ``ParameterSet.declare_config``
and builds it back with ``ParameterSet.build``. The joint limits ``joint_limits.<joint>.*`` are
declared per chain joint at model load (joint_limits.settings_for). Ranges are ones a robot can
live with: the timeouts are capped at 5 s (a longer one is not a live command), an all-false
task_mask is refused.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from ..control.nullspace import OBJECTIVES
from ..control.resolved_rate import ControllerConfig
from ..kinematics.solvers import SOLVERS, SolverConfig
from ..settings import config_from, nested, setting
from .collision_limit import CollisionSettings
from .limiter import SMOOTHING
from .limits import Floats

MOTION_SOLVERS = tuple(SOLVERS) + ('qp',)
MAX_TIMEOUT = 5.0  # s: no timeout longer than this is accepted


def _task_mask_check(value: Sequence[bool]) -> Optional[str]:
    if not any(bool(x) for x in value):
        return 'at least one twist component must be controlled (all are false)'
    return None


def _positive_entries(value: Sequence[float]) -> Optional[str]:
    if any((not math.isfinite(v)) or v <= 0 for v in value):
        return 'entries must be finite and > 0 (empty: all 1)'
    return None


@dataclass(frozen=True)
class PolicySettings:
    """What arrives: frames, units, staleness (command_policy)."""

    command_frame: str = setting(
        '',
        'Frame of a twist or target pose whose header.frame_id is '
        'empty: any frame of the chain (a URDF link name); empty: '
        'base_link. Checked against the model at start and at every '
        'change.',
    )
    command_in_type: str = setting(
        'speed_units',
        'speed_units: m/s and rad/s; unitless: -1..1 scaled by linear_scale and angular_scale.',
        choices=('speed_units', 'unitless'),
    )
    linear_scale: float = setting(
        0.2, 'Linear speed of a unitless 1.0.', unit='m/s', low=0.0, high=10.0
    )
    angular_scale: float = setting(
        0.5, 'Angular speed of a unitless 1.0.', unit='rad/s', low=0.0, high=20.0
    )
    command_timeout: float = setting(
        0.1,
        'Time (node clock) without a fresh twist, jog or the '
        'like before a stop; a nonzero header stamp older than '
        'this is stale too.',
        unit='s',
        low=1e-3,
        high=MAX_TIMEOUT,
    )
    joint_state_timeout: float = setting(
        0.1, 'Time without a joint state before a stop.', unit='s', low=1e-3, high=MAX_TIMEOUT
    )


@dataclass(frozen=True)
class PoseSettings:
    """~/target_pose: proportional law of the control point toward the pose."""

    pose_linear_gain: float = setting(
        2.0,
        'Target pose: linear velocity per metre of position error.',
        unit='1/s',
        low=0.0,
        high=100.0,
    )
    pose_angular_gain: float = setting(
        2.0,
        'Target pose: angular velocity per radian of orientation error.',
        unit='1/s',
        low=0.0,
        high=100.0,
    )
    pose_max_linear_speed: float = setting(
        0.1, 'Target pose: cap on the linear speed.', unit='m/s', low=0.0, high=10.0
    )
    pose_max_angular_speed: float = setting(
        0.5, 'Target pose: cap on the angular speed.', unit='rad/s', low=0.0, high=20.0
    )
    pose_position_tolerance: float = setting(
        5e-4, 'Target pose: reached within this distance.', unit='m', low=1e-6, high=1.0
    )
    pose_orientation_tolerance: float = setting(
        5e-3, 'Target pose: reached within this angle.', unit='rad', low=1e-6, high=1.0
    )


@dataclass(frozen=True)
class ControlSettings:
    """The solver and the safety stages of resolved_rate (singularity, limits)."""

    solver: str = setting(
        'adaptive_dls',
        'Inverse: pinv (truncated SVD), dls (constant '
        'damping), adaptive_dls (damping grows as sigma_min falls below '
        'singularity_epsilon) or qp (bounded least squares: the limits as '
        'constraints; damped as adaptive_dls).',
        choices=MOTION_SOLVERS,
    )
    pinv_cutoff: float = setting(1e-4, 'pinv: singular values below this are dropped.', low=0.0)
    damping: float = setting(0.05, 'dls: the damping factor lambda.', low=0.0, high=10.0)
    singularity_epsilon: float = setting(
        0.04, 'adaptive_dls and qp: sigma_min below which damping starts.', low=1e-9
    )
    lambda_max: float = setting(
        0.1, 'adaptive_dls and qp: damping at sigma_min = 0.', low=0.0, high=10.0
    )
    weighting: str = setting(
        'none',
        'Joint-space metric: none, joint (joint_weights) or inertia '
        '(kinetic energy, M(q) from the URDF inertials).',
        choices=('none', 'joint', 'inertia'),
    )
    joint_weights: tuple = setting(
        (),
        'weighting=joint: one positive weight per chain joint (chain order); empty: all 1.',
        type='double_array',
        check=lambda v: _positive_entries(v) if v else None,
    )
    task_mask: tuple = setting(
        (True,) * 6,
        'Twist components to control (vx vy vz wx wy wz); '
        'the others become redundancy. Not all false.',
        length=6,
        check=_task_mask_check,
    )
    nullspace_objective: str = setting('none', 'Self-motion objective.', choices=OBJECTIVES)
    nullspace_gain: float = setting(0.0, 'Gain on the null-space objective.', low=0.0, high=100.0)
    velocity_scale: float = setting(
        1.0, 'Fraction of the velocity limits allowed.', low=1e-3, high=1.0
    )
    joint_limit_margin: float = setting(
        0.05,
        'Distance from a position limit at which a joint moving toward it has stopped.',
        unit='rad or m',
        low=0.0,
        high=1.0,
    )
    halt_all_on_limit: bool = setting(
        False, 'At a position limit stop all joints, not only that one.'
    )
    singularity_slowdown_threshold: float = setting(
        30.0, 'Condition number where slowing down starts.', low=1.0
    )
    singularity_stop_threshold: float = setting(
        100.0,
        'Condition number where motion stops (unless it moves away from the singularity).',
        low=1.0,
    )
    singularity_hysteresis: float = setting(
        0.1, 'A stop is released below stop_threshold*(1-hysteresis).', low=0.0, high=0.9
    )
    compiled_kernels: bool = setting(
        True,
        'Run the control period\'s Jacobian and loops compiled by numba (when installed; '
        'compiled at model load, cached on disk); false or without numba: the same '
        'arithmetic in Python.',
    )


@dataclass(frozen=True)
class LimiterSettings:
    """The limiter (command_limiter): what every published command obeys."""

    smoothing: str = setting(
        'acceleration',
        'none: velocity and position limits only; '
        'acceleration: also joint_limits.*.max_acceleration, the whole '
        'command scaled so the direction is kept; ruckig: jerk-limited '
        '(needs acceleration and jerk limits for every joint).',
        choices=SMOOTHING,
    )


@dataclass(frozen=True)
class MotionSettings:
    """Every run-time setting of the motion pipeline."""

    policy: PolicySettings = nested(PolicySettings)
    pose: PoseSettings = nested(PoseSettings)
    control: ControlSettings = nested(ControlSettings)
    limiter: LimiterSettings = nested(LimiterSettings)
    collision: CollisionSettings = nested(CollisionSettings)

    def check(self) -> 'MotionSettings':
        """Checks across settings; raises ValueError naming them.

        Returns:
            These settings (so that a check can end an expression).

        Raises:
            ValueError: a collision setting is inconsistent, or singularity_slowdown_threshold
                exceeds singularity_stop_threshold.
        """
        self.collision.check()
        c = self.control
        if c.singularity_slowdown_threshold > c.singularity_stop_threshold:
            raise ValueError(
                "parameter 'singularity_slowdown_threshold' must not exceed "
                "'singularity_stop_threshold'"
            )
        return self

    def controller_config(
        self, dof: int, tcp_offset: Floats = (0.0, 0.0, 0.0)
    ) -> ControllerConfig:
        """The resolved_rate ControllerConfig of these settings (qp: dls for the condition
        number and the fallback). Raises ValueError for joint_weights of the wrong length.

        Args:
            dof: the chain's number of variables.
            tcp_offset: control point in tip axes (m).

        Returns:
            The ControllerConfig.

        Raises:
            ValueError: joint weighting with joint_weights not of length ``dof``.
        """
        c = self.control
        weights = tuple(c.joint_weights) or (1.0,) * dof
        if c.weighting == 'joint' and len(weights) != dof:
            raise ValueError(
                f"parameter 'joint_weights' needs {dof} positive weights, has {len(weights)}"
            )
        solver = config_from(SolverConfig, c, solver='dls' if c.solver == 'qp' else c.solver)
        return config_from(
            ControllerConfig,
            c,
            solver=solver,
            joint_weights=weights,
            task_mask=tuple(bool(x) for x in c.task_mask),
            tcp_offset=tuple(tcp_offset),
        )
