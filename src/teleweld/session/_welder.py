"""The synthetic welder of a session: welds, presses, repositions the hand, takes up again."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from teleweld.control import InputBox
from teleweld.motion import OperatorModel, SyntheticWeld, standard_pattern, synthesize_weld

if TYPE_CHECKING:
    from teleweld.session._agent import WelderAction

__all__ = ["SessionWelder", "reposition_profile"]


def reposition_profile(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    """A smooth 0 → 1 move (quintic smoothstep, C2) between ``start`` and ``start + duration``."""
    s = np.clip((np.asarray(t, dtype=float) - start) / duration, 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


@dataclasses.dataclass(frozen=True)
class SessionWelder:
    """A welder who performs the paper's experiment (Section 4.1-4.2).

    The hand welds the pattern from a start near the box's far wall; at every press that hands
    over to the extrapolation it waits ``reposition_delay_s``, then moves back along the travel
    direction to the middle of the box in ``reposition_s`` (a smooth move) while it keeps the
    rhythm of the pattern, so that it can take up the pattern again.

    Parameters
    ----------
    pattern : str
        Pattern kind (see :data:`teleweld.motion.PATTERNS`).
    duration_s : float
        Length of the session.
    handover_times : sequence of float
        Times of the presses that hand over to the extrapolation (the odd presses).
    wobble_mm, tremor_mm : float
        Hand wobble (1-3.5 Hz) and tremor (8-12 Hz) RMS.
    seed : int
        Seed of the operator's randomness.
    box : InputBox
        The input box.
    reposition_delay_s, reposition_s : float
        When and how fast the hand moves back after a handover.
    """

    pattern: str = "christmas-tree"
    duration_s: float = 100.0
    handover_times: Sequence[float] = (30.0,)
    wobble_mm: float = 1.0
    tremor_mm: float = 0.2
    seed: int = 0
    box: InputBox = dataclasses.field(default_factory=InputBox)
    reposition_delay_s: float = 0.5
    reposition_s: float = 3.0

    def weld(self, sample_time: float = 0.004, *, repositions: bool = True) -> SyntheticWeld:
        """The hand's motion (observed and true), with the repositioning moves in it.

        ``repositions=False``: the same weld without the moves (a welder who decides them
        as it goes, :class:`teleweld.session.WelderAgent`, adds its own).
        """
        pattern = standard_pattern(self.pattern)
        operator = OperatorModel(wobble_rms_mm=self.wobble_mm, tremor_rms_mm=self.tremor_mm)
        travel = np.asarray(pattern.travel_axis)  # (y, z) unit vector
        first = min(self.handover_times) if self.handover_times else self.duration_s
        # Start so that the hand is 10 mm inside the warning margin at the first handover.
        reach = 0.5 * self.box.size[2] - self.box.warning_margin_mm + 10.0
        start_along = reach - pattern.travel_speed_mm_s * first
        start = [*self.box.center, 0.0, 15.0, 0.0]
        start[1] += travel[0] * start_along
        start[2] += travel[1] * start_along
        weld = synthesize_weld(
            pattern,
            operator,
            self.duration_s,
            sample_time=sample_time,
            seed=self.seed,
            start_pose=tuple(start),
        )
        if not repositions:
            return weld
        shift = np.zeros_like(weld.t)
        centre = np.asarray(self.box.center[1:])
        for handover in sorted(self.handover_times):
            index = min(round(handover / sample_time), weld.t.size - 1)
            along = float(np.dot(weld.truth[index, 1:3] - centre, travel)) - shift[index]
            shift += along * reposition_profile(
                weld.t, handover + self.reposition_delay_s, self.reposition_s
            )
        move = np.zeros_like(weld.poses)
        move[:, 1] = -shift * travel[0]
        move[:, 2] = -shift * travel[1]
        return dataclasses.replace(weld, poses=weld.poses + move, truth=weld.truth + move)

    def watched_weld(
        self, actions: Sequence[WelderAction], sample_time: float = 0.004
    ) -> SyntheticWeld:
        """The motion of this welder when it decided its moves as it went.

        The weld without moves (:meth:`weld` with ``repositions=False``) with the moves of a
        :class:`teleweld.session.WelderAgent`'s ``actions`` put in as the pose simulator
        put them: a ``"reposition"`` decided at ``t`` brings the hand from where it is then
        back to the box middle along the travel (a smooth move from ``start`` over
        ``duration``), a ``"stop-reposition"`` keeps the hand where the move has brought it.

        Parameters
        ----------
        actions : sequence of WelderAction
            What the welder did, in order (``PoseSimResult.actions``).
        sample_time : float
            Time between samples (s).

        Returns
        -------
        SyntheticWeld
            Observed and true motion with the moves in it.
        """
        weld = self.weld(sample_time, repositions=False)
        travel = np.asarray(standard_pattern(self.pattern).travel_axis)
        along = (weld.truth[:, 1:3] - np.asarray(self.box.center[1:])) @ travel
        shift = np.zeros_like(weld.t)
        last = weld.t.size - 1
        for action in actions:
            i = min(int(np.searchsorted(weld.t, action.t)), last)
            if action.kind == "reposition":
                shift[i:] += (along[i] - shift[i]) * reposition_profile(
                    weld.t[i:], action.start, action.duration
                )
            elif action.kind == "stop-reposition":
                shift[i:] = shift[i]
        move = np.zeros_like(weld.poses)
        move[:, 1] = -shift * travel[0]
        move[:, 2] = -shift * travel[1]
        return dataclasses.replace(weld, poses=weld.poses + move, truth=weld.truth + move)
