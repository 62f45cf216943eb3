"""Hold and the unattended-extrapolation limit, against closed forms.

A robot moving at a constant speed v and held with deceleration a stops within v²/(2a)
(the discrete ramp: v²/(2a) − v·T/2, to within a·T²) and never changes its velocity by
more than a·T in a cycle; a press releases it, and tracking takes up the hand from where
the robot stands (no jump). Past ``max_unattended_s`` of extrapolation the robot is held
with an ``unattended-limit`` alarm until a press.
"""

import math

import numpy as np
import pytest

from teleweld.control import (
    AlarmKind,
    ControllerParams,
    ControlState,
    EventKind,
    Footswitch,
    HandoverController,
    HoldRamp,
    HoldRequest,
)

T = 0.004
START = np.array([100.0, 20.0, -30.0, 0.0, 15.0, 0.0])
V = 80.0  # mm/s along y


def line(t):
    """A hand moving at V along y, angles constant."""
    return np.array([150.0, V * t, 0.0, 2.0, 10.0, -5.0])


def _held_run(a, cycles_before=500, cycles_held=1500, hold_cycle=None):
    params = ControllerParams(hold_deceleration_mm_s2=a)
    controller = HandoverController(START, params)
    commands = []
    hold_cycle = cycles_before if hold_cycle is None else hold_cycle
    for i in range(1, cycles_before + cycles_held + 1):
        events = [HoldRequest(i * T)] if i == hold_cycle else []
        commands.append(controller.step(line(i * T), events))
    return controller, commands


@pytest.mark.parametrize("a", [250.0, 1000.0, 4000.0])
def test_a_hold_stops_within_the_closed_form_distance_and_stays(a):
    controller, commands = _held_run(a)
    before = commands[498]  # the last command before the hold's cycle
    v0 = float(np.linalg.norm(before.velocity[:3]))
    assert v0 == pytest.approx(V, rel=1e-6)  # tracking at the hand's speed
    stop = commands[-1].pose[:3]
    distance = float(np.linalg.norm(stop - before.pose[:3]))
    closed = v0 * v0 / (2 * a)
    assert closed - v0 * T - a * T * T <= distance <= closed + a * T * T
    # it stopped along its path (y only) and stays stopped although the hand moves on
    np.testing.assert_allclose(stop[[0, 2]], before.pose[[0, 2]], atol=1e-9)
    assert np.all(commands[-1].velocity == 0.0)
    assert controller.held
    # never a step beyond the hold's deceleration, so the limiter never clamped
    velocities = np.array([c.velocity[:3] for c in commands[499:]])
    steps = np.linalg.norm(np.diff(velocities, axis=0), axis=1)
    assert steps.max() <= a * T * (1 + 1e-9)
    assert all(not c.limited for c in commands[499:])
    kinds = [(e.kind, e.details.get("action")) for c in commands for e in c.events]
    assert kinds.count((EventKind.HOLD, "start")) == 1
    assert kinds.count((EventKind.HOLD, "standstill")) == 1


def test_a_press_releases_the_hold_and_tracking_takes_up_the_hand_without_a_jump():
    controller, commands = _held_run(1000.0, cycles_held=300)
    stopped = commands[-1].pose.copy()
    n = len(commands)
    released = controller.step(line((n + 1) * T), [Footswitch((n + 1) * T)])
    assert not controller.held
    assert [e.details.get("action") for e in released.events] == ["release"]
    after = [controller.step(line(i * T)) for i in range(n + 2, n + 600)]
    # the first command after the release is where the robot stood: continuity
    assert float(np.linalg.norm(released.pose[:3] - stopped[:3])) <= 1000.0 * T * T + 1e-9
    # then, once the C2 blend from the standstill has ended (at most 2 s), the robot follows
    # the hand's motion from there (offset = robot − hand of the last held cycle)
    offset = stopped[:3] - line(n * T)[:3]
    np.testing.assert_allclose(after[-1].pose[:3] - line((n + 599) * T)[:3], offset, atol=1e-9)
    assert after[-1].state is ControlState.TRACKING


def test_unattended_extrapolation_is_held_at_its_limit_with_an_alarm():
    limit = 2.0
    params = ControllerParams(max_unattended_s=limit, hold_deceleration_mm_s2=500.0)
    controller = HandoverController(START, params)
    weave = lambda t: np.array(  # noqa: E731
        [150.0, 6.0 * math.sin(2 * math.pi * t / 1.25), 2.0 * t, 2.0, 10.0, -5.0]
    )
    press = round(16.0 / T)
    commands = []
    for i in range(1, press + round(6.0 / T)):
        events = [Footswitch(i * T)] if i == press else []
        commands.append(controller.step(weave(i * T), events))
    started = next(
        c.t for c in commands for e in c.events if e.details.get("to") == "extrapolating"
    )
    holds = [(c.t, e) for c in commands for e in c.events if e.kind is EventKind.HOLD]
    (t_hold, start), (t_still, _) = holds
    assert start.details == {
        "action": "start",
        "reason": "unattended",
        "stopping_distance_mm": pytest.approx(start.details["stopping_distance_mm"]),
    }
    assert t_hold == pytest.approx(started + limit, abs=T)
    # the alarm holds from the limit on, every cycle, until released
    alarmed = [c.t for c in commands if AlarmKind.UNATTENDED_LIMIT in c.conditions]
    assert alarmed[0] == pytest.approx(t_hold, abs=T) and alarmed[-1] == commands[-1].t
    v0 = float(np.linalg.norm(commands[round(t_hold / T) - 2].velocity[:3]))
    assert t_still - t_hold == pytest.approx(v0 / 500.0, abs=2 * T)  # v/a to standstill
    assert np.all(commands[-1].velocity == 0.0)


def test_bad_hold_settings_are_named():
    with pytest.raises(ValueError, match="hold_deceleration_mm_s2"):
        ControllerParams(hold_deceleration_mm_s2=1e9)
    with pytest.raises(ValueError, match="max_unattended_s"):
        ControllerParams(max_unattended_s=-1.0)
    with pytest.raises(ValueError, match="velocity"):
        HoldRamp(100.0, 10.0, T, np.array([np.nan] * 6))


def _page_held(authenticated_hold=True):
    """A robot tracking the line, held by a request (authenticated or plain) at cycle 500."""
    controller = HandoverController(START, ControllerParams(hold_deceleration_mm_s2=1000.0))
    for i in range(1, 801):
        events = [HoldRequest(i * T, "gui", authenticated_hold)] if i == 500 else []
        controller.step(line(i * T), events)
    return controller, 800


def test_a_plain_press_does_not_release_a_hold_an_authenticated_request_set():
    controller, n = _page_held()
    stood = controller.step(line((n + 1) * T)).pose.copy()
    refusals = []
    for i in range(n + 2, n + 502):  # a forged press every 4 cycles for 2 s
        events = [Footswitch(i * T, "forged", authenticated=False)] if i % 4 == 0 else []
        command = controller.step(line(i * T), events)
        refusals += [e for e in command.events if e.kind is EventKind.REFUSED]
        assert controller.held
        np.testing.assert_array_equal(command.pose, stood)  # not a µm of motion
    assert controller.releases_refused == 125
    assert len(refusals) == 2  # one a second, not one a press
    assert "'forged'" in refusals[0].message and "on the page" in refusals[0].message
    # the page's own press (authenticated) releases it
    released = controller.step(line((n + 502) * T), [Footswitch((n + 502) * T, "gui")])
    assert not controller.held
    assert [e.details.get("action") for e in released.events] == ["release"]


def test_a_plain_hold_is_released_by_a_plain_press_as_before():
    controller, n = _page_held(authenticated_hold=False)
    controller.step(line((n + 1) * T), [Footswitch((n + 1) * T, "pedal", authenticated=False)])
    assert not controller.held and controller.releases_refused == 0


def test_an_authenticated_hold_on_top_of_a_plain_one_guards_it_and_a_plain_one_never_unguards():
    controller, n = _page_held(authenticated_hold=False)
    controller.step(line((n + 1) * T), [HoldRequest((n + 1) * T, "gui")])  # the page's
    controller.step(line((n + 2) * T), [HoldRequest((n + 2) * T, "x", authenticated=False)])
    controller.step(line((n + 3) * T), [Footswitch((n + 3) * T, "x", authenticated=False)])
    assert controller.held and controller.releases_refused == 1
    controller.step(line((n + 4) * T), [Footswitch((n + 4) * T, "gui")])
    assert not controller.held
