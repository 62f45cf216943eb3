"""The real page of a keyed GUI, in a real browser: opened with ``?token=``, it still drives.

The GUI holds the cell's key (``$TELEWELD_KEY``), so it needs an access token and an Origin
header on the websocket (docs/security.md). The browser sends its Origin by itself; the
page's footswitch must arrive at the service sealed (checked with the standard library's
HMAC-SHA256 over ``teleweld-mac-v1 0x00 footswitch 0x00 body``) and its source button must
switch the GUI to the pen.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import secrets
import socket
import time

import pytest
from playwright.sync_api import Page, expect

from teleweld.gui import GuiConfig, GuiServer

pytestmark = pytest.mark.browser

WAIT_MS = 20_000  # a hang guard only
KEY = secrets.token_bytes(32)
SECRET = "operator-access-token-0123456789"


def test_the_keyed_page_with_its_access_token_presses_and_switches(monkeypatch, page: Page):
    monkeypatch.setenv("TELEWELD_KEY", KEY.hex())
    foot, pose = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    for sock in (foot, pose):
        sock.bind(("127.0.0.1", 0))
    foot.settimeout(WAIT_MS / 1000)
    config = GuiConfig(
        http_port=0,
        telemetry_port=0,
        footswitch_port=foot.getsockname()[1],
        pose_port=pose.getsockname()[1],
        switch_gap_s=0.0,
        access_token=SECRET,
    )
    try:
        with GuiServer(config) as server:
            assert page.goto(server.url).status == 401
            page.goto(f"{server.url}?token={SECRET}")
            expect(page.locator("#conn")).to_have_text("connected", timeout=WAIT_MS)
            page.keyboard.press("Space")
            data = foot.recv(65536)
            body, tag = data[:-32], data[-32:]
            mac = hmac.new(KEY, b"teleweld-mac-v1\x00footswitch\x00" + body, hashlib.sha256)
            assert hmac.compare_digest(tag, mac.digest())
            assert json.loads(body)["source"] == "gui"
            page.locator("#src-pen").click()
            deadline = time.monotonic() + WAIT_MS / 1000
            while server.app.state.poses.source != "pen":
                assert time.monotonic() < deadline, "the page's source button did nothing"
                time.sleep(0.02)
            assert server.app.state.refused["origin"] == 0
    finally:
        foot.close()
        pose.close()
