"""A whole welding session offline: the paper's Section 4 experiment, simulated.

A :class:`SessionWelder` welds a pattern, presses the footswitch near the box's wall, moves
the hand back to the middle of the input box while the robot continues, takes up the pattern
again and presses again. :func:`simulate_welder_session` films it (50 Hz camera), filters it
(:class:`teleweld.filtering.PoseFilter`) and drives the
:class:`teleweld.control.HandoverController` cycle by cycle; :func:`run_session` does the same
for any hand input (e.g. a recording).
"""

from teleweld.session._report import STATE_COLOURS, plot_session, write_session_csv
from teleweld.session._run import (
    DEFAULT_CAMERA,
    SessionResult,
    filtered_hand,
    run_session,
    simulate_welder_session,
)
from teleweld.session._welder import SessionWelder, reposition_profile

__all__ = [
    "DEFAULT_CAMERA",
    "STATE_COLOURS",
    "SessionResult",
    "SessionWelder",
    "filtered_hand",
    "plot_session",
    "reposition_profile",
    "run_session",
    "simulate_welder_session",
    "write_session_csv",
]
