"""The camera: 50 Hz frames of the hand with timing jitter, measurement noise and drops.

Timing: frame ``k`` is due at the nominal time ``t0 + k / rate_hz``; its true capture time
jitters around that by a Gaussian of standard deviation ``jitter_s`` (clipped to ±0.45 of a
frame interval, which ``jitter_s <= 0.1 / rate_hz`` makes immaterial, and to the weld's time
span, which only touches the first and last frames). The reported timestamp
:attr:`CameraFrames.t` is the **nominal** time, as a receiver that stamps frames by their
sequence number sees it; the true capture time is kept in :attr:`CameraFrames.capture_t`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from teleweld.motion._operator import SyntheticWeld

__all__ = ["CameraFrames", "CameraModel", "camera_frames"]

_JITTER_CLIP = 0.45  # of a frame interval


@dataclass(frozen=True)
class CameraModel:
    """A pose camera (the paper's stereo pair: 50 fps).

    Parameters
    ----------
    rate_hz : float
        Frame rate in Hz, in [1, 1000]; at most half the weld's sample rate.
    jitter_s : float
        Standard deviation of the capture time about the nominal time in seconds,
        in [0, 0.1 / rate_hz].
    noise_mm : float
        Standard deviation of the white Gaussian measurement noise on x, y, z in mm,
        in [0, 10].
    noise_deg : float
        Standard deviation of the measurement noise on a, b, c in degrees, in [0, 10].
    drop_probability : float
        Long-run fraction of frames that never arrive, in [0, 0.9].
    burst_length : float or None
        Mean number of consecutive dropped frames. None drops frames independently
        (a mean burst of ``1 / (1 - drop_probability)``); a number makes the drops a
        two-state Markov chain (Gilbert-Elliott) with that mean burst, at least
        ``max(1, p / (1 - p))``.
    """

    rate_hz: float = 50.0
    jitter_s: float = 0.0005
    noise_mm: float = 0.1
    noise_deg: float = 0.05
    drop_probability: float = 0.01
    burst_length: float | None = None

    def __post_init__(self) -> None:
        _check("rate_hz", self.rate_hz, 1.0, 1000.0)
        _check("jitter_s", self.jitter_s, 0.0, 0.1 / self.rate_hz)
        _check("noise_mm", self.noise_mm, 0.0, 10.0)
        _check("noise_deg", self.noise_deg, 0.0, 10.0)
        _check("drop_probability", self.drop_probability, 0.0, 0.9)
        if self.burst_length is not None:
            p = self.drop_probability
            _check("burst_length", self.burst_length, max(1.0, p / (1.0 - p)), 1e6)

    def describe(self) -> str:
        """One line with every parameter, as written into recordings."""
        burst = "independent" if self.burst_length is None else f"{self.burst_length:g}"
        return (
            f"camera rate_hz={self.rate_hz:g} jitter_s={self.jitter_s:g} "
            f"noise_mm={self.noise_mm:g} noise_deg={self.noise_deg:g} "
            f"drop_probability={self.drop_probability:g} burst_length={burst} "
            "timestamps=nominal"
        )


@dataclass(frozen=True, eq=False)
class CameraFrames:
    """The frames that arrived (dropped frames are removed).

    Attributes
    ----------
    t : ndarray, shape (M,)
        Reported timestamps: the nominal frame times ``t0 + frame_index / rate_hz``.
    capture_t : ndarray, shape (M,)
        True capture times (nominal + jitter).
    poses : ndarray, shape (M, 6)
        Measured poses: the hand at the capture time plus measurement noise.
    hand : ndarray, shape (M, 6)
        The observed hand pose (with tremor) at the capture time, without measurement noise.
    truth : ndarray, shape (M, 6)
        The intended pose (ground truth) at the capture time.
    frame_index : ndarray of int, shape (M,)
        Sequence number of each frame that arrived.
    n_frames : int
        Frames due over the recording, dropped ones included.
    camera : CameraModel
        The camera model.
    """

    t: np.ndarray
    capture_t: np.ndarray
    poses: np.ndarray
    hand: np.ndarray
    truth: np.ndarray
    frame_index: np.ndarray
    n_frames: int
    camera: CameraModel

    @property
    def dropped_fraction(self) -> float:
        """Fraction of the due frames that were dropped."""
        return 1.0 - len(self.t) / self.n_frames


def camera_frames(weld: SyntheticWeld, camera: CameraModel, *, seed: int = 0) -> CameraFrames:
    """Film a synthetic weld.

    The hand motion and the ground truth are interpolated to the capture times by cubic
    splines through the weld's samples (C2, and accurate to ~1e-5 of the tremor amplitude
    at 250 Hz).

    Parameters
    ----------
    weld : SyntheticWeld
        The motion to film; its sample rate must be at least twice ``camera.rate_hz``.
    camera : CameraModel
        The camera.
    seed : int
        Seed of the jitter, noise and drops, a non-negative integer (independent of
        the weld's seed).

    Returns
    -------
    CameraFrames
        The frames that arrived, with their ground truth.
    """
    if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer (got {seed!r})")
    if camera.rate_hz > 0.5 / weld.sample_time:
        raise ValueError(
            f"camera.rate_hz must be at most half the weld's sample rate "
            f"({0.5 / weld.sample_time:g} Hz), got {camera.rate_hz:g}"
        )
    jitter_rng, noise_rng, drop_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
    )
    interval = 1.0 / camera.rate_hz
    t0 = float(weld.t[0])
    n_frames = math.floor(weld.duration * camera.rate_hz + 1e-9) + 1
    index = np.arange(n_frames)
    nominal = t0 + index * interval
    jitter = np.clip(
        jitter_rng.normal(0.0, camera.jitter_s, n_frames) if camera.jitter_s > 0 else 0.0,
        -_JITTER_CLIP * interval,
        _JITTER_CLIP * interval,
    )
    # a capture time cannot leave the weld: the first and last frames are clipped to it
    capture = np.clip(nominal + jitter, t0, float(weld.t[-1]))
    hand = CubicSpline(weld.t, weld.poses, axis=0)(capture)
    truth = CubicSpline(weld.t, weld.truth, axis=0)(capture)
    sigma = np.array([camera.noise_mm] * 3 + [camera.noise_deg] * 3)
    measured = hand + noise_rng.standard_normal((n_frames, 6)) * sigma
    keep = ~_drops(drop_rng, n_frames, camera.drop_probability, camera.burst_length)
    return CameraFrames(
        t=nominal[keep],
        capture_t=capture[keep],
        poses=measured[keep],
        hand=hand[keep],
        truth=truth[keep],
        frame_index=index[keep],
        n_frames=n_frames,
        camera=camera,
    )


def _drops(rng: np.random.Generator, n: int, p: float, burst: float | None) -> np.ndarray:
    """Which frames are dropped: Bernoulli(p), or a Gilbert-Elliott chain with mean burst."""
    u = rng.random(n)
    if burst is None or p == 0:
        return u < p
    leave = 1.0 / burst  # bad -> good
    enter = p * leave / (1.0 - p)  # good -> bad, so that the stationary bad fraction is p
    dropped = np.empty(n, dtype=bool)
    state = rng.random() < p  # start in the stationary distribution
    for k in range(n):
        dropped[k] = state
        state = (u[k] >= leave) if state else (u[k] < enter)
    return dropped


def _check(name: str, value: object, low: float, high: float) -> None:
    ok = (
        isinstance(value, int | float | np.integer | np.floating)
        and not isinstance(value, bool)
        and not math.isnan(value)  # type: ignore[arg-type]
        and low <= value <= high  # type: ignore[operator]
    )
    if not ok:
        raise ValueError(f"{name} must be in [{low:g}, {high:g}] (got {value!r})")
