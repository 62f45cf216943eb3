"""Poses as 4×4 transforms: x, y, z (mm) and a, b, c (deg) with R = Rz(a)·Ry(b)·Rx(c).

teleweld's poses use the same Z-Y-X angles as the robot (KUKA's A B C), so a tracked torch
pose and a robot pose read alike.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["matrix_from_pose", "pose_from_matrix", "rotation_angle_deg"]


def matrix_from_pose(pose: Sequence[float]) -> np.ndarray:
    """The 4×4 transform of a pose x, y, z (mm), a, b, c (deg).

    Parameters
    ----------
    pose : sequence of 6 floats
        The pose.

    Returns
    -------
    ndarray, shape (4, 4)
        ``[[R, p], [0, 1]]`` with R = Rz(a)·Ry(b)·Rx(c).
    """
    values = np.asarray(pose, dtype=float)
    if values.shape != (6,) or not np.all(np.isfinite(values)):
        raise ValueError(f"pose must be 6 finite numbers x, y, z, a, b, c, got {pose!r}")
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_euler("ZYX", values[3:], degrees=True).as_matrix()
    matrix[:3, 3] = values[:3]
    return matrix


def pose_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """The pose x, y, z (mm), a, b, c (deg) of a 4×4 transform.

    Parameters
    ----------
    matrix : ndarray, shape (4, 4)
        A rigid transform in mm.

    Returns
    -------
    ndarray, shape (6,)
        The pose (b in [-90, 90] deg).
    """
    r = np.asarray(matrix, dtype=float)
    b = np.arcsin(np.clip(-r[2, 0], -1.0, 1.0))
    if abs(r[2, 0]) < 1.0 - 1e-12:
        a = np.arctan2(r[1, 0], r[0, 0])
        c = np.arctan2(r[2, 1], r[2, 2])
    else:  # b = ±90 deg: only a ∓ c is defined; put it all in a
        a, c = np.arctan2(-r[0, 1], r[1, 1]), 0.0
    return np.concatenate([r[:3, 3], np.degrees([a, b, c])])


def rotation_angle_deg(first: np.ndarray, second: np.ndarray) -> float:
    """The angle of the rotation between two rotation matrices (deg).

    Parameters
    ----------
    first, second : ndarray, shape (3, 3) or (4, 4)
        Rotations (or transforms, whose rotation part is used).

    Returns
    -------
    float
        The angle in [0, 180] deg.
    """
    relative = np.asarray(first)[:3, :3].T @ np.asarray(second)[:3, :3]
    cos = np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.degrees(np.arccos(cos)))
