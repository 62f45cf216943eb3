"""``teleweld track`` and ``teleweld calibrate-camera``: the webcam marker tracker.

OpenCV is an optional dependency (``pip install 'teleweld[tracking]'``); it is imported
when a command runs, so the rest of the command line works without it.
"""

from __future__ import annotations

import contextlib
import math
import re
import socket
from pathlib import Path
from types import ModuleType
from typing import Annotated, Any

import numpy as np
import typer

from teleweld.cli._app import app, ensure_writable, fail

__all__ = ["calibrate_camera", "track"]

_TRACK_HELP = (
    "Track a printed ArUco marker on the dummy torch with a camera (or a video file) and "
    "stream its pose as 'pose' datagrams to the service, one per accepted frame. Each frame "
    "is stamped at capture; the pose comes from OpenCV's ArUco detector and solvePnP "
    "(IPPE for a square marker); poses that reproject worse than --max-reprojection-px or "
    "jump further than --max-jump-mm / --max-jump-deg from the last one are dropped, and "
    "frames without the marker are counted and reported. It only sends to --host "
    "(default loopback)."
)

_CALIBRATE_HELP = (
    "Calibrate a camera from images (or a video) of a ChArUco board and write the camera "
    "matrix, distortion and image size as TOML for 'teleweld track --calibration'. Show "
    "the board at many angles and distances, filling the picture's corners too."
)


def _tracking() -> ModuleType:
    try:
        import teleweld.tracking as tracking
    except ImportError as exc:
        fail(
            f"this command needs OpenCV ({exc}); install it with "
            "pip install 'teleweld[tracking]' (opencv-python-headless)"
        )
    return tracking


def _six(text: str, option: str) -> np.ndarray:
    try:
        values = np.array([float(p) for p in text.split(",")])
    except ValueError:
        fail(f"{option} {text!r} is not 6 numbers x,y,z,a,b,c (mm and deg)")
    if values.shape != (6,) or not np.all(np.isfinite(values)):
        fail(f"{option} {text!r} must be 6 finite numbers x,y,z,a,b,c (mm and deg)")
    return values


@app.command("track", help=_TRACK_HELP)
def track(
    camera: Annotated[
        int | None, typer.Option(help="Camera number (default 0 unless --video is given).")
    ] = None,
    video: Annotated[Path | None, typer.Option(help="Track a video file instead.")] = None,
    marker_mm: Annotated[float, typer.Option(help="Side of the marker's black square (mm).")] = (
        40.0
    ),
    marker_id: Annotated[
        int | None, typer.Option(help="The marker's id (default: the lowest in view).")
    ] = None,
    dictionary: Annotated[str, typer.Option(help="ArUco dictionary.")] = "DICT_4X4_50",
    calibration: Annotated[
        Path | None,
        typer.Option(help="Camera calibration TOML (from calibrate-camera); needed for a camera."),
    ] = None,
    camera_pose: Annotated[
        str, typer.Option(help="The camera in the cell frame x,y,z,a,b,c (mm, deg).")
    ] = "0,0,0,0,0,0",
    tool_in_marker: Annotated[
        str,
        typer.Option(
            help="The torch's reference point in the marker frame x,y,z,a,b,c (mm, deg; "
            "marker x right, y up, z out of the print)."
        ),
    ] = "0,0,0,0,0,0",
    host: Annotated[str, typer.Option(help="The service's address.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="The service's pose port.")] = 49153,
    duration: Annotated[
        float | None, typer.Option("--duration", "-d", help="Stop after this many seconds.")
    ] = None,
    realtime: Annotated[
        bool,
        typer.Option("--realtime/--as-fast", help="Play a --video at its frame rate (default)."),
    ] = True,
    max_reprojection_px: Annotated[float, typer.Option(help="Reprojection gate (px).")] = 1.5,
    max_jump_mm: Annotated[float, typer.Option(help="Jump gate, position (mm per frame).")] = 40.0,
    max_jump_deg: Annotated[
        float, typer.Option(help="Jump gate, rotation (deg per frame).")
    ] = 25.0,
) -> None:
    """Run the tracker (see the help text above)."""
    tracking = _tracking()
    import cv2

    if camera is not None and video is not None:
        fail("give either --camera or --video, not both")
    if not 1 <= port <= 65535:
        fail(f"--port {port} is outside 1..65535")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        fail(f"--duration {duration:g} must be > 0 seconds")
    if video is None and calibration is None:
        fail("a camera needs --calibration (make one with teleweld calibrate-camera)")
    try:
        params = tracking.TrackerParams(
            marker_mm=marker_mm,
            marker_id=marker_id,
            dictionary=dictionary,
            max_reprojection_px=max_reprojection_px,
            max_jump_mm=max_jump_mm,
            max_jump_deg=max_jump_deg,
        )
        cal = tracking.read_calibration(calibration) if calibration is not None else None
        if video is not None:
            fps, frames = tracking.read_video(video)
        else:
            capture = tracking.open_camera(0 if camera is None else camera)
            frames = tracking.camera_frames(capture)
            fps = capture.get(cv2.CAP_PROP_FPS) or math.nan
        first_t, first = next(frames)
    except (tracking.CalibrationError, tracking.VideoError, ValueError) as exc:
        fail(_as_flags(str(exc), _TRACKER_FLAGS))
    height, width = first.shape[:2]
    cal = _calibration_for(cal, calibration, width, height)
    tracker = tracking.MarkerTracker(
        cal,
        params,
        world_from_camera=tracking.matrix_from_pose(_six(camera_pose, "--camera-pose")),
        marker_from_tool=tracking.matrix_from_pose(_six(tool_in_marker, "--tool-in-marker")),
    )
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.connect((host, port))
    except OSError as exc:
        fail(f"cannot send to {host}:{port} ({exc})")

    def send(datagram: bytes) -> None:
        with contextlib.suppress(ConnectionRefusedError):  # nobody listening yet
            sock.send(datagram)

    def all_frames():
        yield first_t, first
        yield from frames

    typer.echo(f"tracking {video or f'camera {camera or 0}'} ({width}x{height}, {fps:g} fps)")
    try:
        run = tracking.stream_poses(
            all_frames(),
            tracker,
            send,
            realtime=realtime and video is not None,
            duration_s=duration,
            key=_cell_key(),
        )
    except KeyboardInterrupt:
        run = None
    finally:
        sock.close()
    if run is None:
        typer.echo(tracker.report().summary())
        return
    typer.echo(run.report.summary())
    typer.echo(f"sent {run.sent} pose datagrams to {host}:{port}")
    if len(run.cost_s):
        p50, p99 = np.percentile(run.cost_s, [50, 99]) * 1e3
        typer.echo(f"tracking cost per frame: median {p50:.2f} ms, p99 {p99:.2f} ms")


def _calibration_for(cal: Any, path: Path | None, width: int, height: int) -> Any:
    """The calibration for frames of ``width`` x ``height``: scaled, or a warned-of guess."""
    from teleweld import tracking

    if cal is None:
        typer.echo(
            f"warning: no --calibration; assuming an undistorted camera with a focal length of "
            f"{width} px (positions are only as right as that guess)",
            err=True,
        )
        return tracking.CameraCalibration.pinhole(width, height, float(width))
    if cal.image_size == (width, height):
        return cal
    try:
        return cal.scaled_to(width, height)
    except tracking.CalibrationError as exc:
        fail(f"{path}: {exc}")


_TRACKER_FLAGS = ("marker_mm", "marker_id", "max_reprojection_px", "max_jump_mm", "max_jump_deg")
_BOARD_FLAGS = ("squares_x", "squares_y", "square_mm", "marker_mm")


def _as_flags(message: str, fields: tuple[str, ...]) -> str:
    """A parameter class's message in the command line's words: ``marker_mm`` → ``--marker-mm``."""
    for name in fields:
        message = re.sub(rf"(?<![\w-]){name}\b", "--" + name.replace("_", "-"), message)
    return message


@app.command("calibrate-camera", help=_CALIBRATE_HELP)
def calibrate_camera(
    images: Annotated[list[Path], typer.Argument(help="Board images, or one video file.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Calibration TOML to write.")],
    squares_x: Annotated[int, typer.Option(help="Chessboard squares across.")] = 7,
    squares_y: Annotated[int, typer.Option(help="Chessboard squares down.")] = 5,
    square_mm: Annotated[float, typer.Option(help="Printed square side (mm).")] = 30.0,
    marker_mm: Annotated[float, typer.Option(help="Printed marker side (mm).")] = 22.0,
    dictionary: Annotated[str, typer.Option(help="The board's ArUco dictionary.")] = (
        "DICT_5X5_100"
    ),
    every: Annotated[int, typer.Option(help="For a video: use every Nth frame.")] = 10,
) -> None:
    """Calibrate the camera (see the help text above)."""
    tracking = _tracking()
    import cv2

    ensure_writable(output)
    if every < 1:
        fail(f"--every {every} must be at least 1")
    try:
        spec = tracking.CharucoBoardSpec(squares_x, squares_y, square_mm, marker_mm, dictionary)
    except ValueError as exc:
        fail(_as_flags(str(exc), _BOARD_FLAGS))
    views = []
    if len(images) == 1 and images[0].suffix.lower() in (".avi", ".mp4", ".mkv", ".mov"):
        try:
            _, frames = tracking.read_video(images[0])
        except tracking.VideoError as exc:
            fail(str(exc))
        views = [frame for k, (_, frame) in enumerate(frames) if k % every == 0]
    else:
        for path in images:
            image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path.is_file() else None
            if image is None:
                fail(f"{path}: cannot read it as an image")
            views.append(image)
    try:
        cal, used = tracking.calibrate_charuco(views, spec)
    except tracking.CalibrationError as exc:
        fail(str(exc))
    m = cal.camera_matrix
    tracking.write_calibration(
        output, cal, comment=f"from {used} of {len(views)} views of a {squares_x}x{squares_y} board"
    )
    typer.echo(
        f"calibrated from {used} of {len(views)} views: RMS {cal.rms_px:.3f} px, "
        f"fx {m[0, 0]:.1f} fy {m[1, 1]:.1f} cx {m[0, 2]:.1f} cy {m[1, 2]:.1f} px"
    )
    typer.echo(f"wrote {output}")


def _cell_key() -> bytes | None:
    """The cell's key from ``$TELEWELD_KEY`` (None when unset); a bad one ends with an error."""
    from teleweld.security import KeyFormatError, key_from_environment

    try:
        return key_from_environment()
    except KeyFormatError as exc:
        fail(str(exc))
        raise  # unreachable: fail exits
