r"""The input filter: a linear Kalman filter with a PT-2 error observer.

The paper (Ebel et al., Robotics 2021, §2) uses "a linear Kalman filter and a PT-2 error
observer" from its reference [30] (Ebel et al., Robotics 2020, 9, 30) to turn the 50 Hz camera
poses into the 250 Hz trajectory the robot needs. Its parameters are not public; this is our
own design of that structure.

State model (per axis, Kalman filter)
-------------------------------------
Each of the six pose axes is an independent integrator chain. The default
(``kalman_states=3``) is a constant-acceleration model driven by white jerk of power spectral
density :math:`q` (``process_noise_mm`` or ``process_noise_deg``),

.. math::

    x = (p, \dot p, \ddot p)^T, \quad
    x_{k+1} = F(\Delta t_k)\, x_k + w_k, \quad
    F(\Delta t) = \begin{pmatrix} 1 & \Delta t & \Delta t^2/2 \\ 0 & 1 & \Delta t \\
    0 & 0 & 1 \end{pmatrix},

    Q(\Delta t) = q \begin{pmatrix} \Delta t^5/20 & \Delta t^4/8 & \Delta t^3/6 \\
    \Delta t^4/8 & \Delta t^3/3 & \Delta t^2/2 \\ \Delta t^3/6 & \Delta t^2/2 & \Delta t
    \end{pmatrix},

observed as :math:`z_k = p_k + v_k`, :math:`v_k \sim N(0, r^2)` with :math:`r` =
``measurement_noise_mm`` or ``measurement_noise_deg``. ``kalman_states=4`` adds the jerk as a
state (constant jerk, white snap; same construction, :math:`Q_{ij} = q\,\Delta
t^{7-i-j} / ((7-i-j)(3-i)!(3-j)!)`). The filter is updated once per accepted camera frame with
that frame's own timestamp, so :math:`\Delta t_k` is the true (jittered) frame interval and a
dropped frame simply makes one interval longer. The update uses the Joseph form. The three
translation axes share one covariance and the three angles another (every frame measures all
six axes at the same instants), so the cost is that of two small filters. A start (first
frame, or first frame after a stale period) sets :math:`p = z` and all derivatives to zero
with covariance diag(:math:`r^2`, ``initial_velocity_std``², ``initial_acceleration_std``²
[, ``initial_jerk_std``²]).

Tuning. With the defaults (:math:`q = 3\cdot10^5` mm²/s⁵, :math:`r = 0.1` mm, 50 Hz) the
steady-state Kalman gains are about (0.74, 24 /s, 390 /s²). The value was chosen on a
synthetic weave (0.8 + 1.6 Hz, a few mm, 0.1 mm noise, ``benchmarks/bench_filter.py``): a
smaller :math:`q` removes more noise on slow axes but the unmodelled jerk of the weave then
shows as error; a larger :math:`q` passes more noise. Measured there: a lead of 4 ms, 0.15 mm
RMS in y-z and a peak jerk of 4.6e5 mm/s³, against 11 ms / 0.25 mm / 4.8e7 mm/s³ for holding
the last frame and 21 ms / 0.40 mm / 2.8e7 mm/s³ for linear interpolation one frame late.
On a static axis the filter passes about the camera's noise (0.12 mm for 0.1 mm): it is
tuned for low lag on the weave, not for noise reduction. The constant-jerk model measured no
better on that signal at equal smoothness, so the simpler model is the default.

Between frames the Kalman estimate is predicted to any cycle time :math:`t` in closed form,
:math:`\hat p(t) = p + \dot p\,\tau + \ddot p\,\tau^2/2`, :math:`\tau = t - t_{frame}`.
This prediction is a smooth quadratic between frames but jumps (in position, velocity and
acceleration) at every frame by the Kalman correction.

PT-2 error observer (250 Hz output)
-----------------------------------
The output :math:`y` is the state of a second-order tracking stage whose error input is
:math:`e = \hat p - y`. The prediction's velocity and acceleration are fed forward, so

.. math::

    \ddot y = \ddot{\hat p} + 2\zeta\omega_n\,\dot e + \omega_n^2\, e
    \quad\Longleftrightarrow\quad
    \ddot e + 2\zeta\omega_n\,\dot e + \omega_n^2\, e = 0

between frames (:math:`\omega_n = 2\pi` ``observer_frequency_hz``, :math:`\zeta` =
``observer_damping``). Because of the feed-forward the observer adds no lag of its own: it
tracks the prediction exactly once the error has decayed, and a ramp or parabola is followed
with zero steady-state error. When a frame moves the prediction, the output does not move:
:math:`y` and :math:`\dot y` are states, so they are continuous; only the error :math:`e`,
:math:`\dot e` take over the Kalman correction, which the critically damped observer then
removes within a few :math:`1/\omega_n` without overshoot. The price of that smoothing:
the output carries the older corrections a little longer, i.e. it extrapolates an older
estimate with the constant-acceleration model, which on a weave shows as a small lead of a
few milliseconds (the unmodelled jerk, :math:`-\omega^2\dot p` for a sine, makes the
extrapolation run ahead). A higher ``observer_frequency_hz`` lowers that error and raises the
acceleration steps (peak jerk) in proportion to :math:`\omega_n^2`. The error ODE is solved
exactly (its 2x2 transition matrix), so the stage is stable for any cycle time.

Smoothness. Position and velocity of the output are continuous (C1); the acceleration is
continuous between frames and steps at a frame (or at the first cycle after it) by at most

.. math::

    |\Delta\ddot y| \le |\Delta\ddot{\hat p}| + 2\zeta\omega_n\,|\Delta\dot{\hat p}|
    + \omega_n^2\,|\Delta\hat p|,

the Kalman correction of acceleration, velocity and position weighted by the observer. So the
per-cycle change of velocity is bounded by the cycle time times the signal's own
acceleration plus that term, and a frame never steps the position or velocity.

Dropouts and re-initialisation
------------------------------
Without frames the prediction continues (status ``bridging``) up to ``max_dropout_s``; after
that the output holds its last position with zero velocity and acceleration (``stale``) and
the Kalman state is discarded. The next frame restarts the Kalman filter from that frame
alone, while the observer keeps its state (held position, zero velocity): the output is pulled
from the held position onto the new frame by the PT-2 stage, so position and velocity stay
continuous; the acceleration steps by at most :math:`\omega_n^2` times the distance to the new
frame (a 10 mm jump with the default 10 Hz observer: 39 m/s² peak acceleration, 0.23 m/s peak
velocity, 0.15 s to settle within 0.01 mm). The status is ``not_initialised`` until
``init_frames`` frames have been fused; the consumer must hold until it is ``ok``.

Gating (a frame is evidence, not a command)
-------------------------------------------
Every frame passes two gates before it reaches the state (counted per reason in
:class:`~teleweld.filtering.FilterCounters`). The *magnitude gate* refuses a position outside
the hand's workspace plus a margin and an angle beyond a limit, so no value larger than about
a metre ever enters the arithmetic (a frame of 1e308 mm once turned this state to NaN for the
rest of a session). The *innovation gate* is the χ² test of the Kalman innovation
:math:`\nu = z - \hat z^-` with its predicted covariance, per axis :math:`S_i = P^-_{00} +
r^2`, widened by the variance :math:`e_i^2` of the hand motion the model does not predict:

.. math::

    d^2 = \sum_{i=1}^{6} \frac{\nu_i^2}{S_i + e_i^2} \le \chi^2_6(1 - p),

with :math:`p` = ``gate_false_reject_probability``. A refused frame changes nothing; the next
one is predicted over the longer interval, so the gate widens as :math:`\Delta t^5`. After
``gate_reinit_frames`` refusals in a row the next refused frame re-initialises the filter on
itself: a real relocation is followed after N frames, a glitch of up to N frames is not.
Frame times more than ``max_dropout_s`` ahead of the newest cycle are refused, and an
interval longer than ``max_dropout_s`` restarts the filter instead of predicting across it,
so :math:`\Delta t` (and :math:`\Delta t^5` in Q) stays bounded; with these bounds no input
of any value or time makes the state or the output NaN or infinite (a property test feeds
every double).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import scipy.stats

from teleweld.filtering._base import _GatedFilter
from teleweld.filtering._params import N_AXES, FilterOutput, FilterParams

__all__ = ["PoseFilter", "observer_transition"]

_log = logging.getLogger("teleweld.filtering")

_GROUP = np.array([0, 0, 0, 1, 1, 1])
"""Covariance group of each axis: translations (mm) share one, angles (deg) the other."""


def observer_transition(omega: float, zeta: float, dt: float) -> tuple[float, float, float, float]:
    r"""Transition matrix of the PT-2 error ODE over a time step, in closed form.

    Solves :math:`\ddot e + 2\zeta\omega\dot e + \omega^2 e = 0` exactly:
    :math:`(e, \dot e)(t + dt) = \Phi(dt)\,(e, \dot e)(t)`.

    Parameters
    ----------
    omega : float
        Natural frequency, rad/s, > 0.
    zeta : float
        Damping ratio, > 0.
    dt : float
        Time step, s, >= 0.

    Returns
    -------
    tuple of float
        :math:`(\Phi_{11}, \Phi_{12}, \Phi_{21}, \Phi_{22})`, equal to
        ``scipy.linalg.expm([[0, 1], [-omega**2, -2*zeta*omega]] * dt)``.
    """
    if not (math.isfinite(omega) and omega > 0.0):
        raise ValueError(f"omega must be a finite number > 0 rad/s, got {omega!r}")
    if not (math.isfinite(zeta) and zeta > 0.0):
        raise ValueError(f"zeta must be a finite number > 0, got {zeta!r}")
    if not (math.isfinite(dt) and dt >= 0.0):
        raise ValueError(f"dt must be a finite number >= 0 s, got {dt!r}")
    sigma = zeta * omega
    decay = math.exp(-sigma * dt)
    if abs(zeta - 1.0) < 1e-12:  # the general forms below stay accurate closer than this
        return (
            decay * (1.0 + omega * dt),
            decay * dt,
            -decay * omega * omega * dt,
            decay * (1.0 - omega * dt),
        )
    if zeta < 1.0:
        wd = omega * math.sqrt(1.0 - zeta * zeta)
        c, s = math.cos(wd * dt), math.sin(wd * dt)
        s_over = s / wd
    else:
        wd = omega * math.sqrt(zeta * zeta - 1.0)
        c, s = math.cosh(wd * dt), math.sinh(wd * dt)
        s_over = s / wd
    return (
        decay * (c + sigma * s_over),
        decay * s_over,
        -decay * omega * omega * s_over,
        decay * (c - sigma * s_over),
    )


class PoseFilter(_GatedFilter):
    """Kalman filter + PT-2 error observer: 50 Hz camera frames in, 250 Hz C1 pose out.

    The design (state model, noise, observer, dropouts) is described in the module
    docstring of :mod:`teleweld.filtering._kalman`. Every call costs the same; nothing is
    allocated per call except the :class:`FilterOutput` when ``out`` is not given.

    Parameters
    ----------
    params : FilterParams, optional
        Tuning; the defaults suit a 50 Hz camera with 0.1 mm noise and hand motion up to
        a few hertz.

    Examples
    --------
    >>> import numpy as np
    >>> from teleweld.filtering import PoseFilter
    >>> f = PoseFilter()
    >>> for k in range(10):                      # a hand moving at 10 mm/s along y
    ...     _ = f.push_frame(0.02 * k, np.array([0.0, 0.2 * k, 0, 0, 0, 0]))
    >>> out = f.step(0.184)
    >>> str(out.status)
    'ok'
    """

    def __init__(self, params: FilterParams | None = None) -> None:
        super().__init__(params)
        p = self.params
        m = p.kalman_states
        self._m = m
        self._q = np.array([p.process_noise_mm, p.process_noise_deg])
        self._r2 = np.array([p.measurement_noise_mm, p.measurement_noise_deg]) ** 2
        self._omega = 2.0 * math.pi * p.observer_frequency_hz
        self._zeta = p.observer_damping
        self._phi_cycle = observer_transition(self._omega, self._zeta, p.cycle_time_s)
        # Kalman state per axis (position and its m-1 derivatives), covariance per group
        self._x = np.zeros((N_AXES, m))
        self._P = np.zeros((2, m, m))
        self._fact = np.array([math.factorial(i) for i in range(2 * m)], dtype=float)
        i = np.arange(m)
        self._qexp = (2 * m - 1) - i[:, None] - i[None, :]  # powers of dt in Q
        self._qden = (
            self._qexp * self._fact[m - 1 - i][:, None] * self._fact[m - 1 - i][None, :]
        ).astype(float)
        self._upper = (i[None, :] - i[:, None]) >= 0
        self._fexp = np.where(self._upper, i[None, :] - i[:, None], 0)  # powers of dt in F
        self._eye = np.eye(m)
        self._taylor = np.zeros(m)
        # innovation gate (Eq. of the module docstring) and the prediction it leaves
        self.gate_threshold = (
            math.inf
            if p.gate_false_reject_probability == 0.0
            else float(scipy.stats.chi2.isf(p.gate_false_reject_probability, N_AXES))
        )
        """χ²₆ quantile that the innovation's d² must not exceed (inf: gate off)."""
        self._model_error2 = np.array([p.gate_model_error_mm, p.gate_model_error_deg]) ** 2
        self.innovation_d2 = math.nan
        """d² of the newest frame tested against the prediction (NaN before the first)."""
        self._x_pred = np.zeros((N_AXES, m))
        self._P_pred = np.zeros((2, m, m))
        self._S = np.ones(2)
        self._K = np.zeros((2, m))
        self._innov = np.zeros(N_AXES)
        # observer (output) state
        self._y = np.zeros(N_AXES)
        self._yd = np.zeros(N_AXES)
        self._t_out: float | None = None
        # scratch
        self._e = np.zeros(N_AXES)
        self._ed = np.zeros(N_AXES)
        self._tmp = np.zeros(N_AXES)

    # -- Kalman filter --------------------------------------------------------------------
    def _transition(self, dt: float) -> np.ndarray:
        """F(dt) of the integrator chain: F_ij = dt^(j-i) / (j-i)! for j >= i, else 0."""
        return np.where(self._upper, dt**self._fexp / self._fact[self._fexp], 0.0)

    def _innovation_ok(self, t: float, z: np.ndarray) -> bool:
        r"""Predict to the frame and apply the χ² gate :math:`d^2 = \sum_i \nu_i^2/S_i`."""
        dt = t - self._t_frame
        F = self._transition(dt)
        Qn = dt**self._qexp / self._qden
        # predict: x <- F x, P <- F P F^T + Q (kept for _fuse)
        np.matmul(self._x, F.T, out=self._x_pred)
        self._P_pred = F @ self._P @ F.T + self._q[:, None, None] * Qn
        S = self._P_pred[:, 0, 0] + self._r2  # (2,) innovation variance per group
        self._S = S
        nu = self._innov
        np.subtract(z, self._x_pred[:, 0], out=nu)
        d2 = float(np.dot(nu * nu, 1.0 / (S + self._model_error2)[_GROUP]))
        self.innovation_d2 = d2
        return d2 <= self.gate_threshold

    def _fuse(self, t: float, z: np.ndarray, reinit: bool) -> None:
        if reinit:
            self._restart(z)
            return
        P, S, K = self._P_pred, self._S, self._K
        np.divide(P[:, :, 0], S[:, None], out=K)  # (2, m)
        # update with z = p + v (Joseph form), from the prediction _innovation_ok left
        self._x[:] = self._x_pred
        self._x += K[_GROUP] * self._innov[:, None]
        IKH = self._eye - K[:, :, None] * self._eye[0][None, None, :]
        self._P = (
            IKH @ P @ IKH.transpose(0, 2, 1)
            + self._r2[:, None, None] * K[:, :, None] * K[:, None, :]
        )
        if not (np.isfinite(self._x).all() and np.isfinite(self._P).all()):  # pragma: no cover
            # cannot happen with the gated inputs (a property test feeds every double); a
            # guard so that the state is never NaN even if the gates are ever loosened
            _log.error("Kalman state not finite after the frame at t=%r: restarting on it", t)
            self._restart(z)

    def _restart(self, z: np.ndarray) -> None:
        """Start the Kalman filter from one frame; the observer keeps (or takes) its state."""
        p = self.params
        self._x.fill(0.0)
        self._x[:, 0] = z
        self._P.fill(0.0)
        self._P[:, 0, 0] = self._r2
        self._P[:, 1, 1] = p.initial_velocity_std**2
        self._P[:, 2, 2] = p.initial_acceleration_std**2
        if self._m > 3:
            self._P[:, 3, 3] = p.initial_jerk_std**2
        if not self._started:
            self._y[:] = z  # very first frame: the output starts on it, at rest
            self._yd.fill(0.0)
            self._t_out = None
        elif self._stale:
            self._yd.fill(0.0)  # held at rest; y is the held position
            self._t_out = self._t_step

    def _predict_at(
        self, tau: float, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray | None
    ) -> None:
        """Write the Kalman prediction ``tau`` after the newest frame into the arrays."""
        c = self._taylor
        c[0] = 1.0
        for i in range(1, self._m):
            c[i] = c[i - 1] * tau / i
        m = self._m
        np.dot(self._x, c, out=pos)
        np.dot(self._x[:, 1:], c[: m - 1], out=vel)
        if acc is not None:
            np.dot(self._x[:, 2:], c[: m - 2], out=acc)

    # -- PT-2 error observer --------------------------------------------------------------
    def _evaluate(self, t: float, out: FilterOutput) -> None:
        if self._t_out is None:
            self._t_out = t
        dt = t - self._t_out
        if abs(dt - self.params.cycle_time_s) < 1e-9:
            f11, f12, f21, f22 = self._phi_cycle
        else:
            f11, f12, f21, f22 = observer_transition(self._omega, self._zeta, dt)
        e, ed, tmp = self._e, self._ed, self._tmp
        # error of the output against the prediction at the previous output time
        self._predict_at(self._t_out - self._t_frame, e, ed, None)
        e -= self._y  # e0 = p_hat(t_out) - y
        ed -= self._yd  # de0 = v_hat(t_out) - dy
        # propagate the error exactly: (e, de) <- Phi(dt) (e, de)
        np.multiply(e, f21, out=tmp)
        e *= f11
        e += f12 * ed
        ed *= f22
        ed += tmp
        # output = prediction at t minus the remaining error
        pos, vel, acc = out.position, out.velocity, out.acceleration
        self._predict_at(t - self._t_frame, pos, vel, acc)
        pos -= e
        vel -= ed
        # y'' = a_hat - e'' with e'' = -2 zeta omega e' - omega^2 e
        acc += (2.0 * self._zeta * self._omega) * ed
        acc += (self._omega * self._omega) * e
        self._y[:] = pos
        self._yd[:] = vel
        self._t_out = t

    def _enter_stale(self, hold: np.ndarray) -> None:
        hold[:] = self._y
        self._yd.fill(0.0)
