"""A keyed GUI (``$TELEWELD_KEY`` set: it seals the pen and the footswitch) keeps strangers out.

The attack (red-team report, row 3): a local process without the key GETs ``/`` over plain
HTTP, reads the page token from it, and with no Origin header switches the source to the
pen and presses the footswitch; the GUI seals both with the cell's key and the robot moves.
The truths: a keyed GUI without an access token does not start; ``/`` without the access
token is refused and carries no page token; a request that drives the robot without an
Origin header (a non-browser) is refused even with the page token; and the page's own
requests (its origin, its tokens) still reach the service, sealed as RFC 2104 HMAC-SHA256
over ``teleweld-mac-v1 0x00 role 0x00 body`` (docs/security.md), checked here with the
standard library's ``hmac``.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import re
import secrets
import socket
import time

import httpx
import pytest
import websockets.exceptions
import websockets.sync.client
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from typer.testing import CliRunner

from teleweld.cli import app as cli
from teleweld.gui import GuiConfig, GuiServer, create_app

KEY = secrets.token_bytes(32)
SECRET = "operator-access-token-0123456789"
ORIGIN = "http://127.0.0.1:8000"
META = re.compile(r'<meta name="teleweld-token" content="([^"]+)">')
DRIVING = (
    ("/api/source", {"source": "pen"}),
    ("/api/footswitch", {}),
    ("/api/hold", {}),
    ("/api/alarms/ack", {}),
)


@pytest.fixture
def keyed(monkeypatch):
    monkeypatch.setenv("TELEWELD_KEY", KEY.hex())
    monkeypatch.delenv("TELEWELD_GUI_TOKEN", raising=False)


def _udp() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    return sock


def _opened(sock: socket.socket, role: str) -> dict:
    """The body of a sealed datagram, checked against an independent HMAC-SHA256."""
    data = sock.recv(65536)
    body, tag = data[:-32], data[-32:]
    expected = hmac.new(
        KEY, b"teleweld-mac-v1\x00" + role.encode() + b"\x00" + body, hashlib.sha256
    )
    assert hmac.compare_digest(tag, expected.digest())
    return json.loads(body)


def test_a_keyed_gui_without_an_access_token_refuses_to_start(keyed):
    with pytest.raises(ValueError, match="needs an access token"):
        create_app(GuiConfig(http_port=0, telemetry_port=0))
    result = CliRunner().invoke(cli, ["gui", "--port", "1"], env={"TELEWELD_KEY": KEY.hex()})
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "TELEWELD_KEY" in errors[0] and "--token" in errors[0]
    assert "operator page" not in result.output and "Traceback" not in result.output


def test_without_the_access_token_the_page_leaks_no_page_token(keyed):
    config = GuiConfig(http_port=0, telemetry_port=0, access_token=SECRET)
    with TestClient(create_app(config), base_url=ORIGIN) as client:
        token = client.app.state.page_token
        for path in ("/", "/?token=", "/?token=wrong-token-0123456789abc"):
            refused = client.get(path)
            assert refused.status_code == 401
            assert token not in refused.text and "teleweld-token" not in refused.text
        page = client.get(f"/?token={SECRET}")
        assert page.status_code == 200 and META.search(page.text)[1] == token


def test_without_an_origin_the_page_token_alone_drives_nothing(keyed):
    config = GuiConfig(http_port=0, telemetry_port=0, access_token=SECRET)
    with TestClient(create_app(config), base_url=ORIGIN) as client:
        token = client.app.state.page_token
        headers = {"x-teleweld-token": token, "content-type": "application/json"}
        for path, body in DRIVING:
            refused = client.post(path, content=json.dumps(body), headers=headers)
            assert refused.status_code == 403, (path, refused.text)
        with pytest.raises(WebSocketDisconnect) as info:
            with client.websocket_connect(f"ws://127.0.0.1:8000/ws?token={token}") as ws:
                ws.receive_json()
        assert info.value.code == 1008
        assert client.app.state.refused["origin"] == len(DRIVING) + 1
        assert client.app.state.poses.source == "welder-sim"
        assert client.app.state.footswitch.presses == 0
        # reads stay open to the token (a browser sends no Origin on a same-origin GET)
        assert client.get("/api/status", headers=headers).status_code == 200
        # the page's own origin with its token switches the source
        switched = client.post(
            "/api/source", content=b'{"source": "pen"}', headers={**headers, "origin": ORIGIN}
        )
        assert switched.status_code == 200 and switched.json()["pose_source"] == "pen"


def test_a_real_keyed_gui_on_loopback_serves_only_its_page(keyed):
    pose_sock, foot_sock = _udp(), _udp()
    config = GuiConfig(
        http_port=0,
        telemetry_port=0,
        footswitch_port=foot_sock.getsockname()[1],
        pose_port=pose_sock.getsockname()[1],
        switch_gap_s=0.0,
        access_token=SECRET,
    )
    try:
        with GuiServer(config) as gui, httpx.Client(timeout=10) as http:
            url, state = gui.url, gui.app.state
            origin = url.rstrip("/")
            ws_url = origin.replace("http://", "ws://") + "/ws?token="
            stranger = http.get(url)  # the attack: a plain GET of the page
            assert stranger.status_code == 401 and state.page_token not in stranger.text
            token = META.search(http.get(f"{url}?token={SECRET}").text)[1]
            assert token == state.page_token
            # even a stranger that somehow has the page token: no Origin, nothing moves
            for path, body in DRIVING:
                answer = http.post(url + path[1:], json=body, headers={"x-teleweld-token": token})
                assert answer.status_code == 403, (path, answer.text)
            with pytest.raises(websockets.exceptions.InvalidHandshake):
                with websockets.sync.client.connect(ws_url + token, open_timeout=10):
                    pass
            assert state.poses.source == "welder-sim" and state.footswitch.presses == 0
            # the page's own websocket (its origin, its token) switches to the pen and draws
            with websockets.sync.client.connect(
                ws_url + token, origin=origin, open_timeout=10
            ) as ws:
                assert json.loads(ws.recv(timeout=10))["type"] == "hello"
                ws.send(json.dumps({"type": "source", "source": "pen"}))
                deadline = time.monotonic() + 20
                while True:
                    assert time.monotonic() < deadline, "no sealed pen pose arrived"
                    ws.send(json.dumps({"type": "pen", "u": 0.5, "v": 0.5, "t": time.monotonic()}))
                    try:
                        pose = _opened(pose_sock, "pose")
                        break
                    except TimeoutError:
                        continue
                assert pose["source"] == "pen"
                ws.send(json.dumps({"type": "footswitch"}))
                foot_sock.settimeout(10)
                assert _opened(foot_sock, "footswitch")["source"] == "gui"
    finally:
        pose_sock.close()
        foot_sock.close()


@pytest.mark.parametrize("key", [KEY.hex(), ""])
def test_the_demo_gives_a_keyed_page_an_access_token_of_its_own(monkeypatch, key):
    from teleweld.cli._demo import _start_page

    monkeypatch.setenv("TELEWELD_KEY", key)
    gui, _, _, _, url = _start_page(False, "127.0.0.1", 0, None, GuiConfig().box)
    try:
        with httpx.Client(timeout=10) as http:
            page = http.get(url)
            assert page.status_code == 200
            assert META.search(page.text)[1] == gui.app.state.page_token
            if key:  # the printed address carries the token; the bare address is refused
                assert url.startswith(gui.url + "?token=") and len(url) > len(gui.url) + 30
                assert http.get(gui.url).status_code == 401
            else:  # the keyless demo is unchanged
                assert url == gui.url and gui.config.access_token is None
    finally:
        gui.stop()
