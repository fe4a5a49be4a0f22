"""The learned task space controller: one call per cycle turns a handle wrench into q_cmd.

Modes (red button toggles between NULL_SPACE and the last task mode):

- NAIVE, Eq. (2):        q_cmd = q̂ + Ts · J⁺ ẋ_cmd
- LEARNED, Eq. (3)–(5):  q_cmd = q̂ + Ts · (J⁺ ẋ_cmd + q̇_LRN), record closest to x̂
- NULL_SPACE (reading):  q_cmd = q̂ + Ts · (α · c_ns N J_elbowᵀ f + J⁺ ẋ_hold), where ẋ_hold
  is a small feedback twist holding the tip pose captured on entering the mode and α ≤ 1
  stops the reshaping at a joint limit (null-space limit).

The laws themselves (the twist and the reshaping vector z each one gives the cycle) are
``core/laws.py``: :class:`~ltsc_control.core.laws.LearnedLaw` and
:class:`~ltsc_control.core.laws.NullSpaceLaw`, built here from :class:`ControllerParams`.

Every cycle, in order: wrench check (non-finite → zero, ``input_rejected``), twist,
workspace limit on the twist, law, null-space limit on the reshaping term, joint velocity
limit, integration, joint position clamp. Tracking is ideal: q̂ ← q_cmd. The controller
never raises on a bad wrench and never returns a non-finite command. Not thread-safe:
call it from the control loop only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple, TypeVar

import numpy as np
import numpy.typing as npt

from ltsc_control.core import cycle_kernel as _kernel
from ltsc_control.core import params as _params
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.kinematics import KinematicState, RobotKinematics
from ltsc_control.core.laws import LEARNED_GRADIENTS, LearnedLaw, NullSpaceLaw
from ltsc_control.core.limits import (
    JointLimits,
    LimitParams,
    check_workspace_box,
    limit_workspace_velocity,
)
from ltsc_control.core.modes import Mode as Mode  # the one Mode, also importable from here
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.robot_model import RobotParams
from ltsc_control.core.twist import TwistParams, wrench_to_twist

FloatArray = npt.NDArray[np.float64]
_P = TypeVar("_P")


@dataclass(frozen=True)
class ControllerParams(RobotParams, TwistParams, LimitParams):
    """Every number of the method and of the limits, flat, so a node can declare each one.

    The force → twist fields come from :class:`TwistParams`, the limits from
    :class:`LimitParams`, ``robot_variant`` and ``endoscope_length`` from
    :class:`~ltsc_control.core.robot_model.RobotParams` (each declared once there); the
    fields below are the laws' own.
    """

    cycle_time: float = param(
        0.001,
        unit="s",
        description="Ts, control period (ideal tracking integrates q̇ over it)",
        equation="Eq. (2)-(3): q_cmd = q̂ + Ts q̇",
        minimum=0.0,
        maximum=0.1,
        exclusive_minimum=True,
    )
    damping: float = param(
        0.001,
        unit="1 (m and rad mixed, as J)",
        description="λ of the damped pseudo-inverse J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹",
        equation="Eq. (2)",
        minimum=0.0,
        maximum=1.0,
        exclusive_minimum=True,
    )
    null_space_damping: float = param(
        1e-6,
        unit="1 (m and rad mixed, as J)",
        description="λ_N of the pseudo-inverse in the null-space projector N = I − J⁺_N J. "
        "The method writes N with the task's J⁺ (λ = damping); then null-space motion leaks "
        "into the tip by λ²/σ per unit (≈ 1e-5 relative here). A smaller λ_N makes N an "
        "(almost) exact projector so the primary task is not disturbed; set it equal to "
        "damping for the literal reading",
        equation="Eq. (4): N = I − J⁺ J",
        minimum=0.0,
        maximum=1.0,
        exclusive_minimum=True,
    )
    learned_w1: float = param(
        0.07,
        unit="m",
        description="w1, tuning weight of the learned objective",
        equation="Eq. (5)",
        minimum=0.0,
    )
    learned_w2: float = param(
        0.06,
        unit="m",
        description="w2, keeps the learned objective bounded at the record position",
        equation="Eq. (5)",
        minimum=0.0,
        exclusive_minimum=True,
    )
    learned_gradient: str = param(
        "normalised",
        unit="",
        description="the joints Eq. (5)'s gradient is taken in. normalised: u = q ⊘ q_range, "
        "z = −∇_u f = 2 g (q*_rec − q) ⊘ q_range (rad/s, a joint velocity; 90 % return to a "
        "record in ≈ 11 s); joint: the literal −∇_q f = 2 g (q*_rec − q) ⊘ q_range² (1/s; "
        "≈ 67 s, q̇_max never acts). See docs/method.md",
        equation="Eq. (4)-(5)",
        choices=LEARNED_GRADIENTS,
    )
    qdot_max_deg_s: float = param(
        30.0,
        unit="°/s",
        description="q̇_max of Eq. (5); also bounds every joint of q̇_LRN and of the "
        "null-space reshaping velocity",
        equation="Eq. (4)-(5)",
        minimum=0.0,
        maximum=360.0,
        exclusive_minimum=True,
    )
    null_space_gain: float = param(
        0.05,
        unit="rad/(N·m·s)",
        description="c_ns: joint velocity per elbow torque J_elbowᵀ f in null-space mode",
        equation="q̇ = c_ns N J_elbowᵀ f",
        minimum=0.0,
    )
    null_space_position_gain: float = param(
        2.0,
        unit="1/s",
        description="K_p of the feedback holding the tip position in null-space mode",
        equation="ẋ_hold = K_p (p_hold - p)",
        minimum=0.0,
        maximum=100.0,
    )
    null_space_orientation_gain: float = param(
        2.0,
        unit="1/s",
        description="K_o of the feedback holding the tip orientation in null-space mode",
        equation="ω_hold = K_o log3(R_hold Rᵀ)",
        minimum=0.0,
        maximum=100.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        check_workspace_box(self.workspace_box_min, self.workspace_box_max)
        for name in ("null_space_position_gain", "null_space_orientation_gain"):
            if getattr(self, name) * self.cycle_time >= 1.0:  # discrete feedback stability
                raise ParameterError(
                    f"{name}: gain × cycle_time must be < 1 for a stable pose hold, got "
                    f"{getattr(self, name)} 1/s × {self.cycle_time} s"
                )

    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any] | None = None, *, prefix: str = ""
    ) -> ControllerParams:
        """Validated parameters from a mapping (missing keys: defaults).

        Raises ParameterError naming the offending parameter.
        """
        return _params.from_mapping(cls, values, prefix=prefix)

    @property
    def qdot_max(self) -> float:
        """q̇_max in rad/s."""
        return math.radians(self.qdot_max_deg_s)

    def twist_params(self) -> TwistParams:
        """The force → twist subset as a :class:`TwistParams`."""
        return _subset(TwistParams, self)

    def limit_params(self) -> LimitParams:
        """The limit subset as a :class:`LimitParams`."""
        return _subset(LimitParams, self)


def _subset(cls: type[_P], source: object) -> _P:
    return cls(**{info.name: getattr(source, info.name) for info in _params.describe(cls)})


class StepResult(NamedTuple):
    """Outcome of one cycle (immutable; a named tuple: cheap to build at 1 kHz). Arrays are
    fresh (owned by the caller).

    q_cmd: commanded configuration (rad, (7,)); qdot: (q_cmd − q̂)/Ts (rad/s);
    twist: tip twist commanded to the task [v (m/s); ω (rad/s)], base frame, after the
    workspace limit (NULL_SPACE: the pose-hold feedback twist).
    joint_limit: a joint command was clamped at its position limit (margin band) or q̇ was
    limited to the joint velocity limits (as ``ControllerStatus.joint_limit``);
    velocity_limit: the velocity part of that (q̇ scaled or clipped);
    workspace_limit: the outward tip velocity was removed at the workspace boundary;
    null_space_limit: the reshaping (null-space or learned term) was stopped or slowed at a
    joint limit; input_rejected: the wrench was not a finite 6-vector and was replaced by 0.
    mode: the mode that produced the command; record_index: the record used (LEARNED).
    """

    q_cmd: FloatArray
    qdot: FloatArray
    twist: FloatArray
    joint_limit: bool
    workspace_limit: bool
    null_space_limit: bool
    input_rejected: bool
    velocity_limit: bool = False
    mode: Mode = Mode.NAIVE
    record_index: int | None = None


class LearnedTaskSpaceController:
    """Learned task space control of the endoscope tip (see the module docstring).

    kinematics: the robot model; params: :class:`ControllerParams` (its ``robot_variant``
    and ``endoscope_length`` are for whoever builds ``kinematics``, see :meth:`from_params`);
    q_initial: initial estimate q̂ (rad), inside the URDF limits; mode: initial mode.
    """

    def __init__(
        self,
        kinematics: RobotKinematics,
        params: ControllerParams,
        q_initial: npt.ArrayLike,
        *,
        mode: Mode = Mode.NAIVE,
    ) -> None:
        self._kinematics = kinematics
        self._params = params
        self._handle_rotation = params.handle_rotation
        self._limit_params = params.limit_params()
        self._limits = JointLimits.from_model(
            kinematics.q_min, kinematics.q_max, kinematics.v_max, self._limit_params
        )
        self._ts = params.cycle_time
        self._damping = params.damping
        self._null_space_damping = params.null_space_damping
        self._qdot_max = params.qdot_max
        self._learned = LearnedLaw.from_params(params, kinematics.q_range)  # Eq. (3)–(5)
        self._null_space = NullSpaceLaw.from_params(params)
        self._bounds = self._limits.bounds
        self._zero_wrench = np.zeros(6)
        self._zero_wrench.setflags(write=False)
        # z of the naive law: never read, writable as the laws' z, so one compiled signature
        self._no_reshaping = np.zeros(kinematics.nq)
        self._library: RecordLibrary | None = None
        self._records: tuple[PoseRecord, ...] = ()
        self._state = kinematics.compute(self._check_configuration(q_initial, "q_initial"))
        self._hold_position = self._state.tip_position
        self._hold_rotation = self._state.tip_rotation
        self._mode = Mode.NAIVE
        self._task_mode = Mode.NAIVE
        self.set_mode(mode)
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile (first run on this machine) or load the compiled cycle and record search
        now, not in a control cycle; no state changes."""
        state = self._state
        self._joint_command(state, np.zeros(6), None)
        self._learned.descent(state.q, state.tip_position, state.q, state.tip_position)
        no_poses = np.zeros((1, 3)), np.zeros((1, 9))  # the types of RecordLibrary's arrays
        _kernel.closest_record(*no_poses, 0, state.tip_position, state.tip_flat, 1.0, 1.0)
        no_rows = np.zeros(0, dtype=np.int64)
        _kernel.closest_among(*no_poses, no_rows, state.tip_position, state.tip_flat, 1.0, 1.0)

    def _joint_command(
        self, state: KinematicState, twist: FloatArray, z: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, int]:
        """q̇ = J⁺ ẋ + s(N z) of the laws (``laws.joint_velocity``; z None: naive), the
        limits and q_cmd = q̂ + Ts q̇: ``cycle_kernel.joint_command`` with this controller's
        parameters and bounds."""
        return _kernel.joint_command(
            state.q,
            state.jacobian,
            twist,
            self._no_reshaping if z is None else z,
            z is not None,
            self._damping,  # Eq. (2)
            self._null_space_damping,  # N = I − J⁺ J (Eq. 4)
            self._qdot_max,
            self._ts,
            self._bounds,
            self._limits.uniform_velocity_scaling,
        )

    @classmethod
    def from_params(
        cls, params: ControllerParams, q_initial: npt.ArrayLike, *, mode: Mode = Mode.NAIVE
    ) -> LearnedTaskSpaceController:
        """A controller with kinematics built from ``robot_variant`` and ``endoscope_length``."""
        kinematics = RobotKinematics.from_variant(
            params.robot_variant, endoscope_length=params.endoscope_length
        )
        return cls(kinematics, params, q_initial, mode=mode)

    # -- state -------------------------------------------------------------------------

    @property
    def kinematics(self) -> RobotKinematics:
        """The robot model used by the laws."""
        return self._kinematics

    @property
    def params(self) -> ControllerParams:
        """The parameters the controller was built with."""
        return self._params

    @property
    def joint_limits(self) -> JointLimits:
        """The run-time joint bounds (margin band, URDF limits, velocity limits)."""
        return self._limits

    @property
    def mode(self) -> Mode:
        """Current mode."""
        return self._mode

    @property
    def task_mode(self) -> Mode:
        """The task mode (NAIVE or LEARNED) the red button returns to from NULL_SPACE."""
        return self._task_mode

    @property
    def q(self) -> FloatArray:
        """Estimate q̂ (rad), a copy."""
        return self._state.q.copy()

    @property
    def state(self) -> KinematicState:
        """Kinematics of q̂ (tip pose, Jacobians), base frame."""
        return self._state

    @property
    def hold_pose(self) -> tuple[FloatArray, FloatArray]:
        """Tip pose (position m, rotation) held in NULL_SPACE, captured on entering it."""
        return self._hold_position, self._hold_rotation

    @property
    def record_count(self) -> int:
        """Number of records in the snapshot used by the learned law."""
        return len(self._records)

    def _check_configuration(self, q: npt.ArrayLike, name: str) -> FloatArray:
        arr = self._kinematics.check_configuration(q, name=name)
        outside = (arr < self._limits.hard_lower) | (arr > self._limits.hard_upper)
        if outside.any():
            joint = int(np.argmax(outside))
            raise ParameterError(
                f"{name}: joint {self._kinematics.joint_names[joint]} = {arr[joint]:.6g} rad "
                f"is outside its limits [{self._limits.hard_lower[joint]:.6g}, "
                f"{self._limits.hard_upper[joint]:.6g}]"
            )
        return arr

    def _capture_hold_pose(self) -> None:
        self._hold_position = self._state.tip_position
        self._hold_rotation = self._state.tip_rotation

    # -- commands ------------------------------------------------------------------------

    def set_mode(self, mode: Mode | int | str) -> None:
        """Switch mode (a Mode, its number or its key); entering NULL_SPACE captures the tip
        pose to hold.

        A task mode (NAIVE, LEARNED) also becomes the mode the red button returns to.
        Raises ParameterError for an unknown mode.
        """
        new = Mode.parse(mode)
        if new is Mode.NULL_SPACE:
            if self._mode is not Mode.NULL_SPACE:
                self._capture_hold_pose()
        else:
            self._task_mode = new
        self._mode = new

    def toggle_space(self) -> Mode:
        """Red button: NULL_SPACE ↔ the last task mode. Returns the new mode."""
        self.set_mode(self._task_mode if self._mode is Mode.NULL_SPACE else Mode.NULL_SPACE)
        return self._mode

    def set_configuration(self, q: npt.ArrayLike) -> None:
        """Set q̂ (rad); in NULL_SPACE the new tip pose becomes the one held.

        Raises ValueError (shape), NonFiniteInputError (NaN/inf) or ParameterError (outside
        the URDF limits); the state is unchanged then.
        """
        self._state = self._kinematics.compute(self._check_configuration(q, "q"))
        if self._mode is Mode.NULL_SPACE:
            self._capture_hold_pose()

    def set_records(self, library: RecordLibrary | None) -> None:
        """Use a snapshot (copy) of ``library`` in the learned law; None forgets the records.

        For a large library call ``library.build_index()`` first, off the control thread:
        the snapshot shares that index, else it builds its own here (ms at 10 000 records).

        Raises ParameterError if the library's joint names are not the robot's.
        """
        if library is None or len(library) == 0:
            self._library, self._records = None, ()
            return
        if tuple(library.joint_names) != self._kinematics.joint_names:
            raise ParameterError(
                f"records: library joints {list(library.joint_names)} differ from the "
                f"robot's {list(self._kinematics.joint_names)}"
            )
        snapshot = library.copy()  # shares library's k-d tree index if it has a current one
        snapshot.build_index()  # no-op then, and below the size where a tree pays off
        self._library, self._records = snapshot, snapshot.records

    def make_record(self, stamp_ns: int) -> PoseRecord:
        """The pair (x_rec, q_rec) of the current estimate, for the green button."""
        s = self._state
        return PoseRecord(
            position=s.tip_position, rotation=s.tip_rotation, q=s.q, stamp_ns=stamp_ns
        )

    def _read_wrench(self, wrench: Any) -> tuple[FloatArray, bool]:
        """The wrench as a finite (6,) array, or zeros and True when it is not one."""
        try:
            w = np.asarray(wrench, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            return self._zero_wrench, True
        if w.shape != (6,) or not all(map(math.isfinite, w.tolist())):  # floats: cheaper
            return self._zero_wrench, True
        return w, False

    def step(self, wrench: Any) -> StepResult:
        """One control cycle with the handle wrench [f (N); τ (N·m)] in the handle frame.

        Never raises on a bad wrench (replaced by zero, ``input_rejected``); q̂ ← q_cmd.
        Each law gives the twist ẋ and the reshaping vector z of q̇ = J⁺ ẋ + s(N z)
        (``laws``); J⁺, the projection, the limits and the integration are one compiled
        call (``cycle_kernel.joint_command``).
        """
        state = self._state
        mode = self._mode
        workspace_limit = False
        record_index: int | None = None
        z: FloatArray | None = None  # naive law (Eq. 2): no reshaping
        if mode is Mode.NULL_SPACE:
            w, rejected = self._read_wrench(wrench)
            twist = self._null_space.hold_twist(state, self._hold_position, self._hold_rotation)
            z = self._null_space.reshaping(state, w)
        else:
            try:  # v = c_p R f, ω = c_o R τ; it checks the wrench (once a cycle)
                twist, rejected = wrench_to_twist(wrench, self._params), False
            except (TypeError, ValueError, OverflowError):  # not a finite 6-vector: no force
                twist, rejected = np.zeros(6), True
            workspace_limit = limit_workspace_velocity(
                state.tip_position, twist[:3], self._ts, self._limit_params
            )
            if mode is Mode.LEARNED and self._library is not None:
                record_index = self._library.closest(state.tip_position, state.tip_rotation)
                if record_index is not None:  # Eq. (3)–(5): z = −∇f toward the record
                    record = self._records[record_index]
                    z = self._learned.descent(
                        state.q, state.tip_position, record.q, record.position
                    )
        q_cmd, qdot, flags = self._joint_command(state, twist, z)
        if flags & _kernel.NON_FINITE:  # q_cmd = q̂ and q̇ = 0 already: never emit NaN/inf
            twist = np.zeros(6)
        # q_cmd is finite (the compiled cycle guarantees it): no second check every cycle
        self._state = self._kinematics.compute(q_cmd.copy(), check=False)
        velocity_limit = bool(flags & _kernel.VELOCITY_LIMIT)
        return StepResult(
            q_cmd=q_cmd,
            qdot=qdot,
            twist=twist,
            joint_limit=velocity_limit or bool(flags & _kernel.JOINT_LIMIT),
            workspace_limit=workspace_limit,
            null_space_limit=bool(flags & _kernel.NULL_SPACE_LIMIT),
            input_rejected=rejected,
            velocity_limit=velocity_limit,
            mode=mode,
            record_index=record_index,
        )
