"""A camera's intrinsic calibration and its TOML file.

The file holds what :func:`cv2.solvePnP` needs, in OpenCV's pinhole model with its
distortion coefficients, and the image size it was measured at::

    # teleweld camera calibration
    image_size = [640, 480]                 # width, height (px)
    camera_matrix = [[800.0, 0.0, 320.0],   # fx 0 cx
                     [0.0, 800.0, 240.0],   # 0 fy cy
                     [0.0, 0.0, 1.0]]
    distortion = [0.0, 0.0, 0.0, 0.0, 0.0]  # k1 k2 p1 p2 k3 (4, 5, 8, 12 or 14 values)
    rms_px = 0.31                           # optional: reprojection RMS of the calibration

Every field is checked, and an error names the file, the field and the value.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "CalibrationError",
    "CameraCalibration",
    "read_calibration",
    "write_calibration",
]

_DISTORTION_LENGTHS = (4, 5, 8, 12, 14)


class CalibrationError(ValueError):
    """A calibration file or value that cannot be used, saying where and what."""


@dataclass(frozen=True)
class CameraCalibration:
    """Intrinsics of a pinhole camera with lens distortion (OpenCV's model).

    Attributes
    ----------
    camera_matrix : ndarray, shape (3, 3)
        ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    distortion : ndarray, shape (n,)
        OpenCV's distortion coefficients (k1, k2, p1, p2[, k3[, ...]]).
    image_size : tuple of int
        (width, height) in pixels the calibration holds for.
    rms_px : float or None
        Reprojection RMS of the calibration, if known.
    """

    camera_matrix: np.ndarray
    distortion: np.ndarray
    image_size: tuple[int, int]
    rms_px: float | None = None

    def __post_init__(self) -> None:
        matrix = np.asarray(self.camera_matrix, dtype=float)
        if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
            raise CalibrationError(f"camera_matrix must be 3x3 finite numbers, got {matrix!r}")
        fx, fy, cx, cy = matrix[0, 0], matrix[1, 1], matrix[0, 2], matrix[1, 2]
        if not (fx > 0 and fy > 0):
            raise CalibrationError(f"camera_matrix focal lengths must be > 0, got {fx}, {fy}")
        expected = np.array([[fx, matrix[0, 1], cx], [0, fy, cy], [0, 0, 1]])
        if not np.allclose(matrix, expected):
            raise CalibrationError(
                "camera_matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got "
                f"{matrix.tolist()}"
            )
        dist = np.asarray(self.distortion, dtype=float).ravel()
        if len(dist) not in _DISTORTION_LENGTHS or not np.all(np.isfinite(dist)):
            raise CalibrationError(
                f"distortion must be {', '.join(map(str, _DISTORTION_LENGTHS))} finite "
                f"numbers, got {list(dist)}"
            )
        width, height = self.image_size
        if not (int(width) == width > 0 and int(height) == height > 0):
            raise CalibrationError(f"image_size must be 2 positive integers, got {self.image_size}")
        object.__setattr__(self, "camera_matrix", matrix)
        object.__setattr__(self, "distortion", dist)
        object.__setattr__(self, "image_size", (int(width), int(height)))

    @classmethod
    def pinhole(
        cls, width: int, height: int, focal_px: float, *, rms_px: float | None = None
    ) -> CameraCalibration:
        """An ideal camera: focal length ``focal_px``, centre in the middle, no distortion.

        Parameters
        ----------
        width, height : int
            Image size (px).
        focal_px : float
            fx = fy (px).
        rms_px : float, optional
            Reprojection RMS to record.

        Returns
        -------
        CameraCalibration
            The calibration.
        """
        matrix = [[focal_px, 0.0, width / 2.0], [0.0, focal_px, height / 2.0], [0.0, 0.0, 1.0]]
        return cls(np.array(matrix), np.zeros(5), (width, height), rms_px)

    def scaled_to(self, width: int, height: int) -> CameraCalibration:
        """The same camera at another resolution of the same aspect ratio.

        Parameters
        ----------
        width, height : int
            The new image size (px).

        Returns
        -------
        CameraCalibration
            Focal lengths and centre scaled; distortion unchanged.
        """
        sx, sy = width / self.image_size[0], height / self.image_size[1]
        if not math.isclose(sx, sy, rel_tol=1e-3):
            raise CalibrationError(
                f"image size {width}x{height} does not have the calibration's aspect ratio "
                f"({self.image_size[0]}x{self.image_size[1]}); calibrate at this size"
            )
        matrix = self.camera_matrix.copy()
        matrix[0] *= sx
        matrix[1] *= sy
        return CameraCalibration(matrix, self.distortion, (width, height), self.rms_px)


def _field(table: dict, name: str, where: str) -> object:
    if name not in table:
        raise CalibrationError(f"{where}: field {name!r} is missing")
    return table[name]


def _numbers(value: object, shape: tuple[int, ...] | None, name: str, where: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CalibrationError(f"{where}: field {name!r} is {value!r}, not numbers") from None
    if shape is not None and array.shape != shape:
        raise CalibrationError(
            f"{where}: field {name!r} must have shape {shape}, got {array.shape} ({value!r})"
        )
    if not np.all(np.isfinite(array)):
        raise CalibrationError(f"{where}: field {name!r} has a non-finite value ({value!r})")
    return array


def read_calibration(path: str | Path) -> CameraCalibration:
    """Read a camera calibration TOML file.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    CameraCalibration
        The calibration.

    Raises
    ------
    CalibrationError
        If the file cannot be read, is not TOML (with the line), or a field is missing or
        wrong (named with its value).
    """
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CalibrationError(f"{where}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{where}: cannot read the file ({exc})") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{where}: not valid TOML ({exc})") from None
    unknown = sorted(set(table) - {"image_size", "camera_matrix", "distortion", "rms_px"})
    if unknown:
        raise CalibrationError(f"{where}: unknown field(s) {', '.join(unknown)}")
    size = _numbers(_field(table, "image_size", where), (2,), "image_size", where)
    matrix = _numbers(_field(table, "camera_matrix", where), (3, 3), "camera_matrix", where)
    dist = _numbers(_field(table, "distortion", where), None, "distortion", where)
    rms = table.get("rms_px")
    if rms is not None and not (isinstance(rms, int | float) and math.isfinite(rms) and rms >= 0):
        raise CalibrationError(f"{where}: field 'rms_px' is {rms!r}; it must be a number >= 0")
    if not np.all(size == np.round(size)):
        raise CalibrationError(f"{where}: field 'image_size' must be integers, got {list(size)}")
    try:
        return CameraCalibration(matrix, dist, (int(size[0]), int(size[1])), rms)
    except CalibrationError as exc:
        raise CalibrationError(f"{where}: {exc}") from None


def write_calibration(path: str | Path, calibration: CameraCalibration, comment: str = "") -> None:
    """Write a calibration as TOML (see the module docstring for the layout).

    Parameters
    ----------
    path : str or Path
        The file (parent folders are created).
    calibration : CameraCalibration
        What to write.
    comment : str
        One line written as a comment at the top.
    """
    m = calibration.camera_matrix
    rows = ",\n                 ".join("[" + ", ".join(f"{v:.10g}" for v in row) + "]" for row in m)
    lines = ["# teleweld camera calibration"]
    if comment:
        lines.append(f"# {comment}")
    lines += [
        f"image_size = [{calibration.image_size[0]}, {calibration.image_size[1]}]",
        f"camera_matrix = [{rows}]",
        "distortion = [" + ", ".join(f"{v:.10g}" for v in calibration.distortion) + "]",
    ]
    if calibration.rms_px is not None:
        lines.append(f"rms_px = {calibration.rms_px:.6g}")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
