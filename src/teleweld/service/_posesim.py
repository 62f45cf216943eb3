"""A pose source for the cell: the synthetic welder, filmed at 50 Hz, streamed over UDP.

:class:`PoseSimulator` welds a session like the offline one
(:class:`teleweld.session.SessionWelder`: the hand welds the pattern, and after every press
that hands over to the extrapolation it moves back to the middle of the input box), films it
with a :class:`teleweld.motion.CameraModel` (jitter, noise, dropped frames) and sends each
frame that arrived as a ``pose`` datagram at its capture time, in real time. Footswitch
presses go out as ``footswitch`` datagrams at the given times, each repeated a few times
(with the same ``seq``) to survive a lost datagram. Everything is computed before the
stream starts; the stream itself only sleeps and sends. It sends only to the host it is
given (default loopback).

Given a ``telemetry`` socket (a copy of the service's telemetry, ``[link]
telemetry_copy_port``), the welder reacts to the cell like a person instead
(:class:`teleweld.session.WelderAgent`): the presses are its plan, and it presses, moves the
hand back and takes back when it sees the cell in the right state; the frames are filmed
before the stream starts without the moves, and each move is added to the frames as it is
decided.
"""

from __future__ import annotations

import itertools
import logging
import math
import socket
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from teleweld.control import InputBox
from teleweld.motion import PATTERNS, CameraModel, camera_frames, standard_pattern
from teleweld.security import SequenceCounter
from teleweld.service._watch import StateWatcher
from teleweld.session import SessionWelder, WelderAction, WelderAgent, reposition_profile
from teleweld.wire import seal_footswitch, seal_pose

__all__ = ["PoseSimResult", "PoseSimulator"]

_log = logging.getLogger("teleweld.service.posesim")

_MAX_DURATION_S = 24 * 3600.0


@dataclass(frozen=True)
class PoseSimResult:
    """What a :meth:`PoseSimulator.run` sent.

    Attributes
    ----------
    stop_reason : str
        ``"duration"`` or ``"stopped"``.
    frames : int
        ``pose`` datagrams sent.
    frames_due : int
        Camera frames due over the run (dropped ones included).
    presses : int
        Footswitch presses sent (each as ``repeat`` datagrams).
    send_errors : int
        Datagrams the socket refused (e.g. nobody listening yet).
    max_behind_ms : float
        How far the stream fell behind its schedule at worst.
    run_s : float
        Seconds the stream ran.
    watched : bool
        Whether the welder watched the cell (a ``telemetry`` socket) instead of following
        its schedule.
    actions : tuple of WelderAction
        What a welder that watched the cell did, in order (empty for the scheduled one);
        :meth:`teleweld.session.SessionWelder.watched_weld` rebuilds its motion from them.
    telemetry_seen, telemetry_bad : int
        Telemetry datagrams it read, and dropped as invalid.
    started : float
        :func:`time.monotonic` when the stream started: the simulator's time 0 (``t`` of
        its presses and ``actions``). Linux's monotonic clock is one for every process of
        the machine, so another process can put its own events on the welder's time.
    """

    stop_reason: str
    frames: int
    frames_due: int
    presses: int
    send_errors: int
    max_behind_ms: float
    run_s: float
    watched: bool = False
    actions: tuple[WelderAction, ...] = ()
    telemetry_seen: int = 0
    telemetry_bad: int = 0
    started: float = math.nan


class _HandMove:
    """The welder's moves back to the box middle, decided as it goes (mm along the travel)."""

    def __init__(self) -> None:
        self.base = 0.0
        self.amount = 0.0
        self.start = math.inf
        self.duration = 1.0

    def at(self, t: float) -> float:
        return self.base + self.amount * float(
            reposition_profile(np.asarray(t), self.start, self.duration)
        )

    def begin(self, t: float, start: float, duration: float, amount: float) -> None:
        self.base, self.amount = self.at(t), amount
        self.start, self.duration = start, duration

    def freeze(self, t: float) -> None:
        self.base, self.amount, self.start = self.at(t), 0.0, math.inf


def _resolve(host: str, port: int) -> tuple[int, tuple]:
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    family, _, _, _, address = infos[0]
    return family, address


class PoseSimulator:
    """Stream a synthetic welder's camera frames as ``pose`` datagrams in real time.

    Parameters
    ----------
    host : str
        Where the service listens (default loopback).
    port : int
        Its pose port (default 49153).
    footswitch_port : int
        Its footswitch port (default 49154).
    duration : float
        Seconds to stream, in (0, 86400].
    presses : sequence of float
        Footswitch press times (s from the start of the stream), increasing. The odd
        presses (1st, 3rd, ...) hand over to the extrapolation, and the welder repositions
        the hand after each of them.
    pattern : str
        Weave pattern (:data:`teleweld.motion.PATTERNS`).
    seed : int
        Seed of the welder and the camera.
    wobble_mm, tremor_mm : float
        The welder's hand wobble and tremor RMS.
    camera : CameraModel, optional
        The camera (default: 50 Hz with teleweld's default imperfections).
    box : InputBox, optional
        The input box the welder works in.
    repeat : int
        Datagrams per footswitch press (same ``seq``), >= 1.
    source : str
        The ``source`` of the footswitch datagrams.
    key : bytes, optional
        The cell's key: every datagram is sealed with it (``docs/security.md``). Sequence
        numbers start at the start time in microseconds (:class:`SequenceCounter`) either
        way, so a restarted simulator is never taken for a replay.
    telemetry : socket.socket, optional
        A bound UDP socket that gets a copy of the service's telemetry: the welder then
        watches the cell's state and reacts to it (:class:`teleweld.session.WelderAgent`;
        ``presses`` is its plan). The simulator closes it.
    on_telemetry : callable, optional
        With ``telemetry``: called with every valid telemetry message the welder sees.
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 49153,
        footswitch_port: int = 49154,
        duration: float = 60.0,
        presses: Sequence[float] = (),
        pattern: str = "christmas-tree",
        seed: int = 0,
        wobble_mm: float = 1.0,
        tremor_mm: float = 0.2,
        camera: CameraModel | None = None,
        box: InputBox | None = None,
        repeat: int = 3,
        source: str = "pose-sim",
        key: bytes | None = None,
        telemetry: socket.socket | None = None,
        on_telemetry: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        for name, value in (("port", port), ("footswitch_port", footswitch_port)):
            if not (isinstance(value, int) and 1 <= value <= 65535):
                raise ValueError(f"{name} must be 1..65535, got {value!r}")
        if not (math.isfinite(duration) and 0 < duration <= _MAX_DURATION_S):
            raise ValueError(f"duration must be in (0, {_MAX_DURATION_S:g}] s, got {duration!r}")
        presses = tuple(float(p) for p in presses)
        if any(not (math.isfinite(p) and 0 <= p < duration) for p in presses):
            raise ValueError(
                f"presses must be times in [0, duration={duration:g}) s, got {presses}"
            )
        if any(b <= a for a, b in itertools.pairwise(presses)):
            raise ValueError(f"presses must increase, got {presses}")
        if pattern not in PATTERNS:
            raise ValueError(f"pattern must be one of {', '.join(PATTERNS)}, got {pattern!r}")
        if not (isinstance(repeat, int) and repeat >= 1):
            raise ValueError(f"repeat must be an integer >= 1, got {repeat!r}")
        if not (isinstance(seed, int) and seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        self.host, self.port, self.footswitch_port = host, port, footswitch_port
        self.duration = float(duration)
        self.presses = presses
        self.repeat = repeat
        self.source = source
        self.welder = SessionWelder(
            pattern=pattern,
            duration_s=self.duration,
            handover_times=presses[0::2],
            wobble_mm=wobble_mm,
            tremor_mm=tremor_mm,
            seed=seed,
            box=box if box is not None else InputBox(),
        )
        self.camera = camera if camera is not None else CameraModel()
        self.watcher = (
            None if telemetry is None else StateWatcher(telemetry, on_message=on_telemetry)
        )
        weld = self.welder.weld(repositions=self.watcher is None)
        self.frames = camera_frames(weld, self.camera, seed=seed + 1)
        self.key = None if key is None else bytes(key)
        start_ns = time.time_ns()
        self._seq_base = SequenceCounter(start_ns).next()
        self._press_seq = SequenceCounter(start_ns)
        self._datagrams: list[bytes] = []
        if self.watcher is None:
            self._datagrams = [
                self._seal(int(k), float(t), pose)
                for k, t, pose in zip(
                    self.frames.frame_index, self.frames.t, self.frames.poses.tolist(), strict=True
                )
            ]
        self._stop = False

    def _seal(self, index: int, t: float, pose: list[float]) -> bytes:
        return seal_pose(self.key, self._seq_base + index, t, pose, "welder-sim")

    def stop(self) -> None:
        """End the stream at the next frame (safe from a signal handler)."""
        self._stop = True

    def run(self) -> PoseSimResult:
        """Stream until the duration is over or :meth:`stop`.

        Returns
        -------
        PoseSimResult
            What was sent.
        """
        family, pose_address = _resolve(self.host, self.port)
        _, foot_address = _resolve(self.host, self.footswitch_port)
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            if self.watcher is not None:
                return self._run_watching(sock, pose_address, foot_address)
            return self._run(sock, pose_address, foot_address)
        finally:
            sock.close()
            if self.watcher is not None:
                self.watcher.close()

    def _run(self, sock: socket.socket, pose_address: tuple, foot_address: tuple) -> PoseSimResult:
        # One schedule of (time, order, index): frames (order 1) and presses (order 0).
        schedule = [(float(t), 1, i) for i, t in enumerate(self.frames.capture_t)]
        schedule += [(t, 0, i) for i, t in enumerate(self.presses)]
        schedule.sort()
        sent = errors = presses = 0
        behind = 0.0
        stop_reason = "duration"
        start = time.monotonic()
        for due, order, index in schedule:
            self._sleep_until(start + due)
            if self._stop:
                stop_reason = "stopped"
                break
            behind = max(behind, time.monotonic() - start - due)
            try:
                if order == 1:
                    sock.sendto(self._datagrams[index], pose_address)
                    sent += 1
                else:
                    presses += 1
                    self._press(sock, foot_address)
                    _log.info("footswitch press %d at %.3f s", presses, due)
            except OSError:
                errors += 1
        return self._finish(start, stop_reason, sent, presses, errors, behind)

    def _press(self, sock: socket.socket, foot_address: tuple) -> None:
        datagram = seal_footswitch(self.key, self._press_seq.next(), self.source)
        for _ in range(self.repeat):
            sock.sendto(datagram, foot_address)

    def _run_watching(
        self, sock: socket.socket, pose_address: tuple, foot_address: tuple
    ) -> PoseSimResult:
        """The stream of a welder that watches the cell: it decides as it goes, frame by frame."""
        watcher = self.watcher
        assert watcher is not None
        box = self.welder.box
        agent = WelderAgent(
            self.presses,
            near_wall_mm=0.5 * box.size[2] - box.warning_margin_mm,
            reposition_delay_s=self.welder.reposition_delay_s,
            reposition_s=self.welder.reposition_s,
        )
        travel = np.asarray(standard_pattern(self.welder.pattern).travel_axis, dtype=float)
        frames = self.frames
        along = (frames.truth[:, 1:3] - np.asarray(box.center[1:])) @ travel
        move = _HandMove()
        sent = errors = presses = 0
        behind = 0.0
        stop_reason = "duration"
        start = time.monotonic()
        for i, due in enumerate(frames.capture_t.tolist()):
            self._sleep_until(start + due)
            if self._stop:
                stop_reason = "stopped"
                break
            now = time.monotonic() - start
            behind = max(behind, now - due)
            shift = move.at(due)
            try:
                for action in agent.step(due, watcher.poll(now), float(along[i]) - shift):
                    if action.kind.startswith("press"):
                        presses += 1
                        self._press(sock, foot_address)
                        _log.info("footswitch press %d (%s) at %.3f s", presses, action.kind, due)
                    elif action.kind == "reposition":
                        move.begin(due, action.start, action.duration, float(along[i]) - shift)
                    else:
                        move.freeze(due)
                pose = frames.poses[i].copy()
                pose[1:3] -= shift * travel
                sock.sendto(
                    self._seal(int(frames.frame_index[i]), float(frames.t[i]), pose.tolist()),
                    pose_address,
                )
                sent += 1
            except OSError:
                errors += 1
        result = self._finish(start, stop_reason, sent, presses, errors, behind)
        return replace(
            result,
            watched=True,
            actions=tuple(agent.actions),
            telemetry_seen=watcher.seen,
            telemetry_bad=watcher.bad,
        )

    def _finish(
        self, start: float, stop_reason: str, sent: int, presses: int, errors: int, behind: float
    ) -> PoseSimResult:
        """The end of either stream: wait out the duration (unless stopped), say what was sent.

        ``start`` is the stream's :func:`time.monotonic` at time 0, ``behind`` the worst
        delay behind schedule (s).
        """
        if stop_reason == "duration":
            self._sleep_until(start + self.duration)
            if self._stop:
                stop_reason = "stopped"
        return PoseSimResult(
            stop_reason=stop_reason,
            frames=sent,
            frames_due=int(self.frames.n_frames),
            presses=presses,
            send_errors=errors,
            max_behind_ms=behind * 1e3,
            run_s=time.monotonic() - start,
            started=start,
        )

    def _sleep_until(self, deadline: float) -> None:
        while not self._stop:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            time.sleep(min(remaining, 0.05))
