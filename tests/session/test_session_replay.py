"""``teleweld session`` writes MCAP; ``teleweld replay`` feeds it through a fresh cell again.

Truths: the session's own in-memory trajectory (the log must hold it, to the float64
precision of metres and quaternions), the recorded log itself (a replay with the recorded
settings must give the same bits: same inputs, a cell that reads no clock), and the fact that
tracking does not depend on the extrapolation method (another method's replay agrees bit for
bit until the first switch to extrapolation, and differs after it).
"""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cell import CellSettings
from teleweld.cli import app
from teleweld.control import ControllerParams
from teleweld.extrapolation import ExtrapolationParams
from teleweld.session import (
    SessionWelder,
    compare_sessions,
    recorded_settings,
    replay_session,
    session_from_log,
    simulate_welder_session,
)
from teleweld.sessionlog import (
    SessionLogWriter,
    read_session,
    settings_from_json,
    settings_json,
    settings_with,
)

PRESSES = (18.0, 26.0)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "session.mcap"
    welder = SessionWelder(duration_s=32.0, handover_times=(PRESSES[0],), seed=5)
    with SessionLogWriter.open(path) as writer:
        result = simulate_welder_session(welder, PRESSES, log=writer)
    return path, result


def test_the_log_holds_the_session_as_it_ran(recorded):
    path, result = recorded
    log = read_session(path)
    assert not log.truncated
    assert log.cycles.t.size == result.t.size
    np.testing.assert_allclose(log.cycles.t, result.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(log.cycles.command, result.command, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log.cycles.state, result.state)
    np.testing.assert_array_equal(log.cycles.input_t, result.t)  # stored as float64: exact
    assert [e.kind for e in log.events] == [e.kind.value for e in result.events]
    assert len(log.fits) == 1 and log.fits[0].method == "teleweld"
    assert np.isfinite(log.fits[0].period_s) and 0 < log.fits[0].confidence <= 1
    # the report made from the log says what the run's own summary says
    again = session_from_log(log).summary()
    expected = result.summary()
    assert [s["to"] for s in again["switches"]] == [s["to"] for s in expected["switches"]]
    for a, b in zip(again["sections"], expected["sections"], strict=True):
        assert a["shape_error_pct"] == pytest.approx(b["shape_error_pct"], abs=1e-6)


def test_replay_with_the_recorded_settings_reproduces_the_command_bit_for_bit(recorded, tmp_path):
    path, _ = recorded
    log = read_session(path)
    run = replay_session(log, recorded_settings(log), tmp_path / "again.mcap")
    assert run.error is None and run.by == "cycle" and run.cycles == log.cycles.t.size
    again = read_session(tmp_path / "again.mcap")
    np.testing.assert_array_equal(again.cycles.command, log.cycles.command)
    np.testing.assert_array_equal(again.cycles.state, log.cycles.state)
    np.testing.assert_array_equal(again.cycles.hand, log.cycles.hand)
    np.testing.assert_array_equal(again.frames.poses, log.frames.poses)
    comparison = compare_sessions(log, again)
    assert comparison["command"]["identical"]
    assert comparison["command"]["max_difference"] == [0.0] * 6


def test_replay_with_another_method_reports_both(recorded, tmp_path):
    path, _ = recorded
    out = tmp_path / "paper.mcap"
    run = CliRunner().invoke(app, ["replay", str(path), "--method", "paper", "-o", str(out)])
    assert run.exit_code == 0, run.output
    report = json.loads((tmp_path / "paper.report.json").read_text())
    assert report["original"]["method"] == "teleweld" and report["replay"]["method"] == "paper"
    assert [f["method"] for f in report["original"]["fits"]] == ["teleweld"]
    assert [f["method"] for f in report["replay"]["fits"]] == ["paper"]
    for name in ("original", "replay"):
        assert [s["to"] for s in report[name]["switches"]][:1] == ["extrapolating"]
        assert any(s["shape_error_pct"] is not None for s in report[name]["sections"])
    assert (tmp_path / "paper.report.txt").read_text().count("fit ") == 2
    # tracking is the same whatever the method: identical up to the first switch
    original, replay = read_session(path), read_session(out)
    switch = int(np.flatnonzero(original.cycles.state != "tracking")[0])
    np.testing.assert_array_equal(replay.cycles.command[:switch], original.cycles.command[:switch])
    assert not report["command"]["identical"]
    assert report["command"]["first_difference_cycle"] > original.cycles.cycle[switch - 1]


def test_overrides_change_the_recorded_settings_and_bad_ones_are_named(recorded, tmp_path):
    path, _ = recorded
    out = tmp_path / "window.mcap"
    run = CliRunner().invoke(
        app, ["replay", str(path), "--set", "extrapolation.fit_window_s=10", "-o", str(out)]
    )
    assert run.exit_code == 0, run.output
    settings = recorded_settings(read_session(out))
    assert settings.controller.extrapolation.fit_window_s == 10.0
    for bad, words in [
        ("extrapolation.fit_window=3", "no key 'fit_window'"),
        ("nowhere.key=1", "unknown section 'nowhere'"),
        ("controller.method=guess", "method"),
        ("fit_window_s=3", "section.key=value"),
    ]:
        run = CliRunner().invoke(app, ["replay", str(path), "--set", bad, "-o", str(out)])
        assert run.exit_code == 2 and words in run.output, (bad, run.output)


def test_settings_round_trip_exactly_through_json():
    settings = CellSettings(
        controller=ControllerParams(
            extrapolation=ExtrapolationParams(fit_window_s=0.1 + 0.2, tremor_threshold_mm=2.5),
            method="paper",
        ),
        start_pose=(1.0 / 3.0, 2.0, 3.0, 4.0, 5.0, 6.0),
        watchdog_timeout_s=0.15,
    )
    assert settings_from_json(settings_json(settings)) == settings
    changed = settings_with(
        settings, ["cell.watchdog_timeout_s=0.2", 'controller.method="teleweld"']
    )
    assert changed.watchdog_timeout_s == 0.2 and changed.controller.method == "teleweld"
    assert changed.controller.extrapolation == settings.controller.extrapolation
