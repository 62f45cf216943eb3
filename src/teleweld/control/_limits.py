"""Safety limits for the commanded pose: velocity, acceleration and a workspace box."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MotionLimiter", "MotionLimits"]


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True)
class MotionLimits:
    """Limits the commanded pose must keep, every cycle.

    Parameters
    ----------
    max_speed_mm_s : float
        Largest translational speed (norm over x, y, z).
    max_acceleration_mm_s2 : float
        Largest translational acceleration (norm).
    max_angular_speed_deg_s : float
        Largest speed of each angle.
    max_angular_acceleration_deg_s2 : float
        Largest acceleration of each angle.
    workspace_min, workspace_max : tuple of 3 floats
        The box (mm, robot frame) the commanded position must stay in.

    Notes
    -----
    The default acceleration (20 m/s², about 2 g) lies above what the filtered hand itself
    does in the offline session — 1.5 m/s² at the median, 7.3 m/s² at the 99.9th percentile
    and 12 m/s² at most, tremor and camera frames included — so there the limiter acts on
    faults (a teleporting input, a bad model), not on the welder; at 5 m/s² it clamped a
    normal weld's tracking ~390 times a minute. In the live cell (frames arriving with the
    operating system's jitter) it still acts a few times a minute, besides the start from
    rest: 8 times in a 40 s demo.
    """

    max_speed_mm_s: float = 250.0
    max_acceleration_mm_s2: float = 20000.0
    max_angular_speed_deg_s: float = 90.0
    max_angular_acceleration_deg_s2: float = 5000.0
    workspace_min: tuple[float, float, float] = (-1000.0, -1000.0, -1000.0)
    workspace_max: tuple[float, float, float] = (1000.0, 1000.0, 1000.0)

    def __post_init__(self) -> None:
        _positive("max_speed_mm_s", self.max_speed_mm_s)
        _positive("max_acceleration_mm_s2", self.max_acceleration_mm_s2)
        _positive("max_angular_speed_deg_s", self.max_angular_speed_deg_s)
        _positive("max_angular_acceleration_deg_s2", self.max_angular_acceleration_deg_s2)
        low, high = np.asarray(self.workspace_min, float), np.asarray(self.workspace_max, float)
        if low.shape != (3,) or high.shape != (3,) or not np.all(np.isfinite([low, high])):
            raise ValueError("workspace_min and workspace_max must be 3 finite numbers each")
        if not np.all(low < high):
            raise ValueError(
                f"workspace_min must be below workspace_max on every axis, got {tuple(low)} "
                f"and {tuple(high)}"
            )


class MotionLimiter:
    """Turns a target pose into a command that keeps the limits.

    Each cycle the target is first clipped into the workspace, then the velocity it implies
    is capped (translation by its norm, each angle on its own), then the change of velocity
    is capped by the acceleration limit. So a command never jumps, never leaves the box and
    never carries NaN: a target that is not finite is replaced by the last command (a hold,
    decelerating within the acceleration limit).

    Parameters
    ----------
    limits : MotionLimits
        The limits.
    sample_time : float
        The cycle time (s).
    """

    def __init__(self, limits: MotionLimits, sample_time: float) -> None:
        _positive("sample_time", sample_time)
        self.limits = limits
        self.sample_time = sample_time
        self._low = np.asarray(limits.workspace_min, dtype=float)
        self._high = np.asarray(limits.workspace_max, dtype=float)
        self.pose = np.zeros(6)
        self.velocity = np.zeros(6)
        self.initialised = False

    def reset(self, pose: np.ndarray) -> None:
        """Start from ``pose`` at rest — where the robot is, even outside the workspace.

        A start outside the box is not pulled into it (that would be a motion nobody
        commanded): the box is widened to the robot's position for as long as it is outside,
        so a command may bring it back towards the box but never further out, and every
        such cycle reports ``"workspace"``.
        """
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (6,) or not np.all(np.isfinite(pose)):
            raise ValueError("the start pose must be 6 finite numbers")
        self.pose = pose.copy()
        self.velocity = np.zeros(6)
        self.initialised = True

    def outside(self) -> bool:
        """True while the commanded position is outside the workspace box."""
        p = self.pose[:3]
        return bool((p < self._low).any() or (p > self._high).any())

    def step(self, target: np.ndarray) -> tuple[np.ndarray, set[str]]:
        """Advance one cycle towards ``target``.

        Parameters
        ----------
        target : ndarray, shape (6,)
            Where the pose should be this cycle.

        Returns
        -------
        pose : ndarray, shape (6,)
            The limited command (a new array).
        limited : set of str
            Which limits acted: ``"workspace"``, ``"velocity"``, ``"acceleration"``,
            ``"invalid"``.
        """
        if not self.initialised:
            raise RuntimeError("call reset(pose) before the first step")
        limited: set[str] = set()
        dt = self.sample_time
        lim = self.limits
        target = np.asarray(target, dtype=float)
        if target.shape != (6,) or not np.isfinite(target).all():
            target = self.pose
            limited.add("invalid")
        wanted = target.copy()
        # The box, widened to where the robot is if it is outside: never further out.
        low = np.minimum(self._low, self.pose[:3])
        high = np.maximum(self._high, self.pose[:3])
        if self.outside():
            limited.add("workspace")
        clipped = np.clip(wanted[:3], low, high)
        if (clipped != wanted[:3]).any():
            limited.add("workspace")
            wanted[:3] = clipped
        velocity = (wanted - self.pose) / dt
        speed = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
        if speed > lim.max_speed_mm_s:
            velocity[:3] *= lim.max_speed_mm_s / speed
            limited.add("velocity")
        angular = velocity[3:]
        if (np.abs(angular) > lim.max_angular_speed_deg_s).any():
            np.clip(angular, -lim.max_angular_speed_deg_s, lim.max_angular_speed_deg_s, angular)
            limited.add("velocity")
        change = velocity - self.velocity
        step_limit = lim.max_acceleration_mm_s2 * dt
        norm = math.sqrt(change[0] ** 2 + change[1] ** 2 + change[2] ** 2)
        if norm > step_limit:
            change[:3] *= step_limit / norm
            limited.add("acceleration")
        angular_limit = lim.max_angular_acceleration_deg_s2 * dt
        if (np.abs(change[3:]) > angular_limit).any():
            np.clip(change[3:], -angular_limit, angular_limit, change[3:])
            limited.add("acceleration")
        velocity = self.velocity + change
        pose = self.pose + velocity * dt
        outside = np.clip(pose[:3], low, high)
        if (outside != pose[:3]).any():
            # Braking could not keep the box: stop at its wall (the only place a velocity
            # step is allowed, since leaving the workspace is worse).
            limited.add("workspace")
            velocity[:3] = (outside - self.pose[:3]) / dt
            pose[:3] = outside
        self.pose = pose
        self.velocity = velocity
        return pose.copy(), limited
