"""A synthetic 60 s session in closed form, for the session-log tests.

Robot cycles at 250 Hz from t = 1 s: the command and the hand are sines of known amplitude,
frequency and phase (angle A crosses +180 deg, so unwrapping is exercised), with their exact
derivatives as velocities; the state is tracking, then extrapolating from 25 s, resuming from
37 s and tracking again from 40 s; the hand is lost from 50 s to 51 s. Camera frames at 50 Hz
arrive 1.3 ms after each capture; two presses (at 25.96 s and 37.96 s), one fit (26 s), three
alarms, one event per state change and one diagnostics message a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from teleweld.sessionlog import HealthLevel, HealthStatus

T0 = 1.0
DURATION = 60.0
CYCLE = 0.004
FRAME = 0.02
ARRIVAL_DELAY = 0.0013

# per axis x, y, z (mm), a, b, c (deg): offset, amplitude, frequency (Hz), phase (rad)
COMMAND_WAVES = np.array(
    [
        (400.0, 5.0, 0.05, 0.0),
        (0.0, 120.0, 0.02, 0.3),
        (900.0, 8.0, 1.1, 1.0),
        (170.0, 20.0, 0.03, 0.0),
        (10.0, 15.0, 0.07, 0.5),
        (-30.0, 25.0, 0.04, 2.0),
    ]
)
HAND_WAVES = COMMAND_WAVES + np.array(
    [(-400.0, 0.0, 0.0, 0.2)] * 3 + [(-170.0, 0.0, 0.0, 0.2)] + [(0.0, 0.0, 0.0, 0.2)] * 2
)


def wave(waves: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Pose rows at times ``t``: offset + amplitude · sin(2π f t + phase)."""
    t = np.asarray(t, dtype=float)[:, None]
    off, amp, freq, phase = waves.T
    return off + amp * np.sin(2 * np.pi * freq * t + phase)


def wave_rate(waves: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The exact time derivative of :func:`wave`."""
    t = np.asarray(t, dtype=float)[:, None]
    _, amp, freq, phase = waves.T
    return amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t + phase)


def state_at(t: float) -> str:
    if 25.0 <= t < 37.0:
        return "extrapolating"
    if 37.0 <= t < 40.0:
        return "resuming"
    return "tracking"


@dataclass
class Synthetic:
    """The closed-form truth and a function that writes it to any writer or sink."""

    cycle_t: np.ndarray
    command: np.ndarray
    command_rate: np.ndarray
    hand: np.ndarray
    hand_rate: np.ndarray
    hand_valid: np.ndarray
    margin: np.ndarray
    compute_us: np.ndarray
    state: np.ndarray
    frame_t: np.ndarray
    frame_sender: np.ndarray
    frame_pose: np.ndarray
    press_t: tuple[float, ...]
    alarm_t: tuple[float, ...]
    fit_t: float
    diag_t: tuple[float, ...]

    @property
    def state_changes(self) -> list[tuple[float, str]]:
        change = np.flatnonzero(self.state[1:] != self.state[:-1]) + 1
        return [(float(self.cycle_t[i]), str(self.state[i])) for i in change]

    def write(self, log: object, *, cycles: int | None = None) -> None:
        """Hand every record to ``log`` in arrival order (cycles up to ``cycles``)."""
        n = self.cycle_t.size if cycles is None else cycles
        frame = 0
        press = 0
        alarms = list(self.alarm_t)
        changes = dict(self.state_changes)
        diag = 0
        for k in range(n):
            t = float(self.cycle_t[k])
            while frame < self.frame_t.size and self.frame_t[frame] <= t:
                log.write_frame(
                    float(self.frame_t[frame]),
                    self.frame_pose[frame],
                    sender_time=float(self.frame_sender[frame]),
                    seq=frame,
                    source="camera",
                    cycle=k,
                )
                frame += 1
            while press < len(self.press_t) and self.press_t[press] <= t:
                log.write_press(self.press_t[press], source="pedal", seq=press + 1, cycle=k)
                press += 1
            valid = bool(self.hand_valid[k])
            log.write_cycle(
                t,
                cycle=k,
                state=str(self.state[k]),
                command=self.command[k],
                hand=self.hand[k] if valid else None,
                margin_mm=float(self.margin[k]) if valid else None,
                near_edge=valid and self.margin[k] < 30.0,
                command_velocity=self.command_rate[k],
                hand_velocity=self.hand_rate[k] if valid else None,
                compute_us=float(self.compute_us[k]),
            )
            if t in changes:
                log.write_event(
                    t, kind="state", message=f"now {changes[t]}", details={"to": changes[t]}
                )
            if t == self.fit_t:
                log.write_fit(
                    t,
                    method="teleweld",
                    mode="pattern",
                    axes=("y", "z"),
                    period_s=1 / 1.1,
                    confidence=0.93,
                    fit_ms=12.5,
                    details={"method": "teleweld", "period_s": 1 / 1.1},
                )
            while alarms and alarms[0] <= t:
                log.write_alarm(alarms.pop(0), kind="workspace", message="held at the wall")
            if k % 250 == 0:
                log.write_diagnostics(
                    t,
                    [
                        HealthStatus(
                            "teleweld: robot link",
                            HealthLevel.OK,
                            "locked",
                            {"packets": str(k), "late": "0"},
                        ),
                        HealthStatus(
                            "teleweld: filter",
                            HealthLevel.WARN,
                            "coasting",
                            {"frames": str(frame)},
                            hardware_id="camera",
                        ),
                    ],
                )
                diag += 1


def make_synthetic() -> Synthetic:
    cycle_t = T0 + CYCLE * np.arange(round(DURATION / CYCLE))
    sender = FRAME * np.arange(round(DURATION / FRAME))
    frame_t = T0 + sender + ARRIVAL_DELAY
    hand_valid = ~((cycle_t >= T0 + 50.0) & (cycle_t < T0 + 51.0))
    hand = wave(HAND_WAVES, cycle_t)
    margin = 60.0 - np.abs(hand[:, 1]) * 0.4
    return Synthetic(
        cycle_t=cycle_t,
        command=wave(COMMAND_WAVES, cycle_t),
        command_rate=wave_rate(COMMAND_WAVES, cycle_t),
        hand=hand,
        hand_rate=wave_rate(HAND_WAVES, cycle_t),
        hand_valid=hand_valid,
        margin=margin,
        compute_us=40.0 + 10.0 * np.sin(2 * np.pi * 0.3 * cycle_t),
        state=np.array([state_at(t - T0) for t in cycle_t]),
        frame_t=frame_t,
        frame_sender=sender,
        frame_pose=wave(HAND_WAVES, sender),
        press_t=(float(cycle_t[6240]), float(cycle_t[9240])),
        alarm_t=tuple(float(cycle_t[k]) for k in (2625, 12500, 13563)),
        fit_t=float(cycle_t[6250]),
        diag_t=tuple(float(t) for t in cycle_t[::250]),
    )


@pytest.fixture(scope="session")
def synthetic() -> Synthetic:
    return make_synthetic()


@pytest.fixture(scope="session")
def written_log(synthetic: Synthetic, tmp_path_factory: pytest.TempPathFactory):
    """The synthetic session written once by a SessionLogWriter (path, writer)."""
    from teleweld.sessionlog import SessionLogWriter

    path = tmp_path_factory.mktemp("sessionlog") / "session.mcap"
    writer = SessionLogWriter.open(path, metadata={"method": "teleweld"})
    synthetic.write(writer)
    writer.close()
    assert writer.error is None and writer.rejected == 0, writer.last_rejection
    return path, writer
