"""Frames in, ``pose`` datagrams out: the tracker as the cell's pose source.

:func:`camera_frames` reads a camera (:class:`cv2.VideoCapture`) and stamps each frame with
the monotonic clock right after :meth:`~cv2.VideoCapture.grab` returns, that is at capture
(before the frame is decoded), so decoding and tracking time never shift the pose in time.
:func:`stream_poses` tracks every frame and sends each accepted pose as one ``pose``
datagram (``docs/wire-formats.md``); a video file can be paced in real time as if it came
from a camera. :func:`encode_pose_datagram` is the package's single contact with the wire
format.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from teleweld.tracking._detector import MarkerTracker, TrackedFrame, TrackerReport
from teleweld.tracking._render import VideoError

__all__ = ["TrackRun", "camera_frames", "encode_pose_datagram", "open_camera", "stream_poses"]


def encode_pose_datagram(
    seq: int,
    t: float,
    pose: Sequence[float],
    source: str | None = "camera",
    key: bytes | None = None,
) -> bytes:
    """Format a ``pose`` datagram with the cell's own encoder (the one import site).

    Parameters
    ----------
    seq : int
        Frame number (>= 0).
    t : float
        Capture time (s, sender's clock).
    pose : sequence of 6 floats
        x, y, z (mm), a, b, c (deg).
    source : str or None
        The datagram's ``"source"`` field (required with a key).
    key : bytes, optional
        The cell's key: the datagram is sealed with it (``docs/security.md``).

    Returns
    -------
    bytes
        The datagram.
    """
    from teleweld.wire import encode_pose, seal_pose

    if key is None:
        return encode_pose(seq, t, pose, source)
    if source is None:
        raise ValueError("a sealed pose datagram needs a source")
    return seal_pose(key, seq, t, pose, source)


def open_camera(
    index: int, width: int | None = None, height: int | None = None
) -> cv2.VideoCapture:
    """Open camera ``index`` (optionally asking for a resolution).

    Parameters
    ----------
    index : int
        The camera number (0 is the first).
    width, height : int, optional
        The resolution to ask for; the camera may choose another (check the frames).

    Returns
    -------
    cv2.VideoCapture
        The open camera.

    Raises
    ------
    VideoError
        If there is no such camera or it delivers no frame.
    """
    capture = cv2.VideoCapture(index)
    if not capture.isOpened():
        raise VideoError(f"camera {index}: cannot open it (no such camera, or it is in use)")
    if width:
        capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
    if height:
        capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
    return capture


def camera_frames(
    capture: cv2.VideoCapture, clock: Callable[[], float] = time.monotonic
) -> Iterator[tuple[float, np.ndarray]]:
    """Frames from an open camera, each stamped at capture.

    Parameters
    ----------
    capture : cv2.VideoCapture
        The camera.
    clock : callable
        The time source (s); default the monotonic clock, as the service's.

    Yields
    ------
    (float, ndarray)
        Capture time and the BGR frame; stops when the camera delivers no more frames.
    """
    try:
        while capture.grab():
            t = clock()
            ok, frame = capture.retrieve()
            if not ok:
                return
            yield t, frame
    finally:
        capture.release()


@dataclass(frozen=True)
class TrackRun:
    """What :func:`stream_poses` did.

    Attributes
    ----------
    report : TrackerReport
        Frames and losses by kind.
    sent : int
        Datagrams sent.
    t : ndarray, shape (N,)
        Capture time of every frame (s).
    poses : ndarray, shape (N, 6)
        Its pose, NaN where the frame gave none.
    cost_s : ndarray, shape (N,)
        Tracking time per frame (detection, pose and gates; s).
    duration_s : float
        Wall time of the run (s).
    """

    report: TrackerReport
    sent: int
    t: np.ndarray
    poses: np.ndarray
    cost_s: np.ndarray
    duration_s: float


def stream_poses(
    frames: Iterable[tuple[float, np.ndarray]],
    tracker: MarkerTracker,
    send: Callable[[bytes], object] | None = None,
    *,
    realtime: bool = False,
    duration_s: float | None = None,
    on_frame: Callable[[np.ndarray, TrackedFrame], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
    source: str = "camera",
    key: bytes | None = None,
) -> TrackRun:
    """Track every frame and send each accepted pose as a ``pose`` datagram.

    Parameters
    ----------
    frames : iterable of (float, ndarray)
        Capture times (s) and images (:func:`camera_frames`, or
        :func:`~teleweld.tracking.read_video` for a file).
    tracker : MarkerTracker
        The tracker (its counts accumulate).
    send : callable, optional
        ``send(datagram)``, e.g. a connected UDP socket's ``send``; None sends nothing.
    realtime : bool
        Pace the frames by their times (a video file played as a camera would deliver it)
        and stamp them on ``clock``; otherwise as fast as they come, with their own times.
    duration_s : float, optional
        Stop after this long (frame time from the first frame).
    on_frame : callable, optional
        ``on_frame(image, tracked)`` after each frame (e.g. a camera view with the outline).
    clock : callable
        The time source for ``realtime`` (s).
    source : str
        The datagrams' ``"source"`` field.
    key : bytes, optional
        The cell's key: every datagram is sealed with it, numbered from the start time in
        microseconds (restart-safe, :class:`teleweld.security.SequenceCounter`).

    Returns
    -------
    TrackRun
        Counts, per-frame poses and cost.
    """
    seq0 = 0 if key is None else time.time_ns() // 1000
    times: list[float] = []
    poses: list[np.ndarray] = []
    costs: list[float] = []
    sent = 0
    nan = np.full(6, math.nan)
    start_wall = time.perf_counter()
    start_clock: float | None = None
    first: float | None = None
    for t_frame, image in frames:
        if first is None:
            first = t_frame
            start_clock = clock()
        if duration_s is not None and t_frame - first >= duration_s:
            break
        t = t_frame
        if realtime:
            assert start_clock is not None
            t = start_clock + (t_frame - first)
            wait = t - clock()
            if wait > 0:
                time.sleep(wait)
        began = time.perf_counter()
        tracked = tracker.track(image, t)
        costs.append(time.perf_counter() - began)
        times.append(t)
        poses.append(tracked.pose if tracked.pose is not None else nan)
        if tracked.pose is not None and send is not None:
            send(encode_pose_datagram(seq0 + len(times) - 1, t, tracked.pose, source, key))
            sent += 1
        if on_frame is not None:
            on_frame(image, tracked)
    return TrackRun(
        report=tracker.report(),
        sent=sent,
        t=np.asarray(times, dtype=float),
        poses=np.asarray(poses, dtype=float).reshape(-1, 6),
        cost_s=np.asarray(costs, dtype=float),
        duration_s=time.perf_counter() - start_wall,
    )
