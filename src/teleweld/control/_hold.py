"""Hold: bring the commanded pose to a standstill along its path, at a constant deceleration.

A hold (the operator's hold button, or the unattended-extrapolation limit) must not stop the
robot with a jump, nor with the motion limiter's full 2 g: :class:`HoldRamp` lowers the
translational speed by ``a·T`` per cycle along the current direction of motion and each
angular speed by ``α·T`` towards zero, so a robot moving at ``v`` stops within
``v²/(2a)`` (the discrete sum is ``v²/(2a) − v·T/2`` up to ``a·T²``) and never changes its
velocity by more than ``a·T`` in a cycle. With ``a`` at most the limiter's acceleration the
limiter never has to clamp it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["HoldRamp"]


class HoldRamp:
    """A constant-deceleration stop of a 6-D command.

    Parameters
    ----------
    deceleration_mm_s2 : float
        Translational deceleration ``a`` (mm/s², > 0).
    angular_deceleration_deg_s2 : float
        Deceleration of each angle (deg/s², > 0).
    sample_time : float
        The cycle time ``T`` (s).
    velocity : ndarray, shape (6,)
        The command's velocity when the hold starts (mm/s, deg/s).
    """

    def __init__(
        self,
        deceleration_mm_s2: float,
        angular_deceleration_deg_s2: float,
        sample_time: float,
        velocity: np.ndarray,
    ) -> None:
        for name, value in (
            ("deceleration_mm_s2", deceleration_mm_s2),
            ("angular_deceleration_deg_s2", angular_deceleration_deg_s2),
            ("sample_time", sample_time),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        velocity = np.asarray(velocity, dtype=float)
        if velocity.shape != (6,) or not np.isfinite(velocity).all():
            raise ValueError("the velocity at the hold must be 6 finite numbers")
        self.sample_time = sample_time
        self._linear_step = deceleration_mm_s2 * sample_time
        self._angular_step = angular_deceleration_deg_s2 * sample_time
        self.velocity = velocity.copy()
        """The ramp's velocity of the last cycle (mm/s, deg/s)."""
        self._target = np.zeros(6)

    @property
    def standstill(self) -> bool:
        """True once the ramp has reached zero velocity."""
        return not self.velocity.any()

    def target(self, pose: np.ndarray) -> np.ndarray:
        """The next cycle's pose, from the current command ``pose`` (the same array each time)."""
        v = self.velocity
        speed = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
        if speed > self._linear_step:
            v[:3] *= 1.0 - self._linear_step / speed
        else:
            v[:3] = 0.0
        angular = v[3:]
        np.copyto(angular, np.sign(angular) * np.maximum(np.abs(angular) - self._angular_step, 0.0))
        np.multiply(v, self.sample_time, out=self._target)
        self._target += pose
        return self._target
