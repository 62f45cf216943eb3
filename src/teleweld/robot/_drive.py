"""How the controller executes RSI corrections on a robot with joints. No sockets here.

Each interpolation cycle the controller turns the correction in effect into joint angles
and checks them as KUKA's controller does before it moves: a Cartesian correction
(``RKorr``) goes through the inverse kinematics from the current joint angles; a joint
correction (``AK``) is added to the joint angles at the start. The motion stops, with one
line saying why, when the pose is out of reach, a joint would pass its software limit
switch, the arm would pass through a singularity, or a joint would have to turn faster
than its maximum speed within the cycle. :class:`KinematicDrive` is that per-cycle step,
used by :class:`~teleweld.robot.RobotSimulator`; :class:`JointCorrector` is the same
step on the external system's side, turning Cartesian commands into ``AK`` corrections.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from teleweld.robot._kinematics import (
    KR6_R900_HOME,
    IkStatus,
    RobotKinematics,
    kuka_pose_from_matrix,
)

__all__ = [
    "DEFAULT_KINEMATIC_START_POSE",
    "STOP_REASONS",
    "DriveStop",
    "JointCorrector",
    "KinematicDrive",
]

DEFAULT_KINEMATIC_START_POSE: tuple[float, ...] = (500.0, 0.0, 600.0, 180.0, 0.0, 180.0)
"""Start TCP pose X Y Z (mm) A B C (deg) of a kinematic robot-sim: flange pointing down in
front of the robot, from where ±300 mm in Y and Z (serve's default correction limit) stay
in reach, clear of the singularities and the limit switches."""

STOP_REASONS: tuple[str, ...] = ("workspace", "joint-limit", "singular", "speed")
"""Why a :class:`KinematicDrive` stopped: out of reach, a software limit switch, a
singularity, or a joint speed limit."""

_AXES = tuple(f"A{i}" for i in range(1, 7))
_IK_REASON = {
    IkStatus.WORKSPACE: "workspace",
    IkStatus.JOINT_LIMIT: "joint-limit",
    IkStatus.SINGULAR: "singular",
}


@dataclass(frozen=True)
class DriveStop:
    """The robot stopped instead of moving.

    Attributes
    ----------
    reason : str
        One of :data:`STOP_REASONS`.
    message : str
        The controller's message, e.g. ``"Software limit switch +A5 (120.4 deg > 120 deg)"``.
    """

    reason: str
    message: str


class KinematicDrive:
    """The robot's joints driven by RSI corrections, one interpolation cycle at a time.

    Parameters
    ----------
    kinematics : RobotKinematics
        The robot's model (with the tool).
    kind : {"cartesian", "joint"}
        ``cartesian``: a correction is X Y Z (mm) A B C (deg) added to the start pose;
        ``joint``: a correction is A1..A6 (deg) added to the start joint angles.
    start_pose : sequence of 6 floats, optional
        The TCP pose at the start; default :data:`DEFAULT_KINEMATIC_START_POSE` unless
        ``start_joints`` is given.
    start_joints : sequence of 6 floats, optional
        Joint angles at the start (deg). With ``start_pose`` they pick the configuration
        (the IK starts there); alone they set the start pose by forward kinematics.
    cycle_time : float
        Seconds per cycle, for the joint speed check (> 0).

    Raises
    ------
    ValueError
        If the start cannot be driven to (the robot's message says why).
    """

    def __init__(
        self,
        kinematics: RobotKinematics,
        *,
        kind: str = "cartesian",
        start_pose: Sequence[float] | None = None,
        start_joints: Sequence[float] | None = None,
        cycle_time: float = 0.004,
    ) -> None:
        if kind not in ("cartesian", "joint"):
            raise ValueError(f"kind must be 'cartesian' or 'joint', got {kind!r}")
        if not (math.isfinite(cycle_time) and cycle_time > 0):
            raise ValueError(f"cycle_time must be > 0 s, got {cycle_time}")
        self.kinematics = kinematics
        self.kind = kind
        self.cycle_time = float(cycle_time)
        if start_pose is None and start_joints is not None:
            joints = np.asarray(start_joints, dtype=float)
            problem = kinematics.singularity(joints) or self._limit_message(joints)
            if problem:
                raise ValueError(f"start joints {list(joints)}: {problem}")
        else:
            pose = DEFAULT_KINEMATIC_START_POSE if start_pose is None else start_pose
            seed = KR6_R900_HOME if start_joints is None else start_joints
            solution = kinematics.inverse(pose, seed)
            if not solution.ok:
                raise ValueError(f"start pose {list(pose)}: {solution.message}")
            joints = solution.joints
        self.start_joints = np.array(joints, dtype=float)
        self.start_pose = kinematics.forward(self.start_joints)
        self.joints = self.start_joints.copy()
        self.pose = self.start_pose.copy()
        self._max_step = kinematics.speed * self.cycle_time
        self._last: tuple[float, ...] | None = (0.0,) * 6
        self._refused: tuple[tuple[float, ...], DriveStop] | None = None

    def _limit_message(self, joints: np.ndarray) -> str:
        kin = self.kinematics
        for axis, value, low, high in zip(_AXES, joints, kin.lower, kin.upper, strict=True):
            if value > high:
                return f"Software limit switch +{axis} ({value:.1f} deg > {high:g} deg)"
            if value < low:
                return f"Software limit switch -{axis} ({value:.1f} deg < {low:g} deg)"
        return ""

    def move(self, correction: Sequence[float]) -> DriveStop | None:
        """Execute one cycle's correction in effect.

        Parameters
        ----------
        correction : sequence of 6 floats
            The total correction from the start (after the robot's correction limit).

        Returns
        -------
        DriveStop or None
            None if the robot moved (:attr:`joints` and :attr:`pose` are updated), else
            why it stopped (they keep the last reached values). The same correction
            asked again from the same joints gets the same answer without a second IK.
        """
        values = tuple(float(v) for v in correction)
        if values == self._last:
            return None
        if self._refused is not None and self._refused[0] == values:
            return self._refused[1]
        stop = self._move(values)
        self._refused = None if stop is None else (values, stop)
        return stop

    def _move(self, values: tuple[float, ...]) -> DriveStop | None:
        target = self.start_pose + np.asarray(values)
        reached = None  # the TCP at the new joints, when the IK has it already
        if self.kind == "joint":
            joints = self.start_joints + np.asarray(values)
            message = self._limit_message(joints)
            if message:
                return DriveStop("joint-limit", message)
        else:
            solution = self.kinematics.inverse(target, self.joints, max_iterations=50)
            if not solution.ok:
                return DriveStop(_IK_REASON[solution.status], solution.message)
            joints, reached = solution.joints, solution.matrix
        step = np.abs(joints - self.joints)
        over = np.flatnonzero(step > self._max_step)
        if len(over):
            i = int(over[0])
            speed = step[i] / self.cycle_time
            return DriveStop(
                "speed",
                f"Velocity limit {_AXES[i]}: the correction needs {speed:.0f} deg/s, "
                f"the axis turns at most {self.kinematics.speed[i]:g} deg/s",
            )
        self.joints = joints
        if reached is None:
            pose = self.kinematics.forward(joints)
        else:
            pose = kuka_pose_from_matrix(reached)
        # A B C as near the commanded (or the last) angles as a turn allows: no ±180 flips.
        reference = target[3:] if self.kind == "cartesian" else self.pose[3:]
        pose[3:] = reference + (pose[3:] - reference + 180.0) % 360.0 - 180.0
        self.pose = pose
        self._last = values
        return None


class JointCorrector:
    """The external system's side of a joint-correction (``AK``) robot.

    teleweld commands Cartesian offsets from the start pose; a robot configured for joint
    corrections wants ``AK A1..A6`` (deg) from its start joint angles instead. The corrector
    turns each cycle's Cartesian offset into joint angles by the inverse kinematics from the
    previous cycle's (:class:`KinematicDrive`), and the joint correction is their
    difference to the start. When the offset cannot be driven (workspace, limit switch,
    singularity, speed) the last correction is held and the reason is returned, for an
    alarm -- the robot never receives a jump.

    Parameters
    ----------
    kinematics : RobotKinematics
        The robot's model with the tool.
    start_joints : sequence of 6 floats
        The robot's joint angles when the correction is zero (its first ``AIPos``).
    cycle_time : float
        Seconds per cycle, for the speed limits.
    """

    def __init__(
        self,
        kinematics: RobotKinematics,
        start_joints: Sequence[float],
        *,
        cycle_time: float = 0.004,
    ) -> None:
        self.drive = KinematicDrive(kinematics, start_joints=start_joints, cycle_time=cycle_time)
        self.correction: tuple[float, ...] = (0.0,) * 6
        self.stop: DriveStop | None = None

    @property
    def start_pose(self) -> np.ndarray:
        """The TCP pose at zero correction (forward kinematics of the start joints)."""
        return self.drive.start_pose

    def update(self, offset: Sequence[float]) -> tuple[float, ...]:
        """The joint correction for one cycle's Cartesian offset.

        Parameters
        ----------
        offset : sequence of 6 floats
            X Y Z (mm) A B C (deg) from the start pose; NaN holds the last correction.

        Returns
        -------
        tuple of 6 floats
            AK A1..A6 (deg) from the start joints. :attr:`stop` says why it was held, if
            it was.
        """
        values = np.asarray(offset, dtype=float)
        if values.shape != (6,):
            raise ValueError(f"offset must have 6 values X Y Z A B C, got {offset!r}")
        if not np.all(np.isfinite(values)):
            return self.correction
        self.stop = self.drive.move(values)
        if self.stop is None:
            self.correction = tuple(float(v) for v in self.drive.joints - self.drive.start_joints)
        return self.correction
