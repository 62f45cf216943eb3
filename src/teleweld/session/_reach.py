"""The KR 6 R900 sixx in a session: could it drive the path, and what did its joints do.

The KR 6 R900 sixx's reach of a session's commanded path (:func:`reach_report`), placed in
the robot's frame (:func:`robot_path`), and what a simulated robot's joints did in a run
(:func:`executed_report`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["REACH_STEP", "ROBOT_START_POSE", "executed_report", "reach_report", "robot_path"]

REACH_STEP = 5
"""Every this many cycles of the command is driven on the model (50 Hz of a 250 Hz session)."""

ROBOT_START_POSE: tuple[float, ...] = (445.0, 0.0, 700.0, 180.0, 0.0, 180.0)
"""The robot's TCP with zero correction in ``teleweld demo`` (X Y Z mm, A B C deg: 445 mm
in front of A1, 700 mm up, pointing down), and where an offline session's reach report
starts the commanded path unless the cell's ``[rsi] start_pose`` says otherwise. The seam
climbs about 2 mm/s along +z; from here 90 s of it stay clear of the limit switches and of
the stretched arm."""

_MANIPULABILITY_STEP = 5
"""Every this many executed cycles the manipulability is evaluated (a Jacobian each)."""


def robot_path(
    command: np.ndarray,
    session_start: Sequence[float],
    robot_start: Sequence[float] = ROBOT_START_POSE,
) -> np.ndarray:
    """A session's commanded path as the robot drives it: its start plus the correction.

    The cell sends the robot the correction ``command - session_start`` (X Y Z mm, A B C
    deg), and a robot at ``robot_start`` goes to ``robot_start + correction`` (RSI's
    ``RKorr``, absolute). An offline session works in the input device's frame, so its
    commands are placed in the robot's frame this way before the reach is judged.

    Parameters
    ----------
    command : ndarray, shape (N, 6)
        The commanded poses.
    session_start : sequence of 6 floats
        The pose the cell took as the robot's at zero correction.
    robot_start : sequence of 6 floats
        Where the robot's TCP is at zero correction.

    Returns
    -------
    ndarray, shape (N, 6)
        The robot's commanded TCP poses.
    """
    command = np.asarray(command, dtype=float)
    start = np.asarray(session_start, dtype=float)
    robot = np.asarray(robot_start, dtype=float)
    if command.ndim != 2 or command.shape[1] != 6 or start.shape != (6,) or robot.shape != (6,):
        raise ValueError(
            f"command must be (N, 6) and the starts 6 values, got {command.shape}, "
            f"{start.shape}, {robot.shape}"
        )
    return robot + (command - start)


def reach_report(
    command: np.ndarray,
    cycle_time: float,
    *,
    step: int = REACH_STEP,
    tool: Sequence[float] = (0.0,) * 6,
) -> dict[str, Any]:
    """Drive a session's commanded path on the KR 6 R900 sixx model and report its margins.

    The path is subsampled (``step`` cycles apart; the joint speed limits are checked over
    the same interval) and driven by :func:`teleweld.robot.path_reach` (inverse kinematics,
    joint limits, joint speeds); :func:`teleweld.robot.joint_path_margins` gives the smallest
    manipulability and limit-switch margin.

    Parameters
    ----------
    command : ndarray, shape (N, 6)
        The commanded TCP poses X Y Z (mm) A B C (deg) of every cycle in the robot's
        frame (rows with NaN skipped; :func:`robot_path` places an offline session there).
    cycle_time : float
        The robot's cycle (s).
    step : int
        Cycles between driven samples (>= 1).
    tool : sequence of 6 floats
        The TCP the command is for, X Y Z (mm) A B C (deg) from the flange (the cell's
        ``[robot.tool]``; default the flange).

    Returns
    -------
    dict
        ``robot``, ``tool``, ``reachable``, ``samples`` (driven, of ``step`` cycles each),
        ``stop_reason``, ``stop_message``, ``stop_t_s`` and ``stop_pose`` (the commanded
        pose it would stop at; None if reachable), ``min_manipulability``,
        ``min_limit_margin_deg`` and its ``min_limit_margin_axis``; or ``reachable: None``
        with ``error`` when the first pose cannot be driven to.
    """
    if not (isinstance(step, int) and step >= 1):
        raise ValueError(f"step must be an integer >= 1, got {step!r}")
    from teleweld.robot import RobotKinematics, path_reach

    rows = np.flatnonzero(np.all(np.isfinite(command), axis=1))[::step]
    report: dict[str, Any] = {
        "robot": "KUKA KR 6 R900 sixx",
        "tool": [float(v) for v in tool],
        "step_cycles": step,
    }
    if rows.size == 0:
        return {**report, "reachable": None, "error": "no commanded pose"}
    try:
        kinematics = RobotKinematics(tool=tool)
        reach = path_reach(kinematics, command[rows], cycle_time=cycle_time * step)
    except ValueError as exc:
        return {**report, "reachable": None, "error": str(exc)}
    margins = reach.margins
    stop_row = None if reach.reachable else int(rows[min(reach.samples, rows.size - 1)])
    return {
        **report,
        "reachable": reach.reachable,
        "samples": reach.samples,
        "stop_reason": reach.stop_reason,
        "stop_message": reach.stop_message,
        "stop_t_s": None if stop_row is None else (stop_row + 1) * cycle_time,
        "stop_pose": None if stop_row is None else [float(v) for v in command[stop_row]],
        "min_manipulability": None if margins is None else margins.min_manipulability,
        "min_limit_margin_deg": None if margins is None else margins.min_limit_margin_deg,
        "min_limit_margin_axis": None if margins is None else margins.min_limit_margin_axis,
    }


def _microseconds(step_ns: np.ndarray) -> dict[str, float] | None:
    if step_ns.size == 0:
        return None
    p50, p99 = np.percentile(step_ns, [50, 99]) / 1e3
    return {"median": float(p50), "p99": float(p99), "max": float(step_ns.max() / 1e3)}


def executed_report(
    robot: Any, cycle_time: float, *, tool: Sequence[float] = (0.0,) * 6
) -> dict[str, Any]:
    """What a simulated robot did in a run: its joints, its holds, what a cycle cost.

    Parameters
    ----------
    robot : SimulationResult
        The robot simulator's result (:class:`teleweld.robot.SimulationResult`).
    cycle_time : float
        The robot's cycle (s).
    tool : sequence of 6 floats
        The TCP the simulator drove (for the manipulability).

    Returns
    -------
    dict
        ``kinematic`` (whether the joints were driven) and ``step_us`` (the per-cycle cost
        of executing the correction: median, p99, max); with joints also ``cycles``,
        ``min_limit_margin_deg`` / ``_axis`` / ``_t_s``, ``peak_joint_speed_deg_s`` and
        ``joint_speed_limit_deg_s`` per axis, ``peak_speed_share`` (of the rated speed) with
        its ``_axis`` and ``_t_s``, ``min_manipulability``, ``held_cycles`` with
        ``held_reasons`` (``workspace``: the IK did not converge) and ``first_hold``, and
        ``max_deviation_mm`` / ``_deg`` between the pose reached and the commanded one
        (None for a joint correction, which commands no pose).
    """
    from teleweld.robot import RobotKinematics, joint_motion, kuka_angle_between

    report: dict[str, Any] = {
        "kinematic": bool(robot.kinematic),
        "step_us": _microseconds(np.asarray(robot.step_ns)),
    }
    joints = np.asarray(robot.joints, dtype=float)
    if not robot.kinematic or len(joints) == 0:
        return report
    kinematics = RobotKinematics(tool=tool)
    motion = joint_motion(kinematics, joints, cycle_time)
    t = np.asarray(robot.t, dtype=float)
    poses, targets = np.asarray(robot.poses), np.asarray(robot.targets)
    cartesian = np.all(np.isfinite(targets), axis=1)  # NaN rows: a joint (AK) correction
    poses, targets = poses[cartesian], targets[cartesian]
    angles = [kuka_angle_between(a, b) for a, b in zip(poses[:, 3:], targets[:, 3:], strict=True)]
    offsets = np.linalg.norm(poses[:, :3] - targets[:, :3], axis=1)
    sampled = joints[::_MANIPULABILITY_STEP]
    return {
        **report,
        "cycles": len(joints),
        "min_limit_margin_deg": motion.min_limit_margin_deg,
        "min_limit_margin_axis": motion.min_limit_margin_axis,
        "min_limit_margin_t_s": float(t[motion.min_limit_margin_index]),
        "peak_joint_speed_deg_s": list(motion.peak_speed_deg_s),
        "joint_speed_limit_deg_s": list(motion.speed_limit_deg_s),
        "peak_speed_share": motion.peak_speed_share,
        "peak_speed_axis": motion.peak_speed_axis,
        "peak_speed_t_s": float(t[motion.peak_speed_index]),
        "min_manipulability": min(kinematics.manipulability(q) for q in sampled),
        "held_cycles": int(np.count_nonzero(robot.held)),
        "held_reasons": dict(robot.held_reasons),
        "first_hold": robot.first_hold,
        "max_deviation_mm": float(offsets.max()) if offsets.size else None,
        "max_deviation_deg": float(max(angles)) if angles else None,
    }
