"""The command policy, ROS-free: whatever arrived to ONE wanted motion for this control period.

The node only stores the latest inputs here (:meth:`CommandPolicy.submit` with a command of
commands.py, :meth:`joint_state`, :meth:`pause`); once per period :meth:`decide` returns a
:class:`Decision`: a twist of the control point in base axes, a target pose to track, a
joint-space velocity (jog), or a stop with its reason and status. A stop is a reason, not a zero
vector: the limiter brings the arm down to zero within the acceleration limits. The latest
command of any kind replaces the others. Times are integer nanoseconds of the node's clock.

Frames: a twist or pose in frame F (header.frame_id, or ``command_frame`` when empty) is rotated
into base axes with the rotation R of F in base_link at the current q: ``v_base = R v_F``,
``w_base = R w_F`` (a change of axes only: the twist stays that of the control point). Frames
are looked up with ``chain.resolve_frame`` and ``forward_kinematics(chain, q).frame(name)``,
with fast paths for base_link and tip_link. A target pose is resolved into base_link when it
arrives (at the latest joint state, also while paused); one that arrives before any joint state
is resolved at the first one.
"""

from dataclasses import dataclass
from enum import Enum
import math
from typing import Any, Callable, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import FrameError
from ..kinematics.forward import forward_kinematics
from ..model.chain import SerialChain
from ..spatial import rotation_from_quaternion
from .commands import Command, JogCommand, PoseCommand, Refusal, RefusalKind, TwistCommand
from .settings import PolicySettings
from .status import Status

# a frame name -> canonical name cache: the chain's frames are a handful of names, and names
# beyond this many (a sender making up frame names) are resolved each time
FRAME_CACHE_SIZE = 256
# |quaternion| may differ from 1 by this much (float32 senders); it is normalised
QUATERNION_NORM_TOLERANCE = 1e-3
# Finite values beyond these are refused like NaN: no arm moves that fast or reaches that far,
# and their squares (in the solvers' least-squares terms) would overflow.
MAX_COMMAND_SPEED = 1e6  # m/s, rad/s: any twist or jog component
MAX_TARGET_DISTANCE = 1e4  # m: any target pose position component
# decide answers a twist without its checks until this long before the first timeout (ns):
# far more than the rounding of a deadline near 2e18 ns in floating point (256 ns)
FAST_MARGIN_NS = 1000.0


class DecisionKind(Enum):
    """What the period's wanted motion is."""

    STOP = 'stop'
    TWIST = 'twist'  # a twist of the control point (Decision.twist, base axes)
    POSE = 'pose'  # track CommandPolicy.target
    JOG = 'jog'  # a joint-space velocity (Decision.joint_velocity)


@dataclass(slots=True)
class Decision:
    """The wanted motion of one period.

    (Built once per control period: a slotted dataclass, not a frozen one, whose __init__
    costs about 1 µs more; treat it as read-only.)
    """

    kind: DecisionKind
    status: Status = Status.OK
    reason: str = ''
    twist: Optional[np.ndarray] = None  # [v; w] of the control point, base axes (float64, 6)
    joint_velocity: Optional[np.ndarray] = None  # chain variable order (jog)


def scale_unitless(
    v: Sequence[float], linear_scale: float, angular_scale: float
) -> Tuple[np.ndarray, bool]:
    """(v in m/s and rad/s, clipped): each component clipped to -1..1, then times the scale.

    Args:
        v: the unitless twist [v; w], components nominally in -1..1.
        linear_scale: the linear speed of a unitless 1.0 (m/s).
        angular_scale: the angular speed of a unitless 1.0 (rad/s).

    Returns:
        (twist, clipped): the twist in m/s and rad/s, and whether a component was clipped.
    """
    clipped = any(abs(x) > 1.0 for x in v)
    v = [max(-1.0, min(1.0, x)) for x in v]
    return (
        np.array([x * linear_scale for x in v[:3]] + [x * angular_scale for x in v[3:]]),
        clipped,
    )


class CommandPolicy:
    """Latest inputs in, one Decision per period out (see the module docstring)."""

    def __init__(
        self,
        chain: SerialChain,
        settings: PolicySettings,
        tip_pose: Optional[Callable[[np.ndarray], np.ndarray]] = None,
    ) -> None:
        """``settings``: PolicySettings; ``tip_pose(q)`` -> 4x4 pose of tip_link in base_link
        (a fast kernel; forward kinematics when None).

        Args:
            chain: the serial chain commanded.
            settings: frames, units and timeouts of the commands.
            tip_pose: q -> 4x4 pose of tip_link in base_link; None: forward kinematics.
        """
        self.chain = chain
        self._settings = settings
        self._tip_pose = tip_pose
        self.q: Optional[np.ndarray] = None  # the latest positions (a private copy)
        self._q_time = 0  # receipt time (ns) of q
        self._q_invalid: Optional[str] = None  # why q cannot be used (a stop until a valid one)
        # (kind, payload, receipt ns, stamp ns or None); a twist's payload is (canonical frame,
        # twist, its Decision when the frame is base_link, else None)
        self._command: Optional[Tuple[DecisionKind, Any, int, Optional[int]]] = None
        self._invalid: Optional[str] = None
        self._paused = False
        # 4x4 target in base_link (pose tracking), once resolved
        self.target: Optional[np.ndarray] = None
        self._canonical: dict = {}  # frame name -> canonical name (the chain is immutable)
        # decide's answer while nothing but the clock changes: a twist in base axes with a
        # valid joint state, until the first timeout less FAST_MARGIN_NS (None: none; rebuilt
        # by every input, see _refresh_command and _refresh_q)
        self._fast: Optional[Decision] = None
        self._fast_until = -math.inf
        self._fast_command: Optional[Decision] = None  # the command's part of it
        self._command_until = -math.inf
        self._q_window = settings.joint_state_timeout * 1e9 - FAST_MARGIN_NS

    @property
    def settings(self) -> PolicySettings:
        """The policy's settings (a new one applies from the next period on)."""
        return self._settings

    @settings.setter
    def settings(self, settings: PolicySettings) -> None:
        self._settings = settings
        self._refresh_command()

    @property
    def paused(self) -> bool:
        """Whether every period is a stop (:meth:`pause`)."""
        return self._paused

    @paused.setter
    def paused(self, paused: bool) -> None:
        self._paused = bool(paused)
        self._refresh_command()

    def _refresh_command(self) -> None:
        """decide's answer for as long as only the clock moves, where it is a twist in base
        axes (its Decision, built once per command), as far as the command, the pause and the
        settings say; then :meth:`_refresh_q`. It holds until FAST_MARGIN_NS before the first
        of the timeouts: from there on decide checks them itself, exactly, whatever the
        rounding of a deadline in floating point."""
        self._fast_command = None
        s = self._settings
        self._q_window = s.joint_state_timeout * 1e9 - FAST_MARGIN_NS
        command = self._command
        if command is not None and not self._paused and self._invalid is None:
            kind, payload, receipt, stamp = command
            if kind == DecisionKind.TWIST and payload[2] is not None:
                until = receipt + s.command_timeout * 1e9
                if stamp is not None:
                    until = min(until, stamp + s.command_timeout * 1e9)
                self._command_until = until - FAST_MARGIN_NS
                self._fast_command = payload[2]
        self._refresh_q()

    def _refresh_q(self) -> None:
        """decide's answer (:meth:`_refresh_command`) at the latest joint state."""
        command = self._fast_command
        if command is None or self.q is None or self._q_invalid is not None:
            self._fast = None
            return
        until = self._q_time + self._q_window
        self._fast_until = until if until < self._command_until else self._command_until
        self._fast = command

    # ---------------------------------------------------------------- inputs (store only)
    def joint_state(self, q: ArrayLike, now_ns: int) -> None:
        """The latest joint positions (chain variable order). Positions of another length or
        not finite make every period a stop (INVALID_INPUT, naming them) until valid ones
        arrive.

        Args:
            q: the measured variable positions (rad or m).
            now_ns: the node's clock at receipt (ns).
        """
        # (its own copy, float64 and C-ordered: the caller may reuse its array, and the
        # compiled loops take this one as it is)
        q = self.q = np.array(q, dtype=float, order='C')
        self._q_time = now_ns
        self._q_invalid = None
        # (the sum of finite floats is finite unless it overflows: then the slow check)
        if q.shape != (self.chain.dof,) or not math.isfinite(sum(q.tolist())):
            if q.shape != (self.chain.dof,):
                self._q_invalid = (
                    f'joint state of shape {q.shape}: the chain has {self.chain.dof} variables'
                )
            elif not np.isfinite(q).all():
                self._q_invalid = f'joint state has a non-finite position {q.tolist()}'
        self._refresh_q()

    def pause(self, paused: bool) -> None:
        """True: stop and stay stopped whatever arrives; False: resume.

        Args:
            paused: whether to pause.
        """
        self.paused = bool(paused)

    def submit(self, command: Command, now_ns: int) -> Optional[Refusal]:
        """The latest command (it replaces any earlier one).

        Args:
            command: a TwistCommand, JogCommand or PoseCommand.
            now_ns: the node's clock at receipt (ns).

        Returns:
            None when accepted; the Refusal (the policy then stops until a valid command
            arrives) when not.
        """
        if isinstance(command, TwistCommand):
            return self._twist(command, now_ns)
        if isinstance(command, JogCommand):
            return self._jog(command, now_ns)
        if isinstance(command, PoseCommand):
            return self._target_pose(command, now_ns)
        raise TypeError(f'{type(command).__name__} is not a servo command')

    def _twist(self, command: TwistCommand, now_ns: int) -> Optional[Refusal]:
        t = command.twist
        if isinstance(t, np.ndarray) and t.dtype == np.float64 and t.ndim == 1:
            v = t.tolist()  # the floats list(map(float, t)) gives, at a fraction of the cost
        else:
            v = list(map(float, t))
        unitless = self.settings.command_in_type == 'unitless'
        # (one pass for the common case: six components whose |v_i| sum to less than the bound
        # are finite and each below it; else the two checks, in their order)
        if not (len(v) == 6 and sum(map(abs, v)) < MAX_COMMAND_SPEED):
            if len(v) != 6 or not all(map(math.isfinite, v)):
                return self.refuse(
                    RefusalKind.NON_FINITE_TWIST, f'twist command has a non-finite component {v}'
                )
            if not unitless and max(map(abs, v)) > MAX_COMMAND_SPEED:
                return self.refuse(
                    RefusalKind.COMMAND_OVERFLOW,
                    f'twist command {v} has a component beyond {MAX_COMMAND_SPEED:g} '
                    '(it would overflow the solver)',
                )
        try:
            frame = self.canonical_frame(self._frame_of(command.frame))
        except FrameError as e:
            return self.refuse(RefusalKind.UNKNOWN_FRAME, f'twist command rejected: {e}')
        if unitless:
            twist, _ = scale_unitless(v, self.settings.linear_scale, self.settings.angular_scale)
        else:
            twist = np.array(v)
        # in base axes already: the period's decision itself, built once per command (and so
        # read-only, like every Decision)
        fixed = (
            Decision(DecisionKind.TWIST, twist=twist) if frame == self.chain.base_link else None
        )
        self._accept((DecisionKind.TWIST, (frame, twist, fixed)), now_ns, command.stamp_ns)
        return None

    def _jog(self, command: JogCommand, now_ns: int) -> Optional[Refusal]:
        names, velocities = list(command.names), list(command.velocities)
        if not names or len(names) != len(velocities):
            return self.refuse(
                RefusalKind.INVALID_JOG,
                f'joint jog needs one velocity per name: {len(names)} names, '
                f'{len(velocities)} velocities',
            )
        index = {n: i for i, n in enumerate(self.chain.variable_names)}
        unknown = [n for n in names if n not in index]
        if unknown or len(set(names)) != len(names):
            what = f'unknown joints {unknown}' if unknown else f'repeated joints in {names}'
            return self.refuse(
                RefusalKind.INVALID_JOG,
                f'joint jog rejected: {what}; the chain joints are '
                f'{list(self.chain.variable_names)}',
            )
        if not all(math.isfinite(float(x)) for x in velocities):
            return self.refuse(
                RefusalKind.INVALID_JOG, f'joint jog has a non-finite velocity {velocities}'
            )
        if any(abs(float(x)) > MAX_COMMAND_SPEED for x in velocities):
            return self.refuse(
                RefusalKind.COMMAND_OVERFLOW,
                f'joint jog velocity {velocities} beyond {MAX_COMMAND_SPEED:g} '
                '(it would overflow the limiter)',
            )
        q_dot = np.zeros(self.chain.dof)
        for n, x in zip(names, velocities):
            q_dot[index[n]] = float(x)
        self._accept((DecisionKind.JOG, q_dot), now_ns, command.stamp_ns)
        return None

    def _target_pose(self, command: PoseCommand, now_ns: int) -> Optional[Refusal]:
        position = [float(x) for x in command.position]
        quaternion = [float(x) for x in command.orientation]
        if len(position) != 3 or not all(map(math.isfinite, position)):
            return self.refuse(
                RefusalKind.INVALID_TARGET_POSE,
                f'target pose has a non-finite position {position}',
            )
        if any(abs(x) > MAX_TARGET_DISTANCE for x in position):
            return self.refuse(
                RefusalKind.COMMAND_OVERFLOW,
                f'target pose position {position} beyond {MAX_TARGET_DISTANCE:g} m '
                '(it would overflow the solver)',
            )
        norm = math.sqrt(sum(x * x for x in quaternion)) if len(quaternion) == 4 else math.nan
        if not math.isfinite(norm) or abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            return self.refuse(
                RefusalKind.INVALID_TARGET_POSE,
                f'target pose orientation (x, y, z, w) = {quaternion} is not a finite unit '
                'quaternion',
            )
        try:
            frame = self.canonical_frame(self._frame_of(command.frame))
        except FrameError as e:
            return self.refuse(RefusalKind.INVALID_TARGET_POSE, f'target pose rejected: {e}')
        T_frame = np.eye(4)
        T_frame[:3, :3] = rotation_from_quaternion(*(x / norm for x in quaternion))
        T_frame[:3, 3] = position
        self.target = None
        self._accept((DecisionKind.POSE, (frame, T_frame)), now_ns, None)
        if self.q is not None and self._q_invalid is None:  # resolved at arrival (also while
            # paused), at the latest q
            try:
                self.target = self.frame_pose(frame, self.q) @ T_frame
            except FrameError as e:
                return self.refuse(RefusalKind.INVALID_TARGET_POSE, f'target pose rejected: {e}')
        return None

    def _frame_of(self, frame: str) -> str:
        """The frame a command names ('': command_frame, then base_link)."""
        return frame or self.settings.command_frame or self.chain.base_link

    def refuse(self, kind: RefusalKind, text: str) -> Refusal:
        """Refuse the latest input: a stop (INVALID_INPUT) until a valid command arrives.

        Args:
            kind: the kind of problem.
            text: one line naming the bad input.

        Returns:
            The Refusal.
        """
        self._command, self._invalid, self.target = None, text, None
        self._refresh_command()
        return Refusal(kind, text)

    def _accept(
        self, command: Tuple[DecisionKind, Any], now_ns: int, stamp_ns: Optional[int]
    ) -> None:
        kind, payload = command
        self._command = (kind, payload, now_ns, stamp_ns or None)
        self._invalid = None
        if kind != DecisionKind.POSE:
            self.target = None
        self._refresh_command()

    # ---------------------------------------------------------------- frames
    def canonical_frame(self, frame: str) -> str:
        """``frame`` itself, or base_link / tip_link when chain.resolve_frame resolves it to
        the same frame (so the fast paths below apply); raises FrameError for an unknown one.

        Args:
            frame: a frame the chain knows (a URDF link name).

        Returns:
            The canonical name.

        Raises:
            FrameError: an unknown frame, or one that moves with joints outside the chain.
        """
        known = self._canonical.get(frame)
        if known is not None:
            return known
        chain = self.chain
        resolved = chain.resolve_frame(frame)
        name = frame
        for candidate in (chain.base_link, chain.tip_link):
            other = chain.resolve_frame(candidate)
            if resolved[0] == other[0] and np.array_equal(resolved[1], other[1]):
                name = candidate
                break
        if len(self._canonical) < FRAME_CACHE_SIZE:
            self._canonical[frame] = name
        return name

    def rotation(self, frame: str, q: np.ndarray) -> Optional[np.ndarray]:
        """R of ``frame`` in base_link at q (None for base_link: no rotation).

        Args:
            frame: a canonical frame name.
            q: variable positions (rad or m, chain variable order).

        Returns:
            The 3x3 rotation ^0_F R, or None for base_link.
        """
        if frame == self.chain.base_link:
            return None
        return self.frame_pose(frame, q)[:3, :3]

    def frame_pose(self, frame: str, q: np.ndarray) -> np.ndarray:
        """4x4 pose of ``frame`` in base_link at q (fast paths by the real link names).

        Args:
            frame: a canonical frame name.
            q: variable positions (rad or m, chain variable order).

        Returns:
            The 4x4 pose ^0_F T (Craig eq. 3.64).
        """
        chain = self.chain
        if frame == chain.base_link:
            return np.eye(4)
        if frame == chain.tip_link and self._tip_pose is not None:
            return self._tip_pose(q)
        return forward_kinematics(chain, q).frame(frame)

    # ---------------------------------------------------------------- one period
    def decide(self, now_ns: int) -> Decision:
        """The wanted motion for this period (checks in order of precedence).

        Args:
            now_ns: the node's clock (ns).

        Returns:
            The Decision: a stop with its status and reason, a twist, a pose or a jog.
        """
        fast = self._fast
        if fast is not None and now_ns < self._fast_until:
            return fast  # (the checks of decide_checked all pass until then: _refresh_command)
        return self.decide_checked(now_ns)

    def decide_checked(self, now_ns: int) -> Decision:
        """:meth:`decide` through every check, in order of precedence (what decide returns
        without them while only the clock moves is this one's answer).

        Args:
            now_ns: the node's clock (ns).

        Returns:
            The Decision: a stop with its status and reason, a twist, a pose or a jog.
        """
        s = self._settings
        q = self.q
        if q is None:
            return Decision(DecisionKind.STOP, Status.COMMAND_TIMEOUT, 'no joint state yet')
        if (now_ns - self._q_time) * 1e-9 > s.joint_state_timeout:
            return Decision(DecisionKind.STOP, Status.COMMAND_TIMEOUT, 'joint states are stale')
        if self._q_invalid is not None:
            return Decision(DecisionKind.STOP, Status.INVALID_INPUT, self._q_invalid)
        if self.paused:
            return Decision(DecisionKind.STOP, Status.PAUSED, 'paused (~/pause)')
        if self._invalid:
            return Decision(DecisionKind.STOP, Status.INVALID_INPUT, self._invalid)
        if self._command is None:
            return Decision(DecisionKind.STOP, Status.COMMAND_TIMEOUT, 'no command yet')
        kind, payload, receipt, stamp = self._command
        if kind == DecisionKind.POSE:
            return self._pose_decision(payload, q)
        timeout = s.command_timeout
        if (now_ns - receipt) * 1e-9 > timeout or (
            stamp is not None and (now_ns - stamp) * 1e-9 > timeout
        ):
            what = 'twist command' if kind == DecisionKind.TWIST else 'joint jog'
            return Decision(DecisionKind.STOP, Status.COMMAND_TIMEOUT, f'{what} timed out')
        if kind == DecisionKind.JOG:
            return Decision(DecisionKind.JOG, joint_velocity=payload)
        frame, v, fixed = payload
        if fixed is not None:  # (a twist in base axes)
            return fixed
        try:
            R = self.rotation(frame, q)
        except FrameError as e:  # the model changed under a stored command
            return Decision(
                DecisionKind.STOP, Status.INVALID_INPUT, f'twist command rejected: {e}'
            )
        twist = v if R is None else np.concatenate((R @ v[:3], R @ v[3:]))
        return Decision(DecisionKind.TWIST, twist=twist)

    def _pose_decision(self, payload: Tuple[str, np.ndarray], q: np.ndarray) -> Decision:
        if self.target is None:
            frame, T_frame = payload
            try:
                self.target = self.frame_pose(frame, q) @ T_frame
            except FrameError as e:
                return Decision(
                    DecisionKind.STOP, Status.INVALID_INPUT, f'target pose rejected: {e}'
                )
        return Decision(DecisionKind.POSE)
