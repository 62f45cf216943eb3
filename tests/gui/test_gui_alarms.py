"""The operator's alarm list (teleweld.gui.AlarmPanel) fed by the cell's own AlarmBook.

The peer is the cell's :class:`teleweld.cell.AlarmBook`, driven cycle by cycle with
conditions whose start and end times are chosen here; what the list must show follows from
those times (ISA-18.2 habits: one row per condition, routine clamps counted unless they
persist, cleared rows go to the history, acknowledgement kept across updates).
"""

from __future__ import annotations

import pytest

from teleweld.cell import AlarmBook
from teleweld.gui import AlarmPanel
from teleweld.wire import AlarmKind

DT = 0.004


def _run(conditions: dict[AlarmKind, list[tuple[float, float]]], until: float, panel=None):
    """Drive an AlarmBook for ``until`` s with each condition held over its intervals."""
    book = AlarmBook(DT, clear_after_s=0.5)
    panel = panel if panel is not None else AlarmPanel(persist_s=0.5, clear_after_s=0.5)
    for cycle in range(1, round(until / DT) + 1):
        t = cycle * DT
        book.tick(t)
        for kind, spans in conditions.items():
            if any(a <= t < b for a, b in spans):
                book.raise_alarm(kind, f"{kind.value} held")
        book.expire()
        records = [
            {
                "t": r.t,
                "kind": r.kind.value,
                "severity": r.severity.value,
                "active": r.active,
                "count": r.count,
                "message": r.message,
            }
            for r in book.changes
        ]
        panel.update(t, records)
    return panel


def test_a_brief_clamp_is_a_counter_not_an_alarm():
    panel = _run({AlarmKind.ACCELERATION_LIMIT: [(1.0, 1.2), (3.0, 3.1)]}, until=5.0)
    assert panel.active == []
    assert list(panel.history) == []
    assert panel.counters == {"acceleration-limit": 2}  # two separate conditions, each brief


def test_a_clamp_that_persists_becomes_one_alarm_and_clears_into_the_history():
    panel = _run({AlarmKind.VELOCITY_LIMIT: [(1.0, 2.5)]}, until=2.0)
    (row,) = panel.active  # held 1 s > 0.5 s: an alarm, shown once it persisted
    assert row.kind is AlarmKind.VELOCITY_LIMIT and row.severity.value == "advisory"
    assert row.first_t == pytest.approx(1.0, abs=DT)
    panel = _run({AlarmKind.VELOCITY_LIMIT: [(1.0, 2.5)]}, until=4.0)
    assert panel.active == []
    (row,) = panel.history
    assert row.cleared_t == pytest.approx(2.5 + 0.5, abs=2 * DT)  # absent clear_after_s
    assert row.last_t == pytest.approx(2.5, abs=2 * DT)
    assert panel.counters == {}


def test_one_row_per_condition_with_its_count_most_severe_first():
    # the workspace wall touched three times 0.3 s apart (never absent 0.5 s), a watchdog
    spans = [(1.0, 1.1), (1.4, 1.5), (1.8, 1.9)]
    panel = _run({AlarmKind.WORKSPACE: spans, AlarmKind.WATCHDOG: [(1.5, 9.0)]}, until=2.0)
    view = panel.view()
    assert [a["kind"] for a in view["active"]] == ["watchdog", "workspace"]
    assert [a["severity"] for a in view["active"]] == ["critical", "warning"]
    panel = _run({AlarmKind.WORKSPACE: spans, AlarmKind.WATCHDOG: [(1.5, 9.0)]}, until=3.0)
    (workspace,) = panel.history
    assert workspace.count == 3 and workspace.first_t == pytest.approx(1.0, abs=DT)


def test_an_acknowledgement_is_kept_until_the_condition_clears():
    panel = AlarmPanel()
    _run({AlarmKind.WATCHDOG: [(0.5, 2.0)]}, until=1.0, panel=panel)
    assert panel.view()["unacknowledged"] == 1
    assert panel.acknowledge("watchdog") == 1
    assert panel.acknowledge("watchdog") == 0  # already acknowledged
    assert panel.view()["active"][0]["acknowledged"] is True
    _run({AlarmKind.WATCHDOG: []}, until=1.0, panel=panel)  # a later cycle, still active
    assert panel.view()["unacknowledged"] == 0
    panel.update(3.0, [{"t": 3.0, "kind": "watchdog", "active": False, "count": 1}])
    assert panel.active == []
    assert panel.view()["history"][0]["acknowledged"] is True


def test_malformed_records_are_ignored():
    panel = AlarmPanel()
    bad = [
        {"t": 1.0, "kind": "no-such-kind"},
        {"t": float("nan"), "kind": "watchdog"},
        {"t": "soon", "kind": "watchdog"},
        {"kind": 3},
    ]
    assert panel.update(1.0, bad) is False
    assert panel.view()["active"] == []


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="persist_s"):
        AlarmPanel(persist_s=-1.0)
    with pytest.raises(ValueError, match="max_history"):
        AlarmPanel(max_history=0)
