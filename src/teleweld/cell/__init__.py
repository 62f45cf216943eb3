"""The cell's cycle, without sockets or a clock, and the seam to any robot.

:class:`CellCycle` is everything that happens in one robot cycle -- frame clock, input
filter, watchdog, angle mapping, handover controller, box margin and one book of alarm
conditions -- as ``cycle.update(CycleInput, CycleOutput)`` on objects allocated once. The
real-time service, the offline session and the warm-up all run it.

* :mod:`~teleweld.cell._cycle` -- :class:`CellCycle`, :class:`CycleInput`, :class:`CycleOutput`.
* :mod:`~teleweld.cell._settings` -- :class:`CellSettings`.
* :mod:`~teleweld.cell._alarms` -- :class:`AlarmBook`: alarms as raised/cleared conditions.
* :mod:`~teleweld.cell._frameclock` -- :class:`FrameClock`: frames onto the cycle's clock.
* :mod:`~teleweld.cell._link` -- the :class:`RobotLink` protocol and :class:`LinkPacket`.
* :mod:`~teleweld.cell._scripted` -- :class:`ScriptedLink`: a robot session replayed from a file.
* :mod:`~teleweld.cell._worker` -- :func:`close_controller`.
"""

from teleweld.cell._alarms import AlarmBook, AlarmRecord
from teleweld.cell._cycle import CellCounters, CellCycle, CycleInput, CycleOutput
from teleweld.cell._frameclock import FrameClock
from teleweld.cell._link import LinkCounters, LinkPacket, RobotLink
from teleweld.cell._scripted import ScriptedLink, read_packet_log, write_packet_log
from teleweld.cell._settings import CellSettings
from teleweld.cell._worker import close_controller

__all__ = [
    "AlarmBook",
    "AlarmRecord",
    "CellCounters",
    "CellCycle",
    "CellSettings",
    "CycleInput",
    "CycleOutput",
    "FrameClock",
    "LinkCounters",
    "LinkPacket",
    "RobotLink",
    "ScriptedLink",
    "close_controller",
    "read_packet_log",
    "write_packet_log",
]
