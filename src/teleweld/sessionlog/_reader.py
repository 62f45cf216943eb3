"""Read a session log back into arrays: what the report, the CSV export and a replay use.

The file is read record by record from the start (not through its index), so a file whose
writer was killed reads up to its last complete chunk; :attr:`SessionLog.truncated` says so
and :attr:`SessionLog.problem` says where it stopped.
"""

from __future__ import annotations

import json
import struct
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from teleweld.sessionlog._convert import abc_from_quaternions
from teleweld.sessionlog._records import HealthLevel, HealthStatus
from teleweld.sessionlog._schemas import TOPICS

__all__ = [
    "Cycles",
    "Frames",
    "LoggedAlarm",
    "LoggedDiagnostics",
    "LoggedEvent",
    "LoggedFit",
    "Presses",
    "SessionLog",
    "SessionLogError",
    "read_session",
]

_RECORD_LIMIT = 256 * 2**20


class SessionLogError(ValueError):
    """A file that is not a readable session log, with the reason."""


@dataclass(frozen=True)
class Frames:
    """Raw pose frames as the service received them (``/teleweld/camera/frame``).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Arrival times on the service clock (s).
    sender_time : ndarray, shape (N,)
        Capture times on the sender's clock (s).
    seq : ndarray of int64, shape (N,)
        The sender's frame numbers.
    poses : ndarray, shape (N, 6)
        x, y, z (mm), a, b, c (deg) exactly as received.
    source : tuple of str
        Each frame's source.
    """

    t: np.ndarray
    sender_time: np.ndarray
    seq: np.ndarray
    poses: np.ndarray
    source: tuple[str, ...]


@dataclass(frozen=True)
class Presses:
    """Footswitch presses as received (``/teleweld/footswitch``).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Arrival times on the service clock (s).
    seq : ndarray of int64, shape (N,)
        The senders' sequence numbers.
    source : tuple of str
        Each press's source.
    """

    t: np.ndarray
    seq: np.ndarray
    source: tuple[str, ...]


@dataclass(frozen=True)
class Cycles:
    """One row per robot cycle (``/teleweld/state`` joined with the pose topics by time).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Cycle times on the service clock (s).
    cycle : ndarray of int64, shape (N,)
        Robot cycle numbers.
    state : ndarray of str, shape (N,)
        tracking, extrapolating or resuming.
    command : ndarray, shape (N, 6)
        Commanded pose (mm, deg; angles unwrapped along time); NaN where the file has none.
    hand : ndarray, shape (N, 6)
        Filtered hand pose; NaN where the input was lost.
    margin_mm : ndarray, shape (N,)
        Hand's distance to the nearest box wall (NaN without a hand).
    near_edge : ndarray of bool, shape (N,)
        Whether the hand was within the warning margin.
    command_velocity, hand_velocity : ndarray, shape (N, 6)
        Linear velocity (mm/s) and angular velocity vector (deg/s, base frame); NaN where
        none was logged.
    """

    t: np.ndarray
    cycle: np.ndarray
    state: np.ndarray
    command: np.ndarray
    hand: np.ndarray
    margin_mm: np.ndarray
    near_edge: np.ndarray
    command_velocity: np.ndarray
    hand_velocity: np.ndarray


@dataclass(frozen=True)
class LoggedEvent:
    """A controller event (``/teleweld/events``)."""

    t: float
    kind: str
    message: str
    details: Mapping[str, Any]


@dataclass(frozen=True)
class LoggedAlarm:
    """An alarm (``/teleweld/alarms``)."""

    t: float
    kind: str
    message: str


@dataclass(frozen=True)
class LoggedFit:
    """An extrapolation fit (``/teleweld/fit``); NaN where a figure was not given."""

    t: float
    method: str
    mode: str
    axes: tuple[str, ...]
    period_s: float
    confidence: float
    fit_ms: float
    details: Mapping[str, Any]


@dataclass(frozen=True)
class LoggedDiagnostics:
    """One ``/diagnostics`` message."""

    t: float
    statuses: tuple[HealthStatus, ...]


@dataclass(frozen=True)
class SessionLog:
    """Everything a session log holds, by record kind.

    Attributes
    ----------
    path : str
        The file.
    frames : Frames
    presses : Presses
    cycles : Cycles
    events : tuple of LoggedEvent
    alarms : tuple of LoggedAlarm
    fits : tuple of LoggedFit
    diagnostics : tuple of LoggedDiagnostics
    counts : dict of str to int
        Messages read per topic (every topic of :data:`TOPICS`, zero when absent).
    metadata : dict of str to dict
        The file's MCAP metadata records by name (``teleweld``, ``teleweld.summary``).
    truncated : bool
        The file ends before its footer (the writer was killed or the disk filled): it was
        read up to its last complete chunk.
    problem : str or None
        Where and why reading stopped early, or None.
    """

    path: str
    frames: Frames
    presses: Presses
    cycles: Cycles
    events: tuple[LoggedEvent, ...]
    alarms: tuple[LoggedAlarm, ...]
    fits: tuple[LoggedFit, ...]
    diagnostics: tuple[LoggedDiagnostics, ...]
    counts: dict[str, int]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    truncated: bool = False
    problem: str | None = None


def _t(message: Any) -> int:
    stamp = message.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _poses(messages: list[Any]) -> np.ndarray:
    if not messages:
        return np.empty((0, 6))
    p = np.array([(m.pose.position.x, m.pose.position.y, m.pose.position.z) for m in messages])
    q = np.array(
        [
            (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w)
            for m in messages
        ]
    )
    return np.column_stack([p * 1e3, abc_from_quaternions(q)])


def _twists(messages: list[Any]) -> np.ndarray:
    if not messages:
        return np.empty((0, 6))
    rows = [
        (
            m.twist.linear.x * 1e3,
            m.twist.linear.y * 1e3,
            m.twist.linear.z * 1e3,
            np.degrees(m.twist.angular.x),
            np.degrees(m.twist.angular.y),
            np.degrees(m.twist.angular.z),
        )
        for m in messages
    ]
    return np.array(rows, dtype=float)


def _join(master_ns: np.ndarray, messages: list[Any], values: np.ndarray) -> np.ndarray:
    """Rows of ``values`` at the master times (by exact nanosecond), NaN where absent."""
    out = np.full((master_ns.size, 6), np.nan)
    if not messages:
        return out
    ns = np.array([_t(m) for m in messages], dtype=np.int64)
    index = np.clip(np.searchsorted(ns, master_ns), 0, ns.size - 1)
    hit = ns[index] == master_ns
    out[hit] = values[index[hit]]
    return out


def _read_messages(path: str) -> tuple[dict[str, list[Any]], dict[str, dict[str, str]], str | None]:
    """Decode every message by topic; stop cleanly at a truncated or corrupt record."""
    by_topic: dict[str, list[Any]] = defaultdict(list)
    metadata: dict[str, dict[str, str]] = {}
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Any] = {}
    factory = DecoderFactory()
    problem: str | None = "the file ends before its footer"
    try:
        handle = open(path, "rb")  # closed by the with below
    except OSError as exc:
        raise SessionLogError(f"{path}: cannot read the file ({exc.strerror or exc})") from None
    with handle:
        reader = StreamReader(handle, validate_crcs=True, record_size_limit=_RECORD_LIMIT)
        records = reader.records
        try:
            for record in records:
                if isinstance(record, Message):
                    channel = channels[record.channel_id]
                    decoder = decoders.get(record.channel_id)
                    if decoder is None:
                        decoder = factory.decoder_for(
                            channel.message_encoding, schemas.get(channel.schema_id)
                        )
                        decoders[record.channel_id] = decoder
                    if decoder is not None:
                        by_topic[channel.topic].append(decoder(record.data))
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    problem = None
        except (McapError, struct.error, ValueError, KeyError, EOFError) as exc:
            if not by_topic and not metadata:
                raise SessionLogError(f"{path}: not a readable MCAP session log ({exc})") from None
            problem = (
                f"the file stops in a broken or unfinished record before byte {handle.tell()} "
                f"({type(exc).__name__}: {exc or 'end of file'})"
            )
    return by_topic, metadata, problem


def _frames(messages: list[Any]) -> Frames:
    return Frames(
        t=np.array([_t(m) for m in messages], dtype=np.int64) * 1e-9,
        sender_time=np.array([m.sender_time for m in messages], dtype=float),
        seq=np.array([m.seq for m in messages], dtype=np.int64),
        poses=np.array([(m.x, m.y, m.z, m.a, m.b, m.c) for m in messages], dtype=float).reshape(
            -1, 6
        ),
        source=tuple(m.source for m in messages),
    )


def _cycles(by_topic: Mapping[str, list[Any]]) -> Cycles:
    states = by_topic.get("/teleweld/state", [])
    ns = np.array([_t(m) for m in states], dtype=np.int64)

    def joined(topic: str, convert: Any) -> np.ndarray:
        messages = by_topic.get(topic, [])
        return _join(ns, messages, convert(messages))

    return Cycles(
        t=ns * 1e-9,
        cycle=np.array([m.cycle for m in states], dtype=np.int64),
        state=np.array([m.state for m in states], dtype=str),
        command=joined("/teleweld/command", _poses),
        hand=joined("/teleweld/hand/filtered", _poses),
        margin_mm=np.array([m.margin_mm for m in states], dtype=float),
        near_edge=np.array([m.near_edge for m in states], dtype=bool),
        command_velocity=joined("/teleweld/command/velocity", _twists),
        hand_velocity=joined("/teleweld/hand/filtered/velocity", _twists),
    )


def _details(text: str) -> Mapping[str, Any]:
    try:
        value = json.loads(text)
    except ValueError:
        return {"text": text}
    return value if isinstance(value, dict) else {"value": value}


def read_session(path: str | Path) -> SessionLog:
    """Read a session log.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.

    Returns
    -------
    SessionLog
        Its records by kind. A truncated file gives what it holds up to its last complete
        chunk, with ``truncated=True``.

    Raises
    ------
    SessionLogError
        If the file cannot be read or is not an MCAP file.
    """
    name = str(path)
    by_topic, metadata, problem = _read_messages(name)
    presses = by_topic.get("/teleweld/footswitch", [])
    diagnostics = tuple(
        LoggedDiagnostics(
            t=_t(m) * 1e-9,
            statuses=tuple(
                HealthStatus(
                    name=s.name,
                    level=HealthLevel(int(s.level)),
                    message=s.message,
                    values={v.key: v.value for v in s.values},
                    hardware_id=s.hardware_id,
                )
                for s in m.status
            ),
        )
        for m in by_topic.get("/diagnostics", [])
    )
    return SessionLog(
        path=name,
        frames=_frames(by_topic.get("/teleweld/camera/frame", [])),
        presses=Presses(
            t=np.array([_t(m) for m in presses], dtype=np.int64) * 1e-9,
            seq=np.array([m.seq for m in presses], dtype=np.int64),
            source=tuple(m.source for m in presses),
        ),
        cycles=_cycles(by_topic),
        events=tuple(
            LoggedEvent(_t(m) * 1e-9, m.kind, m.message, _details(m.details_json))
            for m in by_topic.get("/teleweld/events", [])
        ),
        alarms=tuple(
            LoggedAlarm(_t(m) * 1e-9, m.kind, m.message)
            for m in by_topic.get("/teleweld/alarms", [])
        ),
        fits=tuple(
            LoggedFit(
                _t(m) * 1e-9,
                m.method,
                m.mode,
                tuple(m.axes),
                float(m.period_s),
                float(m.confidence),
                float(m.fit_ms),
                _details(m.details_json),
            )
            for m in by_topic.get("/teleweld/fit", [])
        ),
        diagnostics=diagnostics,
        counts={topic: len(by_topic.get(topic, [])) for topic in TOPICS},
        metadata=metadata,
        truncated=problem is not None,
        problem=problem,
    )
