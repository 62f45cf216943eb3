"""Synthetic camera images of the marker on the torch, for tests and benchmarks.

A printed ArUco marker (on a white card) is placed at known poses in front of a known
pinhole camera and drawn into the image by the homography of its plane: the card's
corners are projected with :func:`cv2.projectPoints` and the marker image is warped onto
them (:func:`cv2.warpPerspective`; the texture is taken from a pyramid at about twice the
drawn size so the warp neither blurs nor aliases much). Then the camera's defects are
added: a lens blur (Gaussian), an illumination that changes over time and across the
image (gain and gradient), and sensor noise. :func:`render_marker_video` writes such
frames along a whole trajectory as a real video file (:class:`cv2.VideoWriter`, MJPEG),
:func:`read_video` reads one back frame by frame.

:class:`MarkerScene` places the camera and the marker in the cell: the synthetic welder's
hand poses (:mod:`teleweld.motion`) become camera-from-marker transforms, and the same
scene hands its transforms to :class:`~teleweld.tracking.MarkerTracker` so that its poses
can be compared with the welder's ground truth.

Only the pinhole part of a calibration is used for drawing (a homography cannot bend lines);
render with zero distortion.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from teleweld.tracking._calibration import CameraCalibration
from teleweld.tracking._detector import aruco_dictionary
from teleweld.tracking._frames import matrix_from_pose

__all__ = [
    "MarkerScene",
    "RenderOptions",
    "VideoError",
    "draw_plane",
    "read_video",
    "render_marker",
    "render_marker_video",
    "welder_scene",
]

_PYRAMID_CELLS = (8, 16, 32, 64, 128)  # texture pixels per marker bit cell


class VideoError(OSError):
    """A video file that cannot be written or read, with the file and the reason."""


@dataclass(frozen=True)
class RenderOptions:
    """The camera's defects.

    Attributes
    ----------
    blur_px : float
        Standard deviation of the Gaussian lens blur (px, >= 0).
    noise : float
        Standard deviation of the sensor noise (grey levels of 255, >= 0).
    background : float
        Mean grey of the scene behind the card (0..255).
    light_swing : float
        Relative amplitude of the illumination change over time (0 <= swing < 1).
    light_period_s : float
        Period of that change (s).
    gradient : float
        Relative illumination change from the left to the right edge of the image.
    """

    blur_px: float = 0.8
    noise: float = 3.0
    background: float = 110.0
    light_swing: float = 0.25
    light_period_s: float = 3.7
    gradient: float = 0.3

    def __post_init__(self) -> None:
        if not (self.blur_px >= 0 and self.noise >= 0 and 0 <= self.background <= 255):
            raise ValueError("blur_px and noise must be >= 0 and background in 0..255")
        if not (0 <= self.light_swing < 1 and self.light_period_s > 0 and abs(self.gradient) < 1):
            raise ValueError("light_swing must be in [0, 1), light_period_s > 0, |gradient| < 1")


@dataclass(frozen=True)
class MarkerScene:
    """Where the camera and the marker are: the cell frame, the camera, the torch's marker.

    Attributes
    ----------
    calibration : CameraCalibration
        The camera (pinhole; distortion is ignored when drawing).
    world_from_camera : ndarray, shape (4, 4)
        The camera in the cell frame (mm); camera z is the optical axis.
    marker_from_tool : ndarray, shape (4, 4)
        The torch's reference point (the hand pose) in the marker frame (mm).
    marker_mm : float
        Side of the marker's black square (mm).
    marker_id : int
        Its ArUco id.
    dictionary : str
        Its ArUco dictionary.
    """

    calibration: CameraCalibration
    world_from_camera: np.ndarray
    marker_from_tool: np.ndarray
    marker_mm: float = 40.0
    marker_id: int = 0
    dictionary: str = "DICT_4X4_50"
    _camera_from_world: np.ndarray = field(init=False, repr=False)
    _tool_from_marker: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_camera_from_world", np.linalg.inv(self.world_from_camera))
        object.__setattr__(self, "_tool_from_marker", np.linalg.inv(self.marker_from_tool))

    def camera_from_marker(self, hand_pose: Sequence[float]) -> np.ndarray:
        """The marker in the camera frame when the hand (torch) is at ``hand_pose``.

        Parameters
        ----------
        hand_pose : sequence of 6 floats
            x, y, z (mm), a, b, c (deg) in the cell frame.

        Returns
        -------
        ndarray, shape (4, 4)
            The transform (mm).
        """
        return self._camera_from_world @ matrix_from_pose(hand_pose) @ self._tool_from_marker


def welder_scene(
    width: int = 640,
    height: int = 480,
    *,
    distance_mm: float = 500.0,
    marker_mm: float = 40.0,
    look_at: Sequence[float] = (150.0, 0.0, 0.0),
    tilt_deg: float = 30.0,
) -> MarkerScene:
    """A camera in front of the synthetic welder's hand, and the marker on the torch.

    The camera looks along -x at ``look_at`` from ``distance_mm`` away, image right = +y and
    image down = -z, so it sees the weld plane (y-z) face on; its focal length equals the
    image width (a 53 deg horizontal field of view). The marker faces the camera, turned by
    ``tilt_deg`` about the vertical so that it is seen obliquely (a face-on square marker
    has a poorly determined tilt), and sits at the hand pose's origin.

    Parameters
    ----------
    width, height : int
        Image size (px).
    distance_mm : float
        Camera to ``look_at`` (mm).
    marker_mm : float
        Marker side (mm).
    look_at : sequence of 3 floats
        The point the optical axis goes through (mm, cell frame).
    tilt_deg : float
        Turn of the marker about the cell's z axis (deg).

    Returns
    -------
    MarkerScene
        The scene.
    """
    calibration = CameraCalibration.pinhole(width, height, float(width))
    world_from_camera = np.eye(4)
    world_from_camera[:3, :3] = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    world_from_camera[:3, 3] = np.add(look_at, [distance_mm, 0.0, 0.0])
    # Marker axes in the hand frame: x along +y, y along +z, face (z) along +x, then turned.
    base = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    turn = matrix_from_pose([0, 0, 0, tilt_deg, 0, 0])[:3, :3]
    tool_from_marker = np.eye(4)
    tool_from_marker[:3, :3] = turn @ base
    return MarkerScene(calibration, world_from_camera, np.linalg.inv(tool_from_marker), marker_mm)


_SUPERSAMPLE = 4


def draw_plane(image: np.ndarray, texture: np.ndarray, corners: np.ndarray) -> None:
    """Draw a planar texture into ``image`` (float32, in place) with its corners at ``corners``.

    The texture's outer pixel edges go to the four image points (top-left, top-right,
    bottom-right, bottom-left, px). The covered region is drawn at 4x resolution and then
    averaged down (area sampling), so an edge that falls between pixel centres gives
    the grey value of its coverage, as a camera's pixels do; a plain warp would move every
    edge to the nearest texture sample.

    Parameters
    ----------
    image : ndarray, shape (H, W), float32
        The image to draw into.
    texture : ndarray, shape (h, w), uint8 or float32
        The texture.
    corners : ndarray, shape (4, 2)
        Where its corners go (px).
    """
    height, width = image.shape
    x0 = max(int(np.floor(corners[:, 0].min())) - 1, 0)
    y0 = max(int(np.floor(corners[:, 1].min())) - 1, 0)
    x1 = min(int(np.ceil(corners[:, 0].max())) + 2, width)
    y1 = min(int(np.ceil(corners[:, 1].max())) + 2, height)
    if x1 <= x0 or y1 <= y0:
        return
    k = _SUPERSAMPLE
    # Image point x -> supersampled ROI point u = (x - x0 + 0.5) k - 0.5.
    to_roi = np.array([[k, 0.0, (0.5 - x0) * k - 0.5], [0.0, k, (0.5 - y0) * k - 0.5], [0, 0, 1]])
    n_h, n_w = texture.shape[:2]
    source = np.array(
        [[-0.5, -0.5], [n_w - 0.5, -0.5], [n_w - 0.5, n_h - 0.5], [-0.5, n_h - 0.5]], np.float32
    )
    homography = to_roi @ cv2.getPerspectiveTransform(source, corners.astype(np.float32))
    roi = cv2.resize(
        image[y0:y1, x0:x1], ((x1 - x0) * k, (y1 - y0) * k), interpolation=cv2.INTER_NEAREST
    )
    cv2.warpPerspective(
        texture.astype(np.float32),
        homography,
        (roi.shape[1], roi.shape[0]),
        dst=roi,
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_TRANSPARENT,
    )
    image[y0:y1, x0:x1] = cv2.resize(roi, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)


class _Textures:
    """The marker on its white card at several resolutions (a pyramid)."""

    def __init__(self, scene: MarkerScene) -> None:
        dictionary = aruco_dictionary(scene.dictionary)
        cells = dictionary.markerSize + 2  # data bits plus the black border
        self.levels: list[tuple[np.ndarray, float]] = []
        for per_cell in _PYRAMID_CELLS:
            side = cells * per_cell
            marker = cv2.aruco.generateImageMarker(dictionary, scene.marker_id, side, borderBits=1)
            margin = per_cell * 2  # white quiet zone of two cells
            card = cv2.copyMakeBorder(
                marker, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255
            )
            card_mm = scene.marker_mm * card.shape[0] / side
            self.levels.append((card, card_mm))

    def pick(self, projected_px: float) -> tuple[np.ndarray, float]:
        for card, card_mm in self.levels:
            if card.shape[0] >= 2.0 * projected_px:
                return card, card_mm
        return self.levels[-1]


def render_marker(
    scene: MarkerScene,
    camera_from_marker: np.ndarray | None,
    *,
    t: float = 0.0,
    options: RenderOptions | None = None,
    rng: np.random.Generator | None = None,
    textures: _Textures | None = None,
) -> np.ndarray:
    """One grey camera image of the marker at a known pose.

    Parameters
    ----------
    scene : MarkerScene
        Camera and marker.
    camera_from_marker : ndarray (4, 4) or None
        The marker's pose in the camera frame (mm); None draws the scene without it.
    t : float
        Time (s), for the illumination change.
    options : RenderOptions, optional
        Blur, noise and lighting.
    rng : numpy Generator, optional
        Noise source (default seeded 0).
    textures : optional
        A texture pyramid to reuse (built from ``scene`` otherwise).

    Returns
    -------
    ndarray, shape (H, W), uint8
        The image.
    """
    options = options if options is not None else RenderOptions()
    rng = rng if rng is not None else np.random.default_rng(0)
    width, height = scene.calibration.image_size
    image = np.full((height, width), options.background, dtype=np.float32)
    if camera_from_marker is not None:
        textures = textures if textures is not None else _Textures(scene)
        transform = np.asarray(camera_from_marker, dtype=float)
        if transform[2, 3] <= 0:
            raise ValueError("the marker must be in front of the camera (z > 0)")
        approx_px = scene.calibration.camera_matrix[0, 0] * scene.marker_mm * 1.5 / transform[2, 3]
        card, card_mm = textures.pick(approx_px * _SUPERSAMPLE)
        half = card_mm / 2.0
        corners3d = np.array(
            [[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0]]
        )
        rvec = cv2.Rodrigues(transform[:3, :3])[0]
        projected, _ = cv2.projectPoints(
            corners3d, rvec, transform[:3, 3], scene.calibration.camera_matrix, None
        )
        draw_plane(image, card, projected.reshape(4, 2))
    if options.blur_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), options.blur_px)
    gain = 1.0 + options.light_swing * math.sin(2 * math.pi * t / options.light_period_s)
    ramp = 1.0 + options.gradient * (np.arange(width, dtype=np.float32) / max(width - 1, 1) - 0.5)
    image = image * (gain * ramp)[None, :]
    if options.noise > 0:
        image += rng.normal(0.0, options.noise, image.shape).astype(np.float32)
    return np.clip(image + 0.5, 0, 255).astype(np.uint8)


def render_marker_video(
    path: str | Path,
    scene: MarkerScene,
    hand_poses: np.ndarray,
    *,
    fps: float = 50.0,
    options: RenderOptions | None = None,
    seed: int = 0,
    hidden: Sequence[int] = (),
) -> np.ndarray:
    """Write a video of the marker moving along ``hand_poses``, one frame per pose.

    Parameters
    ----------
    path : str or Path
        The video file (``.avi``, MJPEG).
    scene : MarkerScene
        Camera and marker.
    hand_poses : ndarray, shape (N, 6)
        The torch's pose per frame (cell frame).
    fps : float
        Frame rate written into the file.
    options : RenderOptions, optional
        Blur, noise and lighting.
    seed : int
        Noise seed.
    hidden : sequence of int
        Frames in which the marker is out of view (covered by the welder's hand).

    Returns
    -------
    ndarray, shape (N, 4, 4)
        The true camera-from-marker transform per frame.
    """
    poses = np.asarray(hand_poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 6:
        raise ValueError(f"hand_poses must have shape (N, 6), got {poses.shape}")
    width, height = scene.calibration.image_size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    if not writer.isOpened():
        raise VideoError(f"{path}: cannot write an MJPEG video there")
    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 95)
    rng = np.random.default_rng(seed)
    textures = _Textures(scene)
    hidden_set = set(hidden)
    truth = np.empty((len(poses), 4, 4))
    try:
        for k, pose in enumerate(poses):
            truth[k] = scene.camera_from_marker(pose)
            shown = None if k in hidden_set else truth[k]
            grey = render_marker(
                scene, shown, t=k / fps, options=options, rng=rng, textures=textures
            )
            writer.write(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))
    finally:
        writer.release()
    return truth


def read_video(path: str | Path) -> tuple[float, Iterator[tuple[float, np.ndarray]]]:
    """Open a video file: its frame rate and an iterator of (time from its start, frame).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    fps : float
        The frame rate the file states (50 if it states none).
    frames : iterator of (float, ndarray)
        Frame times k / fps (s) and BGR frames.

    Raises
    ------
    VideoError
        If the file does not exist, cannot be opened as a video or has no frame.
    """
    name = str(path)
    if not Path(path).is_file():
        raise VideoError(f"{name}: no such file")
    capture = cv2.VideoCapture(name)
    ok, first = capture.read() if capture.isOpened() else (False, None)
    if not ok:
        capture.release()
        raise VideoError(
            f"{name}: cannot read a video frame from it (not a video OpenCV can decode)"
        )
    fps = capture.get(cv2.CAP_PROP_FPS)
    fps = float(fps) if fps and math.isfinite(fps) and fps > 0 else 50.0

    def frames() -> Iterator[tuple[float, np.ndarray]]:
        try:
            k, frame = 0, first
            while True:
                yield k / fps, frame
                ok, frame = capture.read()
                if not ok:
                    return
                k += 1
        finally:
            capture.release()

    return fps, frames()
