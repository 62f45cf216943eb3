"""Whether a commanded path stays within the robot's reach, and how close it came to trouble.

For a session summary or a demo report: :func:`path_reach` drives the robot's model along a
commanded Cartesian path exactly as :class:`~teleweld.robot.KinematicDrive` would (inverse
kinematics from the previous joint angles, limit switches, singularities, joint speeds) and
:func:`joint_path_margins` measures a joint-space path: the smallest manipulability
(Yoshikawa's sqrt(det(J Jᵀ)), zero at a singularity) and the smallest distance to a
software limit switch, with where they happened. :func:`joint_motion` measures what a
robot's joints did, cycle by cycle: the nearest approach to a limit switch and the fastest
turn of each axis against its rated speed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from teleweld.robot._drive import KinematicDrive
from teleweld.robot._kinematics import RobotKinematics

__all__ = [
    "JointMotion",
    "PathMargins",
    "PathReach",
    "joint_motion",
    "joint_path_margins",
    "path_reach",
]

_AXES = tuple(f"A{i}" for i in range(1, 7))


@dataclass(frozen=True)
class PathMargins:
    """How close a joint path came to a singularity and to the limit switches.

    Attributes
    ----------
    min_manipulability : float
        Smallest Yoshikawa manipulability along the path (m and rad; 0 is singular).
    min_manipulability_index : int
        The sample where it occurred.
    min_limit_margin_deg : float
        Smallest distance of any joint to its nearer limit switch (deg; < 0 is beyond).
    min_limit_margin_axis : str
        The joint (``"A5"``).
    min_limit_margin_index : int
        The sample where it occurred.
    """

    min_manipulability: float
    min_manipulability_index: int
    min_limit_margin_deg: float
    min_limit_margin_axis: str
    min_limit_margin_index: int

    def summary(self) -> dict[str, float | int | str]:
        """JSON-ready values."""
        return {
            "min_manipulability": self.min_manipulability,
            "min_manipulability_index": self.min_manipulability_index,
            "min_limit_margin_deg": self.min_limit_margin_deg,
            "min_limit_margin_axis": self.min_limit_margin_axis,
            "min_limit_margin_index": self.min_limit_margin_index,
        }


@dataclass(frozen=True)
class PathReach:
    """The outcome of driving a commanded path on the robot's model.

    Attributes
    ----------
    reachable : bool
        The whole path could be driven.
    samples : int
        Samples of the path driven before a stop (all of them if reachable).
    stop_reason : str
        ``""`` or one of :data:`~teleweld.robot.STOP_REASONS`.
    stop_message : str
        The controller's message at the stop (``""`` if reachable).
    joints : ndarray, shape (samples, 6)
        The joint angles driven (deg).
    margins : PathMargins or None
        Manipulability and limit margins over the driven part (None if nothing was driven).
    """

    reachable: bool
    samples: int
    stop_reason: str
    stop_message: str
    joints: np.ndarray
    margins: PathMargins | None

    def summary(self) -> dict[str, object]:
        """JSON-ready values (without the joint path)."""
        return {
            "reachable": self.reachable,
            "samples": self.samples,
            "stop_reason": self.stop_reason,
            "stop_message": self.stop_message,
            "margins": None if self.margins is None else self.margins.summary(),
        }


@dataclass(frozen=True)
class JointMotion:
    """What a robot's joints did along a sampled path (e.g. every 4 ms cycle of a run).

    Attributes
    ----------
    min_limit_margin_deg : float
        Smallest distance of any joint to its nearer software limit switch (deg).
    min_limit_margin_axis : str
        The joint (``"A5"``).
    min_limit_margin_index : int
        The sample where it occurred.
    peak_speed_deg_s : tuple of 6 floats
        Each axis's fastest turn between two samples, ``|Δq| / cycle_time`` (deg/s).
    speed_limit_deg_s : tuple of 6 floats
        Each axis's rated speed (deg/s).
    peak_speed_share : float
        The largest ``peak / limit`` over the axes (1 is at the limit).
    peak_speed_axis : str
        The axis of that share.
    peak_speed_index : int
        The sample that ends the fastest step of that axis (0 with a single sample).
    """

    min_limit_margin_deg: float
    min_limit_margin_axis: str
    min_limit_margin_index: int
    peak_speed_deg_s: tuple[float, ...]
    speed_limit_deg_s: tuple[float, ...]
    peak_speed_share: float
    peak_speed_axis: str
    peak_speed_index: int


def joint_motion(kinematics: RobotKinematics, joints: np.ndarray, cycle_time: float) -> JointMotion:
    """The limit-switch margin and the axis speeds a joint path reached.

    Parameters
    ----------
    kinematics : RobotKinematics
        The robot's model (its limit switches and rated axis speeds).
    joints : ndarray, shape (N, 6)
        Joint angles A1..A6 (deg), one row per sample, N >= 1.
    cycle_time : float
        Seconds between samples (> 0).

    Returns
    -------
    JointMotion
        The worst margin and the speed peaks.
    """
    path = np.asarray(joints, dtype=float)
    if path.ndim != 2 or path.shape[1] != 6 or len(path) == 0:
        raise ValueError(f"joints must have shape (N >= 1, 6), got {path.shape}")
    if not (np.isfinite(cycle_time) and cycle_time > 0):
        raise ValueError(f"cycle_time must be > 0 s, got {cycle_time}")
    margins = np.minimum(path - kinematics.lower, kinematics.upper - path)
    k_l, axis_l = np.unravel_index(int(np.argmin(margins)), margins.shape)
    if len(path) > 1:
        speed = np.abs(np.diff(path, axis=0)) / cycle_time
        peak, at = speed.max(axis=0), speed.argmax(axis=0) + 1
    else:
        peak, at = np.zeros(6), np.zeros(6, dtype=int)
    share = peak / kinematics.speed
    axis_s = int(np.argmax(share))
    return JointMotion(
        min_limit_margin_deg=float(margins[k_l, axis_l]),
        min_limit_margin_axis=_AXES[int(axis_l)],
        min_limit_margin_index=int(k_l),
        peak_speed_deg_s=tuple(float(v) for v in peak),
        speed_limit_deg_s=tuple(float(v) for v in kinematics.speed),
        peak_speed_share=float(share[axis_s]),
        peak_speed_axis=_AXES[axis_s],
        peak_speed_index=int(at[axis_s]),
    )


def joint_path_margins(kinematics: RobotKinematics, joints: np.ndarray) -> PathMargins:
    """Smallest manipulability and limit-switch margin along a joint path.

    Parameters
    ----------
    kinematics : RobotKinematics
        The robot's model.
    joints : ndarray, shape (N, 6)
        Joint angles A1..A6 (deg), N >= 1.

    Returns
    -------
    PathMargins
        The minima and where they occurred.
    """
    path = np.asarray(joints, dtype=float)
    if path.ndim != 2 or path.shape[1] != 6 or len(path) == 0:
        raise ValueError(f"joints must have shape (N >= 1, 6), got {path.shape}")
    manipulability = np.array([kinematics.manipulability(q) for q in path])
    margins = np.array([kinematics.joint_limit_margin(q) for q in path])
    k_m = int(np.argmin(manipulability))
    k_l, axis = np.unravel_index(int(np.argmin(margins)), margins.shape)
    return PathMargins(
        float(manipulability[k_m]), k_m, float(margins[k_l, axis]), _AXES[int(axis)], int(k_l)
    )


def path_reach(
    kinematics: RobotKinematics,
    poses: np.ndarray,
    *,
    start_joints: Sequence[float] | None = None,
    cycle_time: float = 0.004,
) -> PathReach:
    """Drive a commanded Cartesian path on the model and report where it would stop.

    Parameters
    ----------
    kinematics : RobotKinematics
        The robot's model (with its tool).
    poses : ndarray, shape (N, 6)
        The commanded TCP poses X Y Z (mm) A B C (deg), one per robot cycle; the first is
        the start.
    start_joints : sequence of 6 floats, optional
        The configuration to start the IK from (default the robot's home).
    cycle_time : float
        Seconds between samples, for the joint speed limits.

    Returns
    -------
    PathReach
        Whether the path is reachable, the stop if not, and the margins.

    Raises
    ------
    ValueError
        If the path's first pose cannot be driven to.
    """
    path = np.asarray(poses, dtype=float)
    if path.ndim != 2 or path.shape[1] != 6 or len(path) == 0:
        raise ValueError(f"poses must have shape (N >= 1, 6), got {path.shape}")
    drive = KinematicDrive(
        kinematics, start_pose=path[0], start_joints=start_joints, cycle_time=cycle_time
    )
    driven = [drive.joints.copy()]
    reason = message = ""
    for pose in path[1:]:
        stop = drive.move(pose - drive.start_pose)
        if stop is not None:
            reason, message = stop.reason, stop.message
            break
        driven.append(drive.joints.copy())
    joints = np.array(driven)
    return PathReach(
        reachable=not reason,
        samples=len(joints),
        stop_reason=reason,
        stop_message=message,
        joints=joints,
        margins=joint_path_margins(kinematics, joints),
    )
