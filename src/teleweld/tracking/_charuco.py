"""Camera calibration from views of a ChArUco board (``teleweld calibrate-camera``).

A ChArUco board is a chessboard whose white squares carry ArUco markers: each view gives
chessboard corners with known ids, hence known board coordinates, even when the board is
partly out of view. :func:`calibrate_charuco` detects them in every view
(:class:`cv2.aruco.CharucoDetector`), matches them to the board's object points and solves
Zhang's calibration (:func:`cv2.calibrateCamera`) for the camera matrix and distortion.
:func:`render_board_view` draws a view of a board through a known camera, the same way the
marker is drawn (homography of the board plane), so the calibration can be tested against
known intrinsics.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from teleweld.tracking._calibration import CalibrationError, CameraCalibration
from teleweld.tracking._detector import aruco_dictionary
from teleweld.tracking._render import RenderOptions, draw_plane

__all__ = ["CharucoBoardSpec", "calibrate_charuco", "render_board_view"]

_MIN_CORNERS = 6


@dataclass(frozen=True)
class CharucoBoardSpec:
    """A printed ChArUco board.

    Attributes
    ----------
    squares_x, squares_y : int
        Chessboard squares across and down (>= 3 and >= 2).
    square_mm : float
        Side of a chessboard square as printed (mm).
    marker_mm : float
        Side of the markers in the white squares (mm, < ``square_mm``).
    dictionary : str
        The markers' ArUco dictionary.
    """

    squares_x: int = 7
    squares_y: int = 5
    square_mm: float = 30.0
    marker_mm: float = 22.0
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if not (isinstance(self.squares_x, int) and isinstance(self.squares_y, int)):
            raise ValueError("squares_x and squares_y must be integers")
        if self.squares_x < 3 or self.squares_y < 2:
            raise ValueError(
                f"a board needs at least 3x2 squares, got {self.squares_x}x{self.squares_y}"
            )
        if not (0 < self.marker_mm < self.square_mm and math.isfinite(self.square_mm)):
            raise ValueError(
                f"marker_mm ({self.marker_mm}) must be > 0 and smaller than "
                f"square_mm ({self.square_mm})"
            )
        aruco_dictionary(self.dictionary)

    def board(self) -> cv2.aruco.CharucoBoard:
        """The OpenCV board object (units mm)."""
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y),
            float(self.square_mm),
            float(self.marker_mm),
            aruco_dictionary(self.dictionary),
        )


def calibrate_charuco(
    views: Iterable[np.ndarray], spec: CharucoBoardSpec | None = None, *, min_views: int = 4
) -> tuple[CameraCalibration, int]:
    """Calibrate a camera from images of a ChArUco board.

    Parameters
    ----------
    views : iterable of ndarray
        Grey or BGR images, all of one size, each showing the board from another angle.
    spec : CharucoBoardSpec, optional
        The board (default 7x5 squares of 30 mm, 22 mm markers, DICT_5X5_100).
    min_views : int
        Fewest usable views (with at least 6 corners each) to accept.

    Returns
    -------
    calibration : CameraCalibration
        Camera matrix, distortion (k1 k2 p1 p2 k3), image size and reprojection RMS.
    used : int
        The number of views that contributed.

    Raises
    ------
    CalibrationError
        If the views differ in size or too few show enough of the board.
    """
    spec = spec if spec is not None else CharucoBoardSpec()
    board = spec.board()
    detector = cv2.aruco.CharucoDetector(board)
    object_points: list[np.ndarray] = []
    image_points: list[np.ndarray] = []
    size: tuple[int, int] | None = None
    seen = 0
    for number, view in enumerate(views, start=1):
        grey = cv2.cvtColor(view, cv2.COLOR_BGR2GRAY) if view.ndim == 3 else view
        view_size = (grey.shape[1], grey.shape[0])
        if size is None:
            size = view_size
        elif view_size != size:
            raise CalibrationError(
                f"view {number} is {view_size[0]}x{view_size[1]}, the first was {size[0]}x{size[1]}"
            )
        seen += 1
        corners, ids, _, _ = detector.detectBoard(grey)
        if ids is None or len(ids) < _MIN_CORNERS:
            continue
        objects, images = board.matchImagePoints(corners, ids)
        if objects is None or len(objects) < _MIN_CORNERS:
            continue
        object_points.append(objects.astype(np.float32))
        image_points.append(images.astype(np.float32))
    if size is None:
        raise CalibrationError("no views given")
    if len(object_points) < min_views:
        raise CalibrationError(
            f"only {len(object_points)} of {seen} views show at least {_MIN_CORNERS} board "
            f"corners; {min_views} are needed (check the board size, squares and dictionary)"
        )
    rms, matrix, distortion, _, _ = cv2.calibrateCamera(
        object_points, image_points, size, None, None
    )
    calibration = CameraCalibration(matrix, np.asarray(distortion).ravel()[:5], size, float(rms))
    return calibration, len(object_points)


def render_board_view(
    spec: CharucoBoardSpec,
    calibration: CameraCalibration,
    camera_from_board: np.ndarray,
    *,
    options: RenderOptions | None = None,
    rng: np.random.Generator | None = None,
    px_per_square: int = 80,
) -> np.ndarray:
    """A grey image of the board at a known pose through a pinhole camera.

    The board frame is OpenCV's: origin at the board's top-left chessboard corner, x along
    the squares across, y along the squares down, z into the board.

    Parameters
    ----------
    spec : CharucoBoardSpec
        The board.
    calibration : CameraCalibration
        The camera (its distortion is ignored).
    camera_from_board : ndarray, shape (4, 4)
        The board's pose in the camera frame (mm).
    options : RenderOptions, optional
        Blur and noise (the lighting change is not applied).
    rng : numpy Generator, optional
        Noise source.
    px_per_square : int
        Texture resolution.

    Returns
    -------
    ndarray, shape (H, W), uint8
        The image.
    """
    options = options if options is not None else RenderOptions(light_swing=0.0, gradient=0.0)
    rng = rng if rng is not None else np.random.default_rng(0)
    width, height = calibration.image_size
    tex_w, tex_h = spec.squares_x * px_per_square, spec.squares_y * px_per_square
    margin = px_per_square // 2
    texture = spec.board().generateImage((tex_w, tex_h), marginSize=0, borderBits=1)
    texture = cv2.copyMakeBorder(
        texture, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255
    )
    mm_per_px = spec.square_mm / px_per_square
    # Texture pixel edges (-0.5) to board coordinates (mm); the margin lies outside the board.
    n_w, n_h = texture.shape[1], texture.shape[0]
    board_xy = (
        np.array([[0, 0], [n_w, 0], [n_w, n_h], [0, n_h]], dtype=float) - margin
    ) * mm_per_px
    corners3d = np.column_stack([board_xy, np.zeros(4)])
    transform = np.asarray(camera_from_board, dtype=float)
    projected, _ = cv2.projectPoints(
        corners3d,
        cv2.Rodrigues(transform[:3, :3])[0],
        transform[:3, 3],
        calibration.camera_matrix,
        None,
    )
    image = np.full((height, width), options.background, dtype=np.float32)
    draw_plane(image, texture, projected.reshape(4, 2))
    if options.blur_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), options.blur_px)
    if options.noise > 0:
        image += rng.normal(0.0, options.noise, image.shape).astype(np.float32)
    return np.clip(image + 0.5, 0, 255).astype(np.uint8)
