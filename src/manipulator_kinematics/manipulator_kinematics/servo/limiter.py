"""The last stage of the motion pipeline: every joint velocity command within the joint limits.

:class:`CommandLimiter` is a step function whose state is the previous command. It composes the
limit classes of limits.py (:class:`~.limits.VelocityLimit`, :class:`~.limits.PositionLimit`
with braking, :class:`~.limits.AccelerationLimit`, and with ``smoothing: ruckig`` the jerk limit)
and is the one place they are enforced. Each :meth:`CommandLimiter.step` takes the wanted joint
velocity (or None: stop) and the measured positions q and returns the command for this period:

1. velocity: the whole vector scaled by one factor into the velocity box (the direction kept);
2. position: each joint clipped into the position box (the others go on); with
   ``halt_all_on_limit`` a joint at or inside ``position_margin`` of a limit and moving toward
   it (faster than HALT_ALL_SPEED: not by the solver's rounding) stops every joint;
3. acceleration (``smoothing: acceleration``): the change ``q_dot_wanted - q_dot_prev`` is
   scaled by one factor ``s`` in [0, 1], so ``q_dot = q_dot_prev + s (q_dot_wanted -
   q_dot_prev)`` stays on the segment between the two: from rest and to a stop the direction of
   motion is kept, and a stop reaches exactly 0 in ``max_i |q_dot_prev_i| / (max_acceleration_i
   dt)`` periods, the shortest the limits allow;
   jerk (``smoothing: ruckig``): Ruckig's time-optimal jerk-limited velocity interface
   (Berscheid and Kroeger, "Jerk-limited Real-time Trajectory Generation with Arbitrary Target
   States", RSS 2021) with phase synchronisation (direction kept), sampled every dt, so
   ``|q_dot[k+1] - 2 q_dot[k] + q_dot[k-1]| <= max_jerk dt^2`` as well. Near a position limit
   Ruckig's target is capped with the jerk-limited stop distance and its output then boxed by
   the acceleration-limited bound; one joint braking into its limit keeps the jerk bound, several
   joints phase-synchronised near a limit may exceed it there (the position and acceleration
   bounds win);
4. the box again: position and velocity bounds within the acceleration band. When they conflict
   (the joint did not follow its command, or a limit changed at run time), the band wins and the
   joint decelerates as hard as it allows (:func:`~.limits.within_band`).

With ``smoothing: none`` only the velocity and position bounds apply (commands may jump, as a
controller without acceleration limits expects). :meth:`CommandLimiter.bounds` is the same box
for the velocity QP.
"""

from dataclasses import dataclass
import math
from typing import Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..kernels import loops
from ..kernels.loops import clip_in_band, ramp_factor, stop_speed
from .joint_limits import JointLimits
from .limits import (
    RAMP_TOLERANCE,
    AccelerationLimit,
    Floats,
    JerkLimit,
    PositionLimit,
    VelocityBox,
    VelocityLimit,
    intersect,
    scale_into,
    within_band,
)

SMOOTHING = ('none', 'acceleration', 'ruckig')
# a box that moves Ruckig's output by no more than this (rad/s or m/s: rounding, a thousand units
# of it at 10 rad/s) keeps Ruckig's acceleration as the state; a larger trim makes the state the
# period's mean acceleration, (command - previous) / dt
RUCKIG_TRIM_ROUNDING = 1e-12
# with halt_all_on_limit, a joint stopped at a position limit stops every joint only when it was
# commanded toward the limit faster than this (rad/s or m/s): a command that is zero but for the
# solver's rounding (1e-16) stops that joint alone (kernels.loops.HALT_ALL_SPEED)
HALT_ALL_SPEED = loops.HALT_ALL_SPEED


@dataclass(slots=True)
class LimitedCommand:
    """One period's command and what limited it.

    (Built once per control period: a slotted dataclass, not a frozen one, whose __init__
    costs about 1 µs more; treat it as read-only.)
    """

    q_dot: np.ndarray  # rad/s or m/s, chain variable order
    acceleration_limited: bool  # the wanted change was scaled (a ramp is going on)
    position_limited: tuple  # names of the joints held back by a position limit
    velocity_scale: float  # factor applied to the wanted q_dot for velocity limits


def _box_within_band(
    out: List[float],
    rows: Iterable[Tuple[int, float, float]],
    prev: Sequence[float],
    band_tol: Sequence[float],
    vmax: Sequence[float],
) -> None:
    """Clip ``out[i]``, in place, for each (i, lo, hi) of ``rows`` to the velocity limit, the
    position bound [lo, hi] and the acceleration band around ``prev[i]`` (the band wins: a
    command never jumps by more than the band in one period). Plain floats: the hot path.

    Args:
        out: the commands (rad/s or m/s), changed in place.
        rows: (joint index, lowest, highest velocity the position bound allows).
        prev: the last period's commands.
        band_tol: the acceleration band per joint (the most a command may change in a period).
        vmax: the velocity limits.
    """
    for i, lo, hi in rows:
        out[i] = clip_in_band(out[i], lo, hi, prev[i], band_tol[i], vmax[i])


class CommandLimiter:
    """Bounds every command by the joint limits (the one owner of them); the previous command is
    the state.

    Args:
        limits: the chain's joint limits.
        dt: the control period (s).
        smoothing: 'none', 'acceleration' or 'ruckig' (see the module docstring).
        position_margin: distance kept from each position limit (rad or m).
        halt_all_on_limit: a joint at a position limit (within the margin, moving toward it
            faster than HALT_ALL_SPEED) stops every joint, not only itself.
        compiled: step runs kernels.loops compiled by numba (when installed): without Ruckig
            limit_ramp, with it ruckig_target and ruckig_box around Ruckig's update; the same
            bits as the Python path.
    """

    def __init__(
        self,
        limits: JointLimits,
        dt: float,
        smoothing: str = 'acceleration',
        position_margin: float = 0.0,
        halt_all_on_limit: bool = False,
        compiled: bool = False,
    ):
        if smoothing not in SMOOTHING:
            raise ValueError(f"smoothing '{smoothing}' is not one of {list(SMOOTHING)}")
        if not dt > 0.0:
            raise ValueError(f'the period dt must be > 0, is {dt}')
        self.limits = limits
        self.dt = float(dt)
        self.margin = float(position_margin)
        self.smoothing = smoothing
        self.halt_all_on_limit = bool(halt_all_on_limit)
        n = self._n = len(limits.names)
        ramped = smoothing != 'none'
        self.velocity = VelocityLimit(limits.max_velocity)
        # joints without an acceleration limit are not ramped (an infinite band)
        self.acceleration = AccelerationLimit(
            limits.max_acceleration if ramped else [math.inf] * n, self.dt
        )
        # braking into the position limits at the acceleration limit (none without smoothing)
        self.position = PositionLimit(
            limits.min_position,
            limits.max_position,
            self.dt,
            self.margin,
            limits.max_velocity,
            limits.max_acceleration if ramped else None,
        )
        self.jerk: Optional[JerkLimit] = None
        # Ruckig's target is capped with the (longer) jerk-limited stop
        self._target_position = self.position
        self._ruckig = None
        if smoothing == 'ruckig':
            self._ruckig = _RuckigStep(limits, self.dt)
            self.jerk = JerkLimit(limits.max_jerk, self.dt)
            self._target_position = PositionLimit(
                limits.min_position,
                limits.max_position,
                self.dt,
                self.margin,
                limits.max_velocity,
                limits.max_acceleration,
                limits.max_jerk,
            )
        self._vmax_l = self.velocity.max_velocity
        self._band_l = self.acceleration.max_change
        self._band_tol = [b * (1.0 + RAMP_TOLERANCE) for b in self._band_l]
        self._prev_list: Optional[list] = [0.0] * n  # _prev's list (None: see _prev)
        # without Ruckig, step runs the compiled twin of _step_ramp (kernels/loops.py) when
        # numba is there: the same bits. Its state is _prev too; _prev_array is _prev as an
        # array, valid while _prev's list is _prev_source (any other writer replaces _prev);
        # a compiled step leaves the list to be made from the array when read (None)
        made = loops.compiled() if compiled else None
        self._loop = None if made is None or self._ruckig is not None else made.limit_ramp
        # bounds' twin (kernels.loops.qp_box)
        self._qp_box = made.qp_box if made is not None else None
        # with Ruckig, the passes around its update compiled (kernels.loops.ruckig_target and
        # ruckig_box: the same bits as _step_ruckig's)
        self._ruckig_loops = None if made is None or self._ruckig is None else made
        self._table = np.empty((9, n))
        if made is not None:
            pos = self.position
            table = self._table
            table[loops.UPPER], table[loops.LOWER] = pos.upper, pos.lower
            table[loops.FAR], table[loops.ACCELERATION] = pos._far, pos.max_acceleration
            table[loops.BAND], table[loops.BAND_TOL] = self._band_l, self._band_tol
            table[loops.MAX_VELOCITY] = self._vmax_l
            table[loops.FAR_JERK] = self._target_position._far
            table[loops.JERK] = self._target_position.max_jerk or [math.inf] * n
        self._target = np.zeros(n)
        self._prev_array = np.zeros(n)
        # the pipeline's fused period writes the command here and swaps it with _prev_array
        # (MotionPipeline._twist_period): never the same array as _prev_array
        self._prev_spare = np.zeros(n)
        self._prev_source: Optional[list] = None
        self._flags = np.zeros(n, dtype=np.int8)
        self._no_q = np.empty(0)

    @property
    def _prev(self) -> list:
        """The last command as floats (made from _prev_array when a compiled step wrote it)."""
        prev = self._prev_list
        if prev is None:
            prev = self._prev_list = self._prev_source = self._prev_array.tolist()
        return prev

    @_prev.setter
    def _prev(self, value: list) -> None:
        self._prev_list = value

    def _compiled_wrote(self, out: np.ndarray) -> None:
        """A compiled step's command ``out`` (the caller's) is the last command."""
        self._prev_array = out.copy()
        self._prev_list = self._prev_source = None

    def stop_distance(self, speed: float, joint: int) -> float:
        """The longest distance joint ``joint`` covers while stopping from ``speed`` under this
        limiter: ``|v| dt`` without an acceleration limit; ``v^2 / (2 a) + |v| dt / 2 +
        a dt^2 / 8`` for the discrete ramp at ``a dt`` per period (the sum in limits.py);
        Ruckig's ``v^2 / (2 a) + |v| (2 a / j + dt)``.

        Args:
            speed: the joint's current velocity (rad/s or m/s).
            joint: its index in chain variable order.

        Returns:
            The distance (rad or m, >= 0).
        """
        v, dt = abs(float(speed)), self.dt
        a = self.position.max_acceleration[joint]
        if v == 0.0:
            return 0.0
        if a == math.inf:
            return v * dt
        if self._ruckig is not None:
            j = float(self.limits.max_jerk[joint])
            return v * v / (2.0 * a) + v * (2.0 * a / j + dt)
        return v * v / (2.0 * a) + 0.5 * v * dt + a * dt * dt / 8.0

    def reason_not_honoured(self, new: 'CommandLimiter', q: Optional[Floats]) -> Optional[str]:
        """Why ``new`` (the limiter of changed limits or smoothing) cannot take over from this
        one in the current motion, or None when it can. Refused: a joint that would be outside
        its new position limits (less the margin) at the measured q, a moving joint that would
        lose its acceleration limit (its command could jump), and a moving joint that could no
        longer stop inside its position limits at its new acceleration. A change that does not
        make a joint's stop worse than it already was is never refused.

        Args:
            new: the limiter that would replace this one (same chain).
            q: the measured positions (chain variable order), None when unknown.

        Returns:
            A sentence naming the joint and the numbers, or None.
        """
        names = self.limits.names
        if len(new.limits.names) != len(names):
            return None
        qs = [float(x) for x in q] if q is not None else []
        known = len(qs) == len(names) and all(map(math.isfinite, qs))
        for i, v in enumerate(self._prev):
            if known:
                outside = [
                    max(lim.position.lower[i] - qs[i], qs[i] - lim.position.upper[i], 0.0)
                    for lim in (self, new)
                ]
                if outside[1] > 1e-9 and outside[1] > outside[0] + 1e-12:
                    return (
                        f"joint '{names[i]}' at {qs[i]:.4g} would be outside its new position "
                        f'limits less the margin, [{new.position.lower[i]:.4g}, '
                        f'{new.position.upper[i]:.4g}]'
                    )
            if v == 0.0:
                continue
            if new._band_l[i] == math.inf and self._band_l[i] != math.inf:
                return (
                    f"joint '{names[i]}' moves at {v:.4g}: without its acceleration limit the "
                    'command would jump; stop first (~/pause) and change it at rest'
                )
            if not known:
                continue
            shortfall = []
            for lim in (self, new):
                edge = lim.position.upper[i] - qs[i] if v > 0.0 else qs[i] - lim.position.lower[i]
                shortfall.append((lim.stop_distance(v, i) - edge, edge))
            (old_short, _), (new_short, left) = shortfall
            if new_short > 1e-9 and new_short > old_short + 1e-12:
                return (
                    f"joint '{names[i]}' at {qs[i]:.4g} moving at {v:.4g} could no longer stop "
                    f'inside its position limits: the stop needs {new.stop_distance(v, i):.4g} '
                    f'at acceleration {new.position.max_acceleration[i]:.4g}, '
                    f'{max(left, 0.0):.4g} is left (less the margin)'
                )
        return None

    def take_state(self, other: 'CommandLimiter') -> None:
        """Continue from ``other``'s state (same chain): its last command and, with Ruckig on
        both, its acceleration, so that a reconfiguration keeps the jerk and acceleration
        bounds across it.

        Args:
            other: the limiter being replaced.
        """
        if other._n != self._n:
            return
        self._prev = list(other._prev)
        if self._ruckig is not None:
            if other._ruckig is not None:
                amax = self._ruckig._amax
                self._ruckig._acc = np.clip(np.array(other._ruckig._acc, float), -amax, amax)
            else:
                self._ruckig.reset()
            assert self.jerk is not None
            self.jerk.follow(self._ruckig.acceleration)

    @property
    def previous(self) -> np.ndarray:
        """The last command (chain variable order)."""
        return np.array(self._prev)

    @previous.setter
    def previous(self, value: Union[Sequence[float], np.ndarray]) -> None:
        self._prev = [float(x) for x in value]

    def reset(self, velocity: Optional[np.ndarray] = None) -> None:
        """Forget the previous command (a new model, a robot known to be at rest).

        Args:
            velocity: the command to start from (rad/s or m/s); None: zero.
        """
        self.previous = np.zeros(self._n) if velocity is None else velocity
        if self._ruckig is not None:
            self._ruckig.reset()
        if self.jerk is not None:
            self.jerk.follow([0.0] * self._n)

    @property
    def at_rest(self) -> bool:
        """True when the last command was exactly zero."""
        return not any(self._prev)

    def box(self, q: Optional[Floats]) -> VelocityBox:
        """This period's box for the command at positions ``q`` as lists: the position (braking),
        velocity and, with ruckig, jerk boxes within the acceleration band (the band wins where
        they cannot be met within it).

        Args:
            q: measured positions (rad or m; None or non-finite: the position limits are left
                open).

        Returns:
            The per-joint (lower, upper) velocity bounds (rad/s or m/s).
        """
        prev = self._prev
        qf = None if q is None else [float(x) for x in q]
        box = intersect(self._target_position.box(qf, prev), self.velocity.box(qf, prev))
        band = self.acceleration.box(qf, prev)
        if self.jerk is not None:
            band = intersect(band, self.jerk.box(qf, prev))
        return within_band(box, band)

    def bounds(self, q: Optional[Floats]) -> tuple:
        """:meth:`box` as arrays (lower, upper) with lower <= upper, for a QP solver (compiled:
        its twin kernels.loops.qp_box, the same bits).

        Args:
            q: measured positions (rad or m; non-finite: the position limits are left open).

        Returns:
            (lower, upper) arrays of joint velocities (rad/s or m/s).
        """
        qp_box, box = self._qp_box, self.compiled_box(q)
        if qp_box is not None and box is not None:
            lower_a, upper_a = np.empty(self._n), np.empty(self._n)
            qp_box(*box, lower_a, upper_a)
            return lower_a, upper_a
        lower, upper = self.box(q)
        return np.array(lower, dtype=float), np.array(upper, dtype=float)

    def compiled_box(self, q: Optional[Floats]) -> Optional[tuple]:
        """The arguments of the compiled box (kernels.loops.qp_box, and qp_period, which
        solves the QP within it) before its two outputs: (q, table, previous command, dt,
        Ruckig's last acceleration or an empty array).

        Args:
            q: measured positions (rad or m; non-finite: the position limits are left open).

        Returns:
            The tuple, or None without the compiled loops or for a q that is not a float64
            vector (or None).
        """
        if self._qp_box is None:
            return None
        qa = _contiguous_vector(q, self._no_q)
        if qa is None:
            return None
        self._sync_prev_array()
        jerk = self._no_q if self.jerk is None else np.array(self.jerk.acceleration)
        return qa, self._table, self._prev_array, self.dt, jerk

    def step(
        self,
        wanted: Optional[Union[Sequence[float], np.ndarray]],
        q: Optional[Union[Sequence[float], np.ndarray]],
    ) -> LimitedCommand:
        """The command for this period: :meth:`reference_step`'s stages fused into a few loops
        over Python floats, the same operations in the same order (so the same bits); joints
        far from their position limits (an open position box) skip the clip and the final box.

        Args:
            wanted: the wanted joint velocity (None or non-finite: stop).
            q: the measured positions (None or non-finite: the position limits are left open).

        Returns:
            The command and what limited it.
        """
        n = self._n
        if self._loop is not None:
            out = self._step_compiled(wanted, q)
            if out is not None:
                return out
        elif self._ruckig_loops is not None:
            out = self._step_ruckig_compiled(wanted, q)
            if out is not None:
                return out
        target = None
        if wanted is not None:
            target = _float_list(wanted)
            if len(target) != n or not all(map(math.isfinite, target)):
                target = None
        if target is None:
            target = [0.0] * n
        qf = _float_list(q) if q is not None else []
        known = len(qf) == n and all(map(math.isfinite, qf))
        if self._ruckig is None:
            return self._step_ramp(target, qf, known)
        return self._step_ruckig(target, qf, known)

    def _step_compiled(
        self,
        wanted: Optional[Union[Sequence[float], np.ndarray]],
        q: Optional[Union[Sequence[float], np.ndarray]],
    ) -> Optional[LimitedCommand]:
        """:meth:`step` through kernels.loops.limit_ramp (the compiled _step_ramp); None for
        inputs that are not float64 vectors (or None), which the Python path then takes."""
        w, qa = _contiguous_vector(wanted, self._no_q), _contiguous_vector(q, self._no_q)
        if w is None or qa is None:
            return None
        self._sync_prev_array()
        out = np.empty(self._n)
        flags = self._flags
        assert self._loop is not None
        ramped, scale, held_count = self._loop(
            w, qa, self._table, self._prev_array, self.dt, self.halt_all_on_limit, out, flags
        )
        held = self._held(held_count)
        self._compiled_wrote(out)
        return LimitedCommand(out, ramped, held, scale)

    def _sync_prev_array(self) -> None:
        """_prev_array made _prev again where another writer replaced _prev."""
        prev = self._prev_list
        if prev is not self._prev_source:
            self._prev_array = np.array(prev, dtype=float)
            self._prev_source = prev

    def _held(self, held_count: int) -> tuple:
        """The names of the joints a compiled pass flagged STOPPED or CLIPPED."""
        if not held_count:
            return ()
        names = self.limits.names
        mask = loops.STOPPED | loops.CLIPPED
        return tuple(names[i] for i, f in enumerate(self._flags.tolist()) if f & mask)

    def _step_ruckig_compiled(
        self,
        wanted: Optional[Union[Sequence[float], np.ndarray]],
        q: Optional[Union[Sequence[float], np.ndarray]],
    ) -> Optional[LimitedCommand]:
        """:meth:`step` with Ruckig, its passes compiled (kernels.loops.ruckig_target before
        Ruckig's update, ruckig_box after it: _step_ruckig's operations, so the same bits);
        None for inputs that are not float64 vectors (or None), which the Python path takes."""
        w, qa = _contiguous_vector(wanted, self._no_q), _contiguous_vector(q, self._no_q)
        if w is None or qa is None:
            return None
        loops_ = self._ruckig_loops
        assert loops_ is not None
        self._sync_prev_array()
        known, scale, held_count = loops_.ruckig_target(
            w, qa, self._table, self.dt, self.halt_all_on_limit, self._target, self._flags
        )
        return self._ruckig_rest(qa, known, scale, held_count)

    def _ruckig_rest(
        self, qa: np.ndarray, known: bool, scale: float, held_count: int
    ) -> LimitedCommand:
        """The compiled Ruckig step after kernels.loops.ruckig_target (its target in
        self._target, its flags in self._flags): Ruckig's update, kernels.loops.ruckig_box,
        the state for the next period.

        Args:
            qa: the measured positions, as ruckig_target read them.
            known: ruckig_target found them finite.
            scale: its velocity factor.
            held_count: how many joints it flagged.

        Returns:
            The command and what limited it.
        """
        loops_, ruckig = self._ruckig_loops, self._ruckig
        assert loops_ is not None and ruckig is not None and self.jerk is not None
        prev = self._prev
        q_dot, ramped = ruckig.step_list(prev, self._target.tolist())
        out = np.array(q_dot, dtype=float)
        loops_.ruckig_box(out, qa, known, self._table, self._prev_array, self.dt)
        out_list = out.tolist()
        ruckig.follow_list(prev, q_dot, out_list)
        self.jerk.follow(ruckig.acceleration)
        held = self._held(held_count)
        self._prev_array = out.copy()  # (the caller owns out)
        self._prev = self._prev_source = out_list
        return LimitedCommand(out, ramped, held, scale)

    def _stop_and_scale(self, target: list, qf: list, known: bool) -> tuple:
        """The first pass of step: a joint at a position limit moving toward it stops (all of
        them with halt_all_on_limit where one moves faster than HALT_ALL_SPEED;
        PositionLimit.at_limit), then the velocity factor
        (scale_into on the box -vmax..vmax). Returns (target, stopped joints, factor)."""
        n = self._n
        vmax = self._vmax_l
        stopped: list = []
        halting = False
        peak = 0.0
        if known:
            upper, lower = self.position.upper, self.position.lower
            for i in range(n):
                t = target[i]
                if (t > 0.0 and qf[i] >= upper[i]) or (t < 0.0 and qf[i] <= lower[i]):
                    stopped.append(i)
                    halting = halting or t > HALT_ALL_SPEED or t < -HALT_ALL_SPEED
                    target[i] = 0.0
                elif t:
                    v = vmax[i]
                    ratio = (t if t > 0.0 else -t) / v if v > 0.0 else math.inf
                    if ratio > peak:
                        peak = ratio
            if halting and self.halt_all_on_limit:
                target = [0.0] * n
                peak = 0.0
        else:
            for i in range(n):
                t = target[i]
                if t:
                    v = vmax[i]
                    ratio = (t if t > 0.0 else -t) / v if v > 0.0 else math.inf
                    if ratio > peak:
                        peak = ratio
        scale = 1.0
        if peak > 1.0:
            scale = 1.0 / peak
            target = [t * scale for t in target]
        return target, stopped, scale

    def _step_ruckig(self, target: list, qf: list, known: bool) -> LimitedCommand:
        """:meth:`step` with Ruckig (the passes of _step_ramp around Ruckig's update; the
        target capped by the jerk-limited stop, the output boxed by the acceleration-limited
        one, every joint boxed within the band)."""
        n = self._n
        prev = self._prev
        vmax = self._vmax_l
        target, stopped, scale = self._stop_and_scale(target, qf, known)
        box = self._target_position.near_box(qf) if known else None
        names = self.limits.names
        if box is None:
            clipped = target
            held = tuple(names[i] for i in stopped)
        else:
            low, high = box
            clipped = []
            for t, lo, hi in zip(target, low, high):
                c = lo if lo > t else t
                if hi < c:
                    c = hi
                clipped.append(c)
            at_limit = set(stopped)
            held = tuple(names[i] for i in range(n) if i in at_limit or clipped[i] != target[i])
        assert self._ruckig is not None and self.jerk is not None
        q_dot, ramped = self._ruckig.step_list(prev, clipped)
        pbox = self.position.near_box(qf) if known else None
        out = list(q_dot)
        if pbox is None:
            rows: Iterable[Tuple[int, float, float]] = ((i, -math.inf, math.inf) for i in range(n))
        else:
            rows = zip(range(n), pbox.lower, pbox.upper)
        _box_within_band(out, rows, prev, self._band_tol, vmax)
        if not all(map(math.isfinite, out)):  # cannot happen with finite limits; never NaN
            out = [0.0] * n
        self._ruckig.follow_list(prev, q_dot, out)
        self.jerk.follow(self._ruckig.acceleration)
        self._prev = out
        return LimitedCommand(np.array(out), ramped, held, scale)

    def _step_ramp(self, target: list, qf: list, known: bool) -> LimitedCommand:
        """:meth:`step` without Ruckig: ``target`` finite, ``known``: ``qf`` finite. Three
        passes over the joints (the stop at a limit and the velocity factor; the position box,
        the clip and the ramp factor; the ramp and the final box), min / max written out as
        the comparisons they make (``max(a, b)`` is ``b if b > a else a``, ``min(a, b)`` is
        ``b if b < a else a``, so signed zeros come out alike)."""
        n = self._n
        prev = self._prev
        vmax = self._vmax_l
        target, stopped, scale = self._stop_and_scale(target, qf, known)
        # 2. the position box (PositionLimit.box: a bound only within `far` of a limit), the
        # clip, the ramp factor (_ramp)
        band = self._band_l
        band_tol = self._band_tol
        s = 1.0
        bounded: list = []  # (joint, lower bound, upper bound) where one is finite
        if known:
            pos = self.position
            up, lo_l, far, acc, dt = pos.upper, pos.lower, pos._far, pos.max_acceleration, pos.dt
            clipped = []
            for i in range(n):
                t = target[i]
                x = qf[i]
                du, dl = up[i] - x, x - lo_l[i]
                f = far[i]
                if du < f or dl < f:
                    hi = stop_speed(du, acc[i], dt) if du < f else math.inf
                    lo = -stop_speed(dl, acc[i], dt) if dl < f else -math.inf
                    bounded.append((i, lo, hi))
                    c = lo if lo > t else t
                    if hi < c:
                        c = hi
                    t = c
                clipped.append(t)
                s = ramp_factor(s, t, prev[i], band[i], band_tol[i])
        else:
            clipped = target
            for t, p, b, bt in zip(target, prev, band, band_tol):
                s = ramp_factor(s, t, p, b, bt)
        names = self.limits.names
        if bounded:
            # held: the stopped joints and those the clip changed (only a bounded joint can be)
            held_at = set(stopped)
            held_at.update(i for i, _, _ in bounded if clipped[i] != target[i])
            held = tuple(names[i] for i in sorted(held_at))
        else:
            held = tuple(names[i] for i in stopped) if stopped else ()
        # 3. the ramp; the box again within the band, for the joints with a position bound
        # (clipped is this call's own list: the ramp-free output is it)
        ramped = s < 1.0
        out = [p + s * (t - p) for t, p in zip(clipped, prev)] if ramped else clipped
        if bounded:
            _box_within_band(out, bounded, prev, band_tol, vmax)
        if not all(map(math.isfinite, out)):  # cannot happen with finite limits; never NaN
            out = [0.0] * n
        self._prev = out
        return LimitedCommand(np.array(out), ramped, held, scale)

    def reference_step(
        self,
        wanted: Optional[Union[Sequence[float], np.ndarray]],
        q: Optional[Union[Sequence[float], np.ndarray]],
    ) -> LimitedCommand:
        """:meth:`step` as the composition of limits.py's boxes, stage by stage (the reference
        the tests hold :meth:`step` to).

        Args:
            wanted: the wanted joint velocity (None or non-finite: stop).
            q: the measured positions (None or non-finite: the position limits are left open).

        Returns:
            The command and what limited it.
        """
        n = self._n
        target = None
        if wanted is not None:
            target = [float(x) for x in wanted]
            if len(target) != n or not all(map(math.isfinite, target)):
                target = None
        if target is None:
            target = [0.0] * n
        qf = [float(x) for x in q] if q is not None else []
        prev = self._prev
        names = self.limits.names
        # a joint at a position limit moving toward it stops (all of them with halt_all) before
        # the velocity limits scale the rest
        stopped = self.position.at_limit(qf, target)
        if stopped:
            if self.halt_all_on_limit and any(abs(target[i]) > HALT_ALL_SPEED for i in stopped):
                target = [0.0] * n
            else:
                for i in stopped:
                    target[i] = 0.0
        # velocity limits: one factor for the whole vector (the direction is kept)
        # (a zero limit, URDF velocity="0": any motion of that joint scales the vector to 0)
        target, scale = scale_into(self.velocity.box(qf, prev), target)
        # position limits, per joint (the joint, not the whole vector: the others go on)
        low, high = self._target_position.box(qf, prev)
        clipped = [min(max(t, lo), hi) for t, lo, hi in zip(target, low, high)]
        at_limit = set(stopped)
        held = tuple(names[i] for i in range(n) if i in at_limit or clipped[i] != target[i])
        if self._ruckig is not None:
            q_dot, ramped = self._ruckig.step(np.array(prev), np.array(clipped))
            q_dot = q_dot.tolist()
        else:
            q_dot, ramped = self._ramp(clipped)
        # the box again, the acceleration band first. With Ruckig the target above was capped
        # by the (longer) jerk-limited stop; the box is the acceleration-limited one, so that
        # Ruckig's own lag behind a falling cap is not cut off (which would break the jerk bound)
        if self._ruckig is not None:
            low, high = self.position.box(qf, prev)
            boxed: list = list(range(n))
        else:
            # the ramp's output lies between the previous command and the target, both within
            # the velocity limits and the band: only a joint with a position bound this period
            # (near a limit, see PositionLimit) can be outside its box
            boxed = [i for i in range(n) if high[i] != math.inf or low[i] != -math.inf]
        out = list(q_dot)
        vmax, band = self._vmax_l, self._band_l
        for i in boxed:
            b = band[i] * (1.0 + RAMP_TOLERANCE)
            bl, bh = prev[i] - b, prev[i] + b
            hi = min(max(min(high[i], vmax[i]), bl), bh)
            lo = max(min(max(low[i], -vmax[i]), bh), bl)
            out[i] = min(max(q_dot[i], lo), hi)
        if not all(map(math.isfinite, out)):  # cannot happen with finite limits; never NaN
            out = [0.0] * n
        if self._ruckig is not None:
            self._ruckig.follow(np.array(prev), np.array(q_dot), np.array(out))
            assert self.jerk is not None
            self.jerk.follow(self._ruckig.acceleration)
        self._prev = out
        return LimitedCommand(np.array(out), ramped, held, scale)

    def _ramp(self, target: list) -> tuple:
        prev, band = self._prev, self._band_l
        s = 1.0
        for t, p, b in zip(target, prev, band):
            size = abs(t - p)
            # within the band up to rounding: the target is reached exactly
            if size > b * (1.0 + RAMP_TOLERANCE):
                s = min(s, b / size)
        if s >= 1.0:
            return list(target), False
        return [p + s * (t - p) for t, p in zip(target, prev)], True


def _contiguous_vector(
    values: Optional[Union[Sequence[float], np.ndarray]], empty: np.ndarray
) -> Optional[np.ndarray]:
    """``values`` as a C-contiguous, writeable float64 vector for the compiled loop (``empty`` for
    None; kernels.loops.machine_array), or None when it is not a float64 vector (the Python path
    then takes it)."""
    if values is None:
        return empty
    if isinstance(values, np.ndarray) and values.dtype == np.float64 and values.ndim == 1:
        return loops.machine_array(values)
    return None


def _float_list(values: Union[Sequence[float], np.ndarray]) -> list:
    """``[float(x) for x in values]`` (a float64 vector through tolist, the same floats)."""
    if isinstance(values, np.ndarray) and values.dtype == np.float64 and values.ndim == 1:
        return values.tolist()
    return [float(x) for x in values]


class _RuckigStep:
    """Ruckig's velocity interface, one period at a time (state: the last acceleration)."""

    def __init__(self, limits: JointLimits, dt: float):
        try:
            from ruckig import (
                ControlInterface,
                InputParameter,
                OutputParameter,
                Ruckig,
                RuckigError,
                Synchronization,
            )
        except ImportError:
            raise ValueError(
                "smoothing 'ruckig' needs the ruckig package "
                "(pip install ruckig, see requirements.txt)"
            ) from None
        n = len(limits.names)
        if not (limits.has_acceleration and limits.has_jerk):
            missing = sorted(
                set(limits.joints_without('acceleration')) | set(limits.joints_without('jerk'))
            )
            raise ValueError(
                "smoothing 'ruckig' needs has_acceleration_limits and "
                f"has_jerk_limits for every joint; missing for {missing}"
            )
        self._otg = Ruckig(n, dt)
        self._error = RuckigError
        self._inp = InputParameter(n)
        self._out = OutputParameter(n)
        self._inp.control_interface = ControlInterface.Velocity
        self._inp.synchronization = Synchronization.Phase
        self._inp.max_velocity = [1e9] * n
        self._inp.max_acceleration = list(map(float, limits.max_acceleration))
        self._inp.max_jerk = list(map(float, limits.max_jerk))
        self._inp.current_position = [0.0] * n
        self._inp.target_acceleration = [0.0] * n
        # the last command's acceleration (a list, or an array after take_state)
        self._acc: Union[list, np.ndarray] = [0.0] * n
        self._next_acc: Union[list, np.ndarray] = [0.0] * n
        self._dt = dt
        self._amax = np.asarray(limits.max_acceleration, dtype=float)

    @property
    def acceleration(self) -> list:
        """The acceleration of the last command (rad/s^2 or m/s^2; not to be changed: a
        list of floats is returned itself, never changed in place here)."""
        acc = self._acc
        return acc if type(acc) is list else _float_list(acc)

    def reset(self) -> None:
        """Forget the acceleration (a robot at rest)."""
        self._acc = [0.0] * len(self._amax)

    def _update(self) -> int:
        """Ruckig's update on the input set; its result code (< 0: refused)."""
        inp = self._inp
        try:
            return int(self._otg.update(inp, self._out))
        except self._error:
            # the bounds can leave the acceleration past its limit by the ramp's rounding
            # tolerance (RAMP_TOLERANCE), which Ruckig's synchronisation may fail on: it takes
            # the acceleration at the limit instead
            amax = self._amax
            inp.current_acceleration = np.clip(np.asarray(self._acc), -amax, amax).tolist()
            try:
                return int(self._otg.update(inp, self._out))
            except self._error:
                return -1

    def _ramp(self, previous: np.ndarray, target: np.ndarray) -> tuple:
        """The plain acceleration ramp (Ruckig refused)."""
        delta = target - previous
        band = self._amax * self._dt
        s = min(1.0, float(np.min(np.where(np.abs(delta) > band, band / np.abs(delta), 1.0))))
        self._next_acc = (s * delta) / self._dt
        return previous + s * delta, s < 1.0

    def step_list(self, previous: list, target: list) -> tuple:
        """:meth:`step` on lists of floats: (the new velocity as a list, ramping)."""
        inp = self._inp
        inp.current_velocity = previous
        inp.current_acceleration = self.acceleration
        inp.target_velocity = target
        code = self._update()
        if code < 0:
            q_dot, ramped = self._ramp(np.array(previous), np.array(target))
            return q_dot.tolist(), ramped
        if code == 1:  # Result.Finished: at the target
            self._next_acc = [0.0] * len(target)
            return list(target), False
        self._next_acc = self._out.new_acceleration
        return self._out.new_velocity, True

    def follow_list(self, previous: list, q_dot: list, bounded: list) -> None:
        """:meth:`follow` on lists of floats."""
        if q_dot == bounded or all(
            abs(b - q) <= RUCKIG_TRIM_ROUNDING for b, q in zip(bounded, q_dot)
        ):
            self._acc = self._next_acc
        else:
            dt = self._dt
            self._acc = [(b - p) / dt for b, p in zip(bounded, previous)]

    def step(self, previous: np.ndarray, target: np.ndarray) -> tuple:
        inp = self._inp
        inp.current_velocity = previous.tolist()
        inp.current_acceleration = _float_list(self._acc)
        inp.target_velocity = target.tolist()
        code = self._update()
        if code < 0:  # Ruckig refused: plain acceleration ramp
            return self._ramp(previous, target)
        q_dot = np.array(self._out.new_velocity)
        self._next_acc = np.array(self._out.new_acceleration)
        finished = code == 1  # Result.Finished: at the target
        if finished:
            q_dot = target.copy()
            self._next_acc = np.zeros_like(q_dot)
        return q_dot, not finished

    def follow(self, previous: np.ndarray, q_dot: np.ndarray, bounded: np.ndarray) -> None:
        """Ruckig's acceleration for the next period, or the one the bounds imposed (the
        period's mean) where they moved Ruckig's output by more than RUCKIG_TRIM_ROUNDING."""
        if np.array_equal(q_dot, bounded) or bool(
            np.all(np.abs(bounded - q_dot) <= RUCKIG_TRIM_ROUNDING)
        ):
            self._acc = self._next_acc
        else:
            self._acc = (bounded - previous) / self._dt
