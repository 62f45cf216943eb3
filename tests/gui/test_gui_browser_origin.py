"""Another site's page, in a real browser, cannot reach the operator page's server.

A page served from another origin (another port on loopback: a different origin for the
browser) tries what the issue's attacker did: open ``/ws`` (and switch to the pen, press),
POST ``/api/footswitch`` as ``text/plain`` (a "simple" request, no pre-flight), and submit a
form to it. The fake service, a protocol peer, records every footswitch datagram it
receives: none may arrive. Then the real page, in the same browser, still works.
"""

from __future__ import annotations

import http.server
import threading
import time

import pytest
from playwright.sync_api import Page, expect

from teleweld.gui import GuiConfig, GuiServer

pytestmark = pytest.mark.browser

WAIT_MS = 20_000  # a hang guard only

ATTACK = """<!doctype html><html><body><form id="f" method="POST" enctype="text/plain"
action="GUI/api/footswitch"><input name="x" value="y"></form><script>
window.results = {ws: "pending", wsToken: "pending", fetch: "pending", form: "sent"};
const host = "GUI".replace("http://", "");
function attempt(url, key) {
  try {
    const ws = new WebSocket(url);
    ws.onopen = () => {
      results[key] = "open";
      ws.send(JSON.stringify({type: "source", source: "pen"}));
      ws.send(JSON.stringify({type: "footswitch"}));
    };
    ws.onclose = (e) => { if (results[key] !== "open") results[key] = "closed " + e.code; };
  } catch (e) { results[key] = "threw " + e; }
}
attempt("ws://" + host + "/ws", "ws");
attempt("ws://" + host + "/ws?token=guessed", "wsToken");
fetch("GUI/api/footswitch", {method: "POST", mode: "no-cors",
  headers: {"Content-Type": "text/plain"}, body: '{"type": "footswitch"}'})
  .then((r) => { results.fetch = "answered (opaque)"; })
  .catch((e) => { results.fetch = "failed " + e; });
fetch("GUI/api/footswitch", {method: "POST", headers: {"Content-Type": "application/json",
  "X-Teleweld-Token": "guessed"}, body: "{}"})
  .then((r) => { results.preflighted = "status " + r.status; })
  .catch((e) => { results.preflighted = "blocked"; });
</script></body></html>"""


@pytest.fixture
def gui(fake_service):
    config = GuiConfig(
        http_port=0,
        telemetry_port=0,
        footswitch_port=fake_service.footswitch_port,
        pose_port=fake_service.pose_port,
        switch_gap_s=0.0,
    )
    with GuiServer(config) as server:
        fake_service.start(server.app.state.telemetry_address)
        yield server, fake_service


@pytest.fixture
def attacker_site(gui):
    """An HTTP server on another port: another origin, serving the attack page."""
    server, _ = gui
    body = ATTACK.replace("GUI", server.url.rstrip("/")).encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


def _wait(predicate, what):
    deadline = time.monotonic() + WAIT_MS / 1000
    while not (value := predicate()):
        assert time.monotonic() < deadline, f"never saw {what}"
        time.sleep(0.05)
    return value


def test_another_origin_cannot_press_or_draw_but_the_real_page_can(gui, attacker_site, page: Page):
    server, fake = gui
    page.goto(attacker_site)
    results = _wait(
        lambda: (
            r
            if (r := page.evaluate("window.results"))
            and "pending" not in r.values()
            and "preflighted" in r
            else None
        ),
        "the attack page finish",
    )
    page.evaluate("document.getElementById('f').submit()")  # the form CSRF
    page.wait_for_load_state()
    assert results["ws"].startswith("closed") and results["wsToken"].startswith("closed")
    assert results["preflighted"] == "blocked"  # the browser's pre-flight got no CORS grant
    time.sleep(0.5)  # let any datagram that did get sent arrive at the fake service
    refused = dict(server.app.state.refused)
    assert refused.get("origin", 0) >= 3, refused  # both websockets and the text/plain POSTs
    assert server.app.state.footswitch.presses == 0
    assert server.app.state.poses.source == "welder-sim"
    with fake.lock:
        assert fake.footswitches == [] and fake.poses == []

    # the operator's own page, same browser: connects, and its footswitch reaches the service
    page.goto(server.url)
    expect(page.locator("#conn")).to_have_text("connected", timeout=WAIT_MS)
    expect(page.locator("#state")).to_have_text("tracking", timeout=WAIT_MS)
    page.locator("#footswitch").click()
    expect(page.locator("#state")).to_have_text("extrapolating", timeout=WAIT_MS)
    with fake.lock:
        assert {m["source"] for m in fake.footswitches} == {"gui"}
