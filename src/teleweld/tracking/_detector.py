"""Marker pose from one image: ArUco detection, IPPE pose, and the gates behind it.

:class:`MarkerTracker` finds a square ArUco marker of known size in a camera image
(:class:`cv2.aruco.ArucoDetector`, corners refined to sub-pixel), computes its pose with
:func:`cv2.solvePnPGeneric` and ``SOLVEPNP_IPPE_SQUARE`` (Collins and Bartoli's infinitesimal
plane-based pose, made for a square; the corners first refined by line fits to the
marker's edges: both of its solutions are returned, the one with the
lower reprojection error is kept, and when the two are about as good the one nearer the
last accepted pose), and maps it to the torch's pose in the cell frame:

    T_world_tool = T_world_camera · T_camera_marker · T_marker_tool.

Two gates keep bad measurements out of the filter: the *reprojection gate* refuses a pose
whose corners reproject worse than ``max_reprojection_px`` (a marker partly hidden, blurred
past use, or seen at a grazing angle), and the *jump gate* refuses a pose further than
``max_jump_mm`` / ``max_jump_deg`` from the last accepted one (a mirror image, a wrong
IPPE branch, another marker of the same id) unless the last accepted pose is older than
``max_gap_s``. Every frame's outcome is one of :data:`FRAME_STATUSES` and is counted.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np

from teleweld.tracking._calibration import CameraCalibration
from teleweld.tracking._edges import refine_corners_by_edges
from teleweld.tracking._frames import pose_from_matrix, rotation_angle_deg

__all__ = [
    "FRAME_STATUSES",
    "MarkerTracker",
    "TrackedFrame",
    "TrackerParams",
    "TrackerReport",
    "aruco_dictionary",
]

FRAME_STATUSES: tuple[str, ...] = ("ok", "no-marker", "reprojection", "jump")
"""What became of a frame: a pose, no marker seen, refused by the reprojection gate, or
refused by the jump gate."""


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """OpenCV's predefined ArUco dictionary by name (``"DICT_4X4_50"``).

    Parameters
    ----------
    name : str
        The name of a ``cv2.aruco.DICT_*`` constant.

    Returns
    -------
    cv2.aruco.Dictionary
        The dictionary.
    """
    value = getattr(cv2.aruco, name, None) if name.startswith("DICT_") else None
    if not isinstance(value, int):
        raise ValueError(f"unknown ArUco dictionary {name!r}; use e.g. DICT_4X4_50, DICT_5X5_100")
    return cv2.aruco.getPredefinedDictionary(value)


@dataclass(frozen=True)
class TrackerParams:
    """Parameters of :class:`MarkerTracker`.

    Attributes
    ----------
    marker_mm : float
        Side of the marker's black square (mm, > 0).
    marker_id : int or None
        The marker to track; None takes the lowest id in view.
    dictionary : str
        The ArUco dictionary (``cv2.aruco`` constant name).
    max_reprojection_px : float
        Reprojection gate: largest RMS corner error (px, > 0).
    max_jump_mm : float
        Jump gate: largest position change from the last accepted pose (mm, > 0); the
        default, 40 mm in one 20 ms frame, is 2 m/s.
    max_jump_deg : float
        Jump gate: largest rotation from the last accepted pose (deg, > 0).
    max_gap_s : float
        After this long without an accepted pose the jump gate starts afresh (s, > 0).
    refine_edges : bool
        Refine the detected corners by line fits to the marker's four edges
        (:func:`~teleweld.tracking._edges.refine_corners_by_edges`); falls back to the
        detector's corners when an edge cannot be located.
    """

    marker_mm: float = 40.0
    marker_id: int | None = None
    dictionary: str = "DICT_4X4_50"
    max_reprojection_px: float = 1.5
    max_jump_mm: float = 40.0
    max_jump_deg: float = 25.0
    max_gap_s: float = 0.5
    refine_edges: bool = True

    def __post_init__(self) -> None:
        for name in ("marker_mm", "max_reprojection_px", "max_jump_mm", "max_jump_deg"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.max_gap_s) and self.max_gap_s > 0):
            raise ValueError(f"max_gap_s must be > 0 s, got {self.max_gap_s!r}")
        if self.marker_id is not None and not (
            isinstance(self.marker_id, int) and self.marker_id >= 0
        ):
            raise ValueError(f"marker_id must be an integer >= 0 or None, got {self.marker_id!r}")
        aruco_dictionary(self.dictionary)


@dataclass(frozen=True)
class TrackedFrame:
    """The outcome of one camera frame.

    Attributes
    ----------
    t : float
        Capture time (s, the caller's clock).
    status : str
        One of :data:`FRAME_STATUSES`.
    pose : ndarray or None
        The torch pose x, y, z (mm), a, b, c (deg) in the cell frame when ``status`` is
        ``"ok"``.
    matrix : ndarray or None
        The same as a 4×4 transform.
    reprojection_px : float
        RMS corner reprojection error of the chosen IPPE solution (NaN without a marker).
    corners : ndarray or None
        The marker's four image corners (px), shape (4, 2), for drawing its outline.
    """

    t: float
    status: str
    pose: np.ndarray | None = None
    matrix: np.ndarray | None = None
    reprojection_px: float = math.nan
    corners: np.ndarray | None = None


@dataclass(frozen=True)
class TrackerReport:
    """What a tracker saw so far.

    Attributes
    ----------
    frames : int
        Frames looked at.
    counts : mapping of str to int
        Frames per status of :data:`FRAME_STATUSES`.
    """

    frames: int
    counts: Mapping[str, int] = field(default_factory=dict)

    @property
    def tracked(self) -> int:
        """Frames with an accepted pose."""
        return int(self.counts.get("ok", 0))

    def summary(self) -> str:
        """One line: frames, poses, and each kind of loss."""
        parts = ", ".join(f"{s} {self.counts.get(s, 0)}" for s in FRAME_STATUSES[1:])
        return f"{self.frames} frames, {self.tracked} poses; lost: {parts}"


class MarkerTracker:
    """Track one ArUco marker's pose, frame by frame, through both gates.

    Parameters
    ----------
    calibration : CameraCalibration
        The camera's intrinsics; images must have its size.
    params : TrackerParams, optional
        Marker and gate parameters.
    world_from_camera : ndarray, shape (4, 4), optional
        The camera in the cell frame (mm); default the camera frame itself.
    marker_from_tool : ndarray, shape (4, 4), optional
        The torch's reference point in the marker's frame (mm); default the marker centre
        (marker frame: x right, y up, z out of the printed face).
    """

    def __init__(
        self,
        calibration: CameraCalibration,
        params: TrackerParams | None = None,
        *,
        world_from_camera: np.ndarray | None = None,
        marker_from_tool: np.ndarray | None = None,
    ) -> None:
        self.calibration = calibration
        self.params = params if params is not None else TrackerParams()
        self.world_from_camera = _transform(world_from_camera, "world_from_camera")
        self.marker_from_tool = _transform(marker_from_tool, "marker_from_tool")
        detector_params = cv2.aruco.DetectorParameters()
        detector_params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(
            aruco_dictionary(self.params.dictionary), detector_params
        )
        half = self.params.marker_mm / 2.0
        self._object = np.array(
            [[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0]]
        )
        self._counts: Counter[str] = Counter()
        self._last: np.ndarray | None = None
        self._last_t = -math.inf

    def report(self) -> TrackerReport:
        """Counts of every frame's outcome so far."""
        return TrackerReport(sum(self._counts.values()), dict(self._counts))

    def _count(self, frame: TrackedFrame) -> TrackedFrame:
        self._counts[frame.status] += 1
        return frame

    def detect(self, image: np.ndarray) -> np.ndarray | None:
        """The tracked marker's corners (4, 2) in ``image``, or None if it is not in view.

        Parameters
        ----------
        image : ndarray
            A grey (H, W) or BGR (H, W, 3) uint8 image of the calibration's size.

        Returns
        -------
        ndarray or None
            Corners in ArUco order (top-left, top-right, bottom-right, bottom-left).
        """
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        height, width = image.shape[:2]
        if (width, height) != self.calibration.image_size:
            raise ValueError(
                f"image is {width}x{height} but the calibration is for "
                f"{self.calibration.image_size[0]}x{self.calibration.image_size[1]}"
            )
        corners, ids, _ = self._detector.detectMarkers(image)
        if ids is None or len(ids) == 0:
            return None
        flat = ids.ravel()
        wanted = self.params.marker_id
        if wanted is None:
            index = int(np.argmin(flat))
        else:
            hits = np.flatnonzero(flat == wanted)
            if len(hits) == 0:
                return None
            index = int(hits[0])
        return np.asarray(corners[index], dtype=float).reshape(4, 2)

    def track(self, image: np.ndarray, t: float) -> TrackedFrame:
        """Detect, solve and gate one frame.

        Parameters
        ----------
        image : ndarray
            The frame (grey or BGR, uint8).
        t : float
            Its capture time (s).

        Returns
        -------
        TrackedFrame
            The outcome (also counted in :meth:`report`).
        """
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        corners = self.detect(grey)
        if corners is None:
            return self._count(TrackedFrame(t, "no-marker"))
        if self.params.refine_edges:
            cal = self.calibration
            refined = refine_corners_by_edges(grey, corners, cal.camera_matrix, cal.distortion)
            if refined is not None:
                return self.from_corners(refined, t, undistorted=True)
        return self.from_corners(corners, t)

    def from_corners(
        self, corners: np.ndarray, t: float, *, undistorted: bool = False
    ) -> TrackedFrame:
        """Solve and gate a pose from four detected corners (px, ArUco order).

        Parameters
        ----------
        corners : ndarray, shape (4, 2)
            The corners.
        t : float
            Capture time (s).
        undistorted : bool
            The corners are already free of lens distortion (solve without it).

        Returns
        -------
        TrackedFrame
            The outcome (also counted in :meth:`report`).
        """
        cal = self.calibration
        points = np.asarray(corners, dtype=np.float64).reshape(4, 1, 2)
        count, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            self._object,
            points,
            cal.camera_matrix,
            np.zeros(5) if undistorted else cal.distortion,
            flags=cv2.SOLVEPNP_IPPE_SQUARE,
        )
        candidates = []
        for i in range(int(count)):
            camera_from_marker = np.eye(4)
            camera_from_marker[:3, :3] = cv2.Rodrigues(rvecs[i])[0]
            camera_from_marker[:3, 3] = np.asarray(tvecs[i]).ravel()
            world = self.world_from_camera @ camera_from_marker @ self.marker_from_tool
            candidates.append((float(np.asarray(errors).ravel()[i]), world))
        candidates.sort(key=lambda c: c[0])
        error, world = candidates[0]
        if self._last is not None and len(candidates) > 1 and candidates[1][0] < 1.5 * error + 0.05:
            # Both IPPE branches fit the corners about as well: keep the nearer one.
            error, world = min(
                candidates[:2],
                key=lambda c: rotation_angle_deg(c[1], self._last),  # type: ignore[arg-type]
            )
        outline = np.asarray(corners, dtype=float).reshape(4, 2)
        if not error <= self.params.max_reprojection_px:
            return self._count(
                TrackedFrame(t, "reprojection", reprojection_px=error, corners=outline)
            )
        if self._last is not None and t - self._last_t <= self.params.max_gap_s:
            moved = float(np.linalg.norm(world[:3, 3] - self._last[:3, 3]))
            turned = rotation_angle_deg(world, self._last)
            if moved > self.params.max_jump_mm or turned > self.params.max_jump_deg:
                return self._count(TrackedFrame(t, "jump", reprojection_px=error, corners=outline))
        self._last, self._last_t = world, t
        return self._count(TrackedFrame(t, "ok", pose_from_matrix(world), world, error, outline))


def _transform(matrix: np.ndarray | None, name: str) -> np.ndarray:
    if matrix is None:
        return np.eye(4)
    array = np.asarray(matrix, dtype=float)
    if array.shape != (4, 4) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a finite 4x4 transform, got shape {array.shape}")
    rotation = array[:3, :3]
    if not (
        np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
        and np.allclose(array[3], [0, 0, 0, 1])
    ):
        raise ValueError(
            f"{name} must be a rigid transform (orthonormal rotation, last row 0 0 0 1)"
        )
    return array
