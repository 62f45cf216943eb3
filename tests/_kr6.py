"""An independent forward kinematics of the KR 6 R900 sixx for tests: scipy, not pinocchio.

Written from KUKA's published dimensions (mm): A2 400 above the floor plate and 25 in
front of A1, upper arm 455, A3 to A4 offset 35, forearm 420 to the wrist point, 80 from
there to the flange. With all joints at 0 the arm is stretched forward along +X; A1, A4
and A6 turn about -z, -x, -x (KUKA's signs), A2, A3 and A5 about +y; the flange frame is
the last link's turned by +90 deg about y (flange z along the forearm). Poses are X Y Z
(mm) and A B C (deg) with R = Rz(A)·Ry(B)·Rx(C), scipy's intrinsic ``"ZYX"``.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

H1, A2, L2, A3, L3, L4 = 400.0, 25.0, 455.0, 35.0, 420.0, 80.0
_CHAIN = (  # (joint axis, offset of the joint from the previous one, mm)
    ((0, 0, -1), (0, 0, H1)),
    ((0, 1, 0), (A2, 0, 0)),
    ((0, 1, 0), (L2, 0, 0)),
    ((-1, 0, 0), (0, 0, A3)),
    ((0, 1, 0), (L3, 0, 0)),
    ((-1, 0, 0), (L4, 0, 0)),
)


def tcp_matrix(joints, tool=(0.0,) * 6) -> np.ndarray:
    """The TCP's 4×4 transform (mm) at joints A1..A6 (deg) with a ``$TOOL`` frame."""
    rotation, position = Rotation.identity(), np.zeros(3)
    for (axis, offset), angle in zip(_CHAIN, joints, strict=True):
        position = position + rotation.apply(offset)
        rotation = rotation * Rotation.from_rotvec(np.radians(angle) * np.asarray(axis, float))
    rotation = rotation * Rotation.from_euler("y", 90, degrees=True)
    position = position + rotation.apply(tool[:3])
    rotation = rotation * Rotation.from_euler("ZYX", tool[3:], degrees=True)
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = rotation.as_matrix(), position
    return matrix


def tcp_pose(joints, tool=(0.0,) * 6) -> np.ndarray:
    """X Y Z (mm) A B C (deg) of the TCP (A B C from scipy's ``as_euler("ZYX")``)."""
    matrix = tcp_matrix(joints, tool)
    with warnings.catch_warnings():  # at B = ±90 deg scipy warns and sets C = 0: still exact
        warnings.simplefilter("ignore", UserWarning)
        abc = Rotation.from_matrix(matrix[:3, :3]).as_euler("ZYX", degrees=True)
    return np.concatenate([matrix[:3, 3], abc])


def angle_between(abc_1, abc_2) -> float:
    """The rotation (deg) between two KUKA orientations, by scipy."""
    r1 = Rotation.from_euler("ZYX", abc_1, degrees=True)
    r2 = Rotation.from_euler("ZYX", abc_2, degrees=True)
    return float(np.degrees((r1.inv() * r2).magnitude()))
