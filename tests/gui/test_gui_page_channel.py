"""The GUI server's presses over the service's page channel: only the operator's.

A real GUI server (uvicorn on a thread) with a real page socket (the service's end,
:func:`teleweld.wire.bind_page_socket`) and a real UDP footswitch port. The page token a
keyless page hands to anyone does not make a request the operator's: the kernel's table
of loopback sockets says which user runs the client (``teleweld.gui._peer``), checked here
against ``os.geteuid()`` and against a client run as user 65534.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import pytest

from teleweld.gui import GuiConfig, GuiServer
from teleweld.gui._peer import peer_uid
from teleweld.wire import bind_page_socket, decode_footswitch, receive_page


def _service_ends(prefix: str) -> tuple[Path, socket.socket, socket.socket, GuiConfig]:
    """A fresh folder, the service's page socket in it and its footswitch port, and the
    GUI's configuration pointed at both."""
    base = Path(tempfile.mkdtemp(prefix=prefix))
    path = base / "run" / "page.sock"
    page = bind_page_socket(path)
    foot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    foot.bind(("127.0.0.1", 0))
    foot.settimeout(0.5)
    config = GuiConfig(
        http_port=0,
        telemetry_port=0,
        footswitch_port=foot.getsockname()[1],
        pose_port=9,
        page_socket=str(path),
    )
    return base, page, foot, config


@pytest.fixture
def cell():
    """A page socket and a footswitch port (the service's ends), and a GUI pointed at them."""
    base, page, foot, config = _service_ends("teleweld-gui-page-")
    base.chmod(0o755)  # user 65534 may reach the GUI over TCP; the channel itself is 0700
    with GuiServer(config) as server:
        yield server, page, foot
    page.close()
    foot.close()
    shutil.rmtree(base)


def _token(url: str) -> str:
    text = httpx.get(url, timeout=10).text
    return re.search(r'name="teleweld-token" content="([^"]+)"', text).group(1)


def _page_messages(page: socket.socket) -> list:
    time.sleep(0.1)  # loopback delivery of the three copies
    out = []
    while (item := receive_page(page)) is not None:
        out.append((decode_footswitch(item[0]).action, item[1]))
    return out


def _udp_messages(foot: socket.socket) -> list:
    out = []
    try:
        while True:
            out.append(decode_footswitch(foot.recv(4096)).action)
    except TimeoutError:
        return out


def test_this_users_hold_and_press_go_over_the_page_channel(cell):
    server, page, foot = cell
    headers = {"Content-Type": "application/json", "X-Teleweld-Token": _token(server.url)}
    with httpx.Client(base_url=server.url, headers=headers, timeout=10) as client:
        assert client.post("/api/hold").status_code == 200
        assert _page_messages(page) == [("hold", os.geteuid())] * 3
        assert client.post("/api/footswitch").status_code == 200
        assert _page_messages(page) == [("press", os.geteuid())] * 3
        assert client.get("/api/status").json()["footswitch_via_page"] == 6
    assert _udp_messages(foot) == []


_HTTP_AND_TOKEN = """

def http(request):
    with socket.create_connection(("127.0.0.1", port)) as s:
        s.sendall(request.encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    return data.decode()


page = http(f"GET / HTTP/1.0\\r\\nHost: 127.0.0.1:{port}\\r\\n\\r\\n")
token = re.search(r'name="teleweld-token" content="([^"]+)"', page).group(1)
"""
"""A plain HTTP/1.0 client of ``port`` and the page token it reads from ``/``."""

_AS_NOBODY = (
    """
import encodings.idna, os, re, socket, sys  # the codec loaded while its file is readable
port = int(sys.argv[1])
os.setgid(65534); os.setuid(65534)  # from here on no file of root's is read (plain HTTP/1.0)

"""
    + _HTTP_AND_TOKEN
    + """for what in ("hold", "footswitch"):
    reply = http(
        f"POST /api/{what} HTTP/1.0\\r\\nHost: 127.0.0.1:{port}\\r\\n"
        f"Content-Type: application/json\\r\\nX-Teleweld-Token: {token}\\r\\n"
        "Content-Length: 2\\r\\n\\r\\n{}"
    )
    print(reply.split()[1])
"""
)


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to run a client as another user")
def test_another_users_requests_go_to_the_footswitch_port_not_the_page_channel(cell):
    server, page, foot = cell
    run = [sys.executable, "-c", _AS_NOBODY, server.url.rstrip("/").rsplit(":", 1)[1]]
    done = subprocess.run(run, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["200", "200"]  # the keyless page lets it in, as before
    assert _page_messages(page) == []  # but not as the operator
    assert sorted(_udp_messages(foot)) == ["hold"] * 3 + ["press"] * 3  # repeats interleave


_NOBODY_FORWARDED = (
    """
import encodings.idna, os, re, socket, sys
port, named = int(sys.argv[1]), sys.argv[2:]
os.setgid(65534); os.setuid(65534)

"""
    + _HTTP_AND_TOKEN
    + """for header in named:
    reply = http(
        f"POST /api/footswitch HTTP/1.0\\r\\nHost: 127.0.0.1:{port}\\r\\n"
        f"Content-Type: application/json\\r\\nX-Teleweld-Token: {token}\\r\\n"
        f"{header}\\r\\nContent-Length: 2\\r\\n\\r\\n{{}}"
    )
    print(reply.split()[1])
"""
)


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to run a client as another user")
@pytest.mark.parametrize("believed", [False, True], ids=["own-server", "proxy-headers-believed"])
def test_another_user_naming_this_users_sockets_in_forwarded_headers_is_not_the_operator(
    believed,
):
    """User 65534 names, in X-Forwarded-For / Forwarded, sockets of this user's: the GUI
    server's own end of its connection (local address = the GUI's port) and the client end
    of a connection this user keeps open to the GUI. Both are this user's in the kernel's
    table; neither request is this user's, also where the server believes the headers
    (uvicorn's default from 127.0.0.1, as ``uvicorn.run`` without ``proxy_headers=False``)."""
    base, page, foot, config = _service_ends("teleweld-gui-fwd-")
    server = GuiServer(config)
    server._server.config.proxy_headers = believed  # read when the server starts
    try:
        with server:
            port = int(server.url.rstrip("/").rsplit(":", 1)[1])
            held = socket.create_connection(("127.0.0.1", port))  # this user's, kept open
            named = [
                f"X-Forwarded-For: 127.0.0.1:{port}",
                f"X-Forwarded-For: 127.0.0.1:{held.getsockname()[1]}",
                f'Forwarded: for="127.0.0.1:{held.getsockname()[1]}"',
            ]
            run = [sys.executable, "-c", _NOBODY_FORWARDED, str(port), *named]
            done = subprocess.run(run, capture_output=True, text=True, timeout=60)
            held.close()
            assert done.returncode == 0, done.stderr
            assert done.stdout.split() == ["200"] * 3
            assert _page_messages(page) == []  # none of them as the operator
            assert _udp_messages(foot) == ["press"] * 9  # all as a plain sender's
    finally:
        page.close()
        foot.close()
        shutil.rmtree(base)


def test_the_peer_of_a_loopback_connection_is_this_user_and_a_remote_one_is_unknown():
    server = socket.create_server(("127.0.0.1", 0))
    client = socket.create_connection(server.getsockname())
    accepted, address = server.accept()
    assert peer_uid(address) == os.geteuid()
    assert peer_uid(("192.0.2.7", address[1])) is None  # not this machine's socket
    assert peer_uid(("127.0.0.1", address[1]), tables=("/nonexistent",)) is None
    for s in (accepted, client, server):
        s.close()


def test_the_peer_is_the_client_end_of_a_connection_to_the_server_named():
    here, elsewhere = socket.create_server(("127.0.0.1", 0)), socket.create_server(("127.0.0.1", 0))
    client = socket.create_connection(here.getsockname())
    accepted, address = here.accept()
    assert peer_uid(address, server=here.getsockname()) == os.geteuid()
    assert peer_uid(address, server=("::ffff:127.0.0.1", here.getsockname()[1])) == os.geteuid()
    assert peer_uid(address, server=elsewhere.getsockname()) is None  # not connected there
    for s in (accepted, client, here, elsewhere):
        s.close()


@pytest.mark.browser
def test_the_pages_hold_button_and_space_bar_go_over_the_page_channel(cell, page):
    """Chromium (this user's browser) on the real page: its HOLD and its press both arrive
    on the service's page channel, named by the kernel as this user, none on the UDP port."""
    server, channel, foot = cell
    page.goto(server.url)
    page.locator("#hold").click()
    deadline = time.monotonic() + 30.0
    got: list = []
    while len(got) < 3 and time.monotonic() < deadline:
        got += _page_messages(channel)
    assert got == [("hold", os.geteuid())] * 3
    page.keyboard.press("Space")
    got = []
    while len(got) < 3 and time.monotonic() < deadline:
        got += _page_messages(channel)
    assert got == [("press", os.geteuid())] * 3
    assert _udp_messages(foot) == []


def test_every_copy_of_a_press_goes_out_in_a_thread_whose_loop_never_runs(playwright):
    """Playwright's sync API (the ``playwright`` fixture: the browser tests' own) marks an
    event loop running in this thread that nothing here returns to: repeats scheduled on it
    were never sent, so a press made only one of its three copies (no test of the service
    after the browser tests saw the other two)."""
    from teleweld.gui._hub import FootswitchSender

    foot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    foot.bind(("127.0.0.1", 0))
    foot.settimeout(2.0)
    sender = FootswitchSender("127.0.0.1", foot.getsockname()[1])
    try:
        seq = sender.press("gui", "hold")
        copies = [decode_footswitch(foot.recv(4096)) for _ in range(3)]
    finally:
        sender.close()
        foot.close()
    assert [(c.seq, c.action) for c in copies] == [(seq, "hold")] * 3
