"""A whole welding session offline: the paper's Section 4 experiment, simulated.

A :class:`SessionWelder` welds a pattern, presses the footswitch near the box's wall, moves
the hand back to the middle of the input box while the robot continues, takes up the pattern
again and presses again. :func:`simulate_welder_session` films it (50 Hz camera), filters it
and runs the service's own :class:`teleweld.cell.CellCycle` on it cycle by cycle
(:func:`run_cell_session`, also for a recording); :func:`run_session` drives the bare
:class:`teleweld.control.HandoverController` with one hand pose per cycle.
"""

from teleweld.session._report import (
    STATE_COLOURS,
    plot_session,
    seam_coordinates,
    write_session_csv,
)
from teleweld.session._run import (
    DEFAULT_CAMERA,
    SessionResult,
    filtered_hand,
    run_cell_session,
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
    "run_cell_session",
    "run_session",
    "seam_coordinates",
    "simulate_welder_session",
    "write_session_csv",
]
