"""A whole welding session offline: the paper's Section 4 experiment, simulated.

A :class:`SessionWelder` welds a pattern, presses the footswitch near the box's wall, moves
the hand back to the middle of the input box while the robot continues, takes up the pattern
again and presses again. :func:`simulate_welder_session` films it (50 Hz camera), filters it
and runs the service's own :class:`teleweld.cell.CellCycle` on it cycle by cycle
(:func:`run_cell_session`, also for a recording); :func:`run_session` drives the bare
:class:`teleweld.control.HandoverController` with one hand pose per cycle. Both cell paths
can write the session log (MCAP) as they go; :func:`session_from_log` reads any session log
back into a :class:`SessionResult` (the reports' one source), :func:`replay_session` feeds
a log's recorded inputs through a fresh cell with other settings and
:func:`compare_sessions` sets old against new.
"""

from teleweld.session._agent import WelderAction, WelderAgent, WelderMode
from teleweld.session._fromlog import (
    WELDER_METADATA,
    session_from_log,
    welder_from_log,
    welder_metadata,
)
from teleweld.session._reach import (
    REACH_STEP,
    ROBOT_START_POSE,
    executed_report,
    reach_report,
    robot_path,
)
from teleweld.session._replay import (
    ReplayRun,
    compare_sessions,
    recorded_settings,
    replay_session,
)
from teleweld.session._report import (
    STATE_COLOURS,
    plot_session,
    seam_coordinates,
    tracked_hand,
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
    "REACH_STEP",
    "ROBOT_START_POSE",
    "STATE_COLOURS",
    "WELDER_METADATA",
    "ReplayRun",
    "SessionResult",
    "SessionWelder",
    "WelderAction",
    "WelderAgent",
    "WelderMode",
    "compare_sessions",
    "executed_report",
    "filtered_hand",
    "plot_session",
    "reach_report",
    "recorded_settings",
    "replay_session",
    "reposition_profile",
    "robot_path",
    "run_cell_session",
    "run_session",
    "seam_coordinates",
    "session_from_log",
    "simulate_welder_session",
    "tracked_hand",
    "welder_from_log",
    "welder_metadata",
    "write_session_csv",
]
