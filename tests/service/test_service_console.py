"""What the service writes on its console: only its own session, in plain words.

An integrator reads `teleweld serve`'s log lines as what happened to the robot. The
warm-up before the loop runs a synthetic weave with a press through a cell of its own;
before it was silenced, its lines ("robot at 445, 0, 890", "tracking → extrapolating" at
t=15 s) came out before "serving: …", as if a robot had been welding.
"""

import dataclasses
import logging

from teleweld.cell import AlarmRecord, CellSettings, CycleOutput, LinkCounters
from teleweld.control import ControllerEvent, EventKind
from teleweld.service import warm_up
from teleweld.service._telemetry import CycleReporter
from teleweld.wire import AlarmKind, Severity


def _short_window() -> CellSettings:
    settings = CellSettings()
    controller = settings.controller
    extrapolation = dataclasses.replace(controller.extrapolation, fit_window_s=2.0)
    return dataclasses.replace(
        settings, controller=dataclasses.replace(controller, extrapolation=extrapolation)
    )


def test_the_warm_up_announces_nothing_on_the_service_console(caplog):
    with caplog.at_level(logging.DEBUG, logger="teleweld.service"):
        warm_up(_short_window())
    lines = [r.getMessage() for r in caplog.records if r.name == "teleweld.service"]
    assert lines == []


def _cycle_with(event: ControllerEvent, *alarms: AlarmRecord) -> CycleOutput:
    out = CycleOutput()
    out.events.append(event)
    out.alarms[:] = list(alarms)
    return out


def test_a_session_reporter_announces_its_events_and_a_quiet_one_only_keeps_them(caplog):
    event = ControllerEvent(15.204, EventKind.STATE, "tracking → extrapolating", {})
    loud, quiet = (
        CycleReporter(CellSettings().box, None),
        CycleReporter(CellSettings().box, None, announce=False),
    )
    with caplog.at_level(logging.INFO, logger="teleweld.service"):
        loud.report(_cycle_with(event), LinkCounters())
        announced = [r.getMessage() for r in caplog.records]
        caplog.clear()
        quiet.report(_cycle_with(event), LinkCounters())
        assert [r.getMessage() for r in caplog.records] == []
    assert announced == ["t=15.204 s state: tracking → extrapolating"]
    assert [e["message"] for e in quiet.events] == ["tracking → extrapolating"]


def test_a_cleared_alarm_says_how_often_it_occurred_in_plain_english(caplog):
    def cleared(count: int) -> AlarmRecord:
        return AlarmRecord(
            3.3, AlarmKind.ACCELERATION_LIMIT, Severity.ADVISORY, "clamped", False, count, 2.0
        )

    event = ControllerEvent(3.3, EventKind.STATE, "x", {})
    reporter = CycleReporter(CellSettings().box, None)
    with caplog.at_level(logging.INFO, logger="teleweld.service"):
        reporter.report(_cycle_with(event, cleared(1)), LinkCounters())
        reporter.report(_cycle_with(event, cleared(3)), LinkCounters())
    lines = [r.getMessage() for r in caplog.records if "cleared" in r.getMessage()]
    assert lines == [
        "t=3.300 s alarm acceleration-limit cleared (occurred once)",
        "t=3.300 s alarm acceleration-limit cleared (occurred 3 times)",
    ]
