"""Sub-pixel marker corners from its four edges.

A corner detector looks at a few pixels around each corner, where the marker's border meets
its inner bits and blur rounds the corner off; at some 50 px of marker that costs a few
tenths of a pixel, mostly inwards, which shows as millimetres of depth. The marker's four
outer edges are long, straight (in an undistorted image) black-to-white steps: locating
each step along many short profiles across the edge (where the profile crosses the grey
half-way between its dark and its light end, which for a symmetrically blurred step is the
edge itself, whatever the lighting), fitting a line to those points by total least squares, and
intersecting neighbouring lines gives the corners with the whole edge's support. Lens
distortion is removed from the edge points first, so the corners come out undistorted
(pose them with zero distortion).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["refine_corners_by_edges"]

_SAMPLES = 14  # profiles per edge
_END_MARGIN = 0.15  # fraction of the edge left out at each end (the corners' neighbourhood)
_HALF_RANGE_PX = 3.0
_STEP_PX = 0.25


def _line(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Total-least-squares line n·p = d through points (n unit normal)."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre)
    normal = vt[1]
    return normal, float(normal @ centre)


def refine_corners_by_edges(
    grey: np.ndarray,
    corners: np.ndarray,
    camera_matrix: np.ndarray,
    distortion: np.ndarray,
) -> np.ndarray | None:
    """The marker's corners from line fits to its four outer edges, undistorted.

    Parameters
    ----------
    grey : ndarray, shape (H, W), uint8
        The image.
    corners : ndarray, shape (4, 2)
        Approximate corners in ArUco order (clockwise in the image from top-left).
    camera_matrix : ndarray, shape (3, 3)
        The camera matrix.
    distortion : ndarray
        Its distortion coefficients.

    Returns
    -------
    ndarray, shape (4, 2) or None
        Refined corners in undistorted pixel coordinates, or None if an edge could not be
        located (too short, out of the image, no step found).
    """
    corners = np.asarray(corners, dtype=float).reshape(4, 2)
    centre = corners.mean(axis=0)
    offsets = np.arange(-_HALF_RANGE_PX, _HALF_RANGE_PX + _STEP_PX / 2, _STEP_PX)
    along = np.linspace(_END_MARGIN, 1 - _END_MARGIN, _SAMPLES)
    lines = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        direction = b - a
        length = float(np.hypot(*direction))
        if length < 8.0:
            return None
        normal = np.array([direction[1], -direction[0]]) / length
        if normal @ (a - centre) < 0:
            normal = -normal  # pointing outwards, from black to white
        base = a + along[:, None] * direction  # (S, 2)
        points = base[:, None, :] + offsets[None, :, None] * normal  # (S, P, 2)
        map_x = points[..., 0].astype(np.float32)
        map_y = points[..., 1].astype(np.float32)
        profile = cv2.remap(grey, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        values = profile.astype(float)
        dark = values[:, :2].mean(axis=1)
        light = values[:, -2:].mean(axis=1)
        level = (dark + light) / 2.0
        above = values >= level[:, None]
        first = np.argmax(above, axis=1)  # first sample at or above the middle grey
        inside = (light - dark > 20.0) & (first > 0) & above[np.arange(len(first)), first]
        if inside.sum() < _SAMPLES // 2:
            return None
        rows = np.flatnonzero(inside)
        v0 = values[rows, first[rows] - 1]
        v1 = values[rows, first[rows]]
        fraction = (level[rows] - v0) / np.maximum(v1 - v0, 1e-9)
        where = offsets[first[rows] - 1] + np.clip(fraction, 0.0, 1.0) * _STEP_PX
        edge = base[rows] + where[:, None] * normal
        undistorted = cv2.undistortPoints(
            edge.reshape(-1, 1, 2), camera_matrix, distortion, P=camera_matrix
        ).reshape(-1, 2)
        lines.append(_line(undistorted))
    refined = np.empty((4, 2))
    for i in range(4):
        (n1, d1), (n0, d0) = lines[i], lines[i - 1]  # corner i: edges i-1 and i meet
        system = np.array([n0, n1])
        if abs(np.linalg.det(system)) < 1e-6:
            return None
        refined[i] = np.linalg.solve(system, [d0, d1])
    return refined
