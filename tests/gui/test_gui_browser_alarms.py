"""The operator page's alarm list and start-up states in chromium, against the fake service.

What the page must show follows from the records the fake service sends (the wire format's
raised and cleared alarm records): one row per active condition, an acknowledgement that
every page sees, the row leaving for the history when the condition clears, brief routine
clamps counted, not listed; the start-up phase as a state in the banner, not an alarm.
"""

from __future__ import annotations

import pytest
from playwright.sync_api import Page, expect
from test_gui_browser import WAIT_MS, cell  # noqa: F401 - the fixture

pytestmark = pytest.mark.browser


def test_an_alarm_is_one_row_acknowledged_for_every_page_and_cleared_to_history(
    cell,  # noqa: F811
    page: Page,
    tmp_path,
):
    server, fake = cell
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(server.url)
    expect(page.locator("#state")).to_have_text("tracking", timeout=WAIT_MS)
    expect(page.locator("#alarm-count")).to_have_text("none active")
    fake.raise_alarm("watchdog", "pose source silent for 260 ms: the robot holds")
    fake.raise_alarm("workspace", "the command was held at the workspace's wall")
    rows = page.locator("#alarms tr")
    expect(rows).to_have_count(2, timeout=WAIT_MS)
    # most severe first, each with its severity and an acknowledge button
    expect(rows.nth(0)).to_have_attribute("data-kind", "watchdog")
    expect(rows.nth(0).locator("td").first).to_have_text("CRIT")
    expect(rows.nth(1).locator("td").first).to_have_text("WARN")
    expect(page.locator("#alarm-panel")).to_be_in_viewport()
    page.screenshot(path=tmp_path / "alarms-1280x800.png")
    # a second page (another operator's tablet) sees the acknowledgement made on the first
    other = page.context.new_page()
    other.goto(server.url)
    expect(other.locator("#alarms tr")).to_have_count(2, timeout=WAIT_MS)
    rows.nth(0).locator("button.ack").click()
    watchdog = other.locator('#alarms tr[data-kind="watchdog"]')
    expect(watchdog).to_have_class("sev-critical acked", timeout=WAIT_MS)
    expect(other.locator("#alarm-count")).to_have_text("2 active, 1 unacknowledged")
    # the acknowledged row goes below the unacknowledged one
    expect(other.locator("#alarms tr").nth(0)).to_have_attribute("data-kind", "workspace")
    # the watchdog clears: it leaves the active list for the history, acknowledged
    fake.raise_alarm("watchdog", "pose source silent", active=False, count=3)
    expect(rows).to_have_count(1, timeout=WAIT_MS)
    expect(page.locator("#history-count")).to_have_text("(1)")
    page.locator("#alarm-history-box summary").click()
    history = page.locator("#alarm-history tr").first
    expect(history.locator("td").nth(3)).to_have_text("×3")
    expect(history.locator("td").nth(6)).to_have_text("yes")
    # "acknowledge all" takes the rest
    page.locator("#ack-all").click()
    expect(page.locator("#alarm-count")).to_have_text("1 active, 0 unacknowledged", timeout=WAIT_MS)
    other.close()


def test_a_brief_clamp_is_counted_not_listed(cell, page: Page):  # noqa: F811
    server, fake = cell
    page.goto(server.url)
    expect(page.locator("#state")).to_have_text("tracking", timeout=WAIT_MS)
    fake.raise_alarm("acceleration-limit", "acceleration limit acted; the command was clamped")
    page.wait_for_timeout(50)
    fake.raise_alarm("acceleration-limit", "acceleration limit acted", active=False, count=2)
    expect(page.locator("#alarm-counters")).to_have_text(
        "routine (not alarms): 2 acceleration clamps", timeout=WAIT_MS
    )
    expect(page.locator("#alarms tr")).to_have_count(0)
    expect(page.locator("#history-count")).to_have_text("(0)")


def test_start_up_is_a_state_in_the_banner_not_an_alarm(cell, page: Page):  # noqa: F811
    server, fake = cell
    fake.phase = "waiting-for-camera"
    page.goto(server.url)
    expect(page.locator("#state")).to_have_text("waiting for camera", timeout=WAIT_MS)
    expect(page.locator("#alarms tr")).to_have_count(0)
    fake.phase = "running"
    expect(page.locator("#state")).to_have_text("tracking", timeout=WAIT_MS)


def test_the_hold_button_sends_a_hold_and_the_footswitch_releases_it(cell, page: Page):  # noqa: F811
    server, fake = cell
    page.goto(server.url)
    expect(page.locator("#state")).to_have_text("tracking", timeout=WAIT_MS)
    page.locator("#hold").click()
    expect(page.locator("#state")).to_have_text("held", timeout=WAIT_MS)
    assert fake.footswitches[-1]["action"] == "hold"  # the datagram of the wire format
    expect(page.locator("#state-banner")).to_have_attribute("data-state", "held")
    page.keyboard.press("Space")
    expect(page.locator("#state")).to_have_text("tracking", timeout=WAIT_MS)
    hold_seq = max(m["seq"] for m in fake.footswitches if m.get("action") == "hold")
    press = [m for m in fake.footswitches if m["seq"] > hold_seq]  # (repeats may interleave)
    assert press and all("action" not in m for m in press)  # a plain press
