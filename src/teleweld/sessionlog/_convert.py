"""Units between teleweld (mm, KUKA A-B-C degrees, seconds) and ROS (m, quaternion, ns).

KUKA's A, B, C are intrinsic rotations about z, then the new y, then the new x:
``R = Rz(A) · Ry(B) · Rx(C)``. ROS messages are in SI units (REP 103): metres, quaternions
(x, y, z, w) and radians per second; times are integer nanoseconds.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "abc_from_quaternions",
    "angular_velocity_from_abc_rates",
    "ns_from_seconds",
    "quaternion_from_abc",
]

_HALF_RAD = math.pi / 360.0


def ns_from_seconds(t: float) -> int:
    """Seconds on the service clock as integer nanoseconds (rounded to the nearest).

    Parameters
    ----------
    t : float
        Time in seconds, finite and not negative.

    Returns
    -------
    int
        Nanoseconds.

    Raises
    ------
    ValueError
        If ``t`` is negative or not finite (an MCAP time is an unsigned 64-bit integer).
    """
    if not math.isfinite(t) or t < 0.0:
        raise ValueError(f"time {t!r} s must be finite and not negative")
    return round(t * 1e9)


def quaternion_from_abc(a: float, b: float, c: float) -> tuple[float, float, float, float]:
    """The unit quaternion of KUKA angles A, B, C (degrees).

    ``q = qz(A) ⊗ qy(B) ⊗ qx(C)`` (intrinsic z-y'-x''), in ROS order (x, y, z, w).

    Parameters
    ----------
    a, b, c : float
        Rotation about z, then y', then x'' (deg).

    Returns
    -------
    tuple of float
        ``(x, y, z, w)``.
    """
    ca, sa = math.cos(a * _HALF_RAD), math.sin(a * _HALF_RAD)
    cb, sb = math.cos(b * _HALF_RAD), math.sin(b * _HALF_RAD)
    cc, sc = math.cos(c * _HALF_RAD), math.sin(c * _HALF_RAD)
    return (
        ca * cb * sc - sa * sb * cc,
        ca * sb * cc + sa * cb * sc,
        sa * cb * cc - ca * sb * sc,
        ca * cb * cc + sa * sb * sc,
    )


def angular_velocity_from_abc_rates(
    a: float, b: float, c: float, a_dot: float, b_dot: float, c_dot: float
) -> tuple[float, float, float]:
    """The angular velocity vector (base frame) of KUKA angles changing at given rates.

    ``ω = Ȧ·e_z + Ḃ·Rz(A)e_y + Ċ·Rz(A)Ry(B)e_x``.

    Parameters
    ----------
    a, b, c : float
        The angles (deg).
    a_dot, b_dot, c_dot : float
        Their rates (deg/s).

    Returns
    -------
    tuple of float
        ``(ωx, ωy, ωz)`` in rad/s.
    """
    ra, rb = math.radians(a), math.radians(b)
    ad, bd, cd = math.radians(a_dot), math.radians(b_dot), math.radians(c_dot)
    sa, ca, sb, cb = math.sin(ra), math.cos(ra), math.sin(rb), math.cos(rb)
    return (-bd * sa + cd * ca * cb, bd * ca + cd * sa * cb, ad - cd * sb)


def abc_from_quaternions(quaternions: np.ndarray) -> np.ndarray:
    """KUKA angles A, B, C (degrees) of unit quaternions, unwrapped along the rows.

    Parameters
    ----------
    quaternions : ndarray, shape (N, 4)
        ``(x, y, z, w)`` per row.

    Returns
    -------
    ndarray, shape (N, 3)
        A, B, C per row (deg). The first row's angles lie in (-180, 180] (B in [-90, 90]);
        later rows are unwrapped so that no angle jumps by a full turn between rows.
        A pose written with B outside [-90, 90] deg comes back as the same rotation in its
        other A-B-C form (A ± 180, ±180 − B, C ± 180).
    """
    q = np.asarray(quaternions, dtype=float).reshape(-1, 4)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    a = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    b = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    c = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    angles = np.degrees(np.column_stack([a, b, c]))
    if angles.shape[0] > 1:
        finite = np.all(np.isfinite(angles), axis=1)
        angles[finite] = np.unwrap(angles[finite], period=360.0, axis=0)
    return angles
