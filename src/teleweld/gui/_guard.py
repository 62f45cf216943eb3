"""Same-origin only: the ASGI guard in front of the operator page's server.

A page from another site can make the operator's browser open a websocket or send a POST
to this server (browsers send both cross-origin; a ``text/plain`` POST needs no pre-flight),
and DNS rebinding can make another site's name resolve to this server. So every request is
checked before it reaches the app:

* **Host**: the ``Host`` header's name must be one the server answers to (loopback names,
  the configured ``--host``, extra names given); otherwise 403. This defeats DNS rebinding.
* **Origin**: on ``/ws``, every ``/api/`` request and every non-GET request, an ``Origin``
  header, when present (browsers always send one there), must be this server's own origin
  ``http://<Host>``; otherwise 403.
* **Page token**: the same requests need the token generated at start and embedded in the
  page the server serves (header ``X-Teleweld-Token``, or ``?token=`` on ``/ws``, where a
  browser cannot set headers): another origin cannot read the page, so it cannot know it.
* **Content type**: a POST must be ``application/json`` (415 otherwise), which no
  cross-site form or ``text/plain`` fetch can send without a pre-flight the server never
  grants.
* **Access token** (``--token``, needed for a non-loopback ``--host``): the page itself
  (``GET /``) needs ``?token=<access token>``; without it nobody on the network gets the
  page token.
* **Keyed GUI** (``require_origin``: the GUI seals what it forwards with the cell's key):
  ``/ws`` and every non-GET request must carry an ``Origin`` header (equal to this server's
  own origin). A browser always sends one there; a local non-browser client that sends none
  is refused even with the page token.

Every refusal is counted by reason (:attr:`PageGuard.refused`).
"""

from __future__ import annotations

import hmac
import logging
from collections import Counter
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from typing import Any
from urllib.parse import parse_qs

__all__ = ["TOKEN_HEADER", "PageGuard"]

log = logging.getLogger(__name__)

TOKEN_HEADER = "x-teleweld-token"
"""The request header that carries the page token on ``/api/`` requests."""

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]

_SAFE = ("GET", "HEAD")


def _same(a: str | None, b: str) -> bool:
    return a is not None and hmac.compare_digest(a.encode(), b.encode())


class PageGuard:
    """ASGI middleware enforcing the rules of the module docstring.

    Parameters
    ----------
    app : ASGI application
        The wrapped app.
    page_token : str
        The per-start token embedded in the page.
    allowed_hosts : iterable of str
        Host names (no port) the server answers to; ``"*"`` accepts any (only with an
        access token: a wildcard bind has no fixed name).
    access_token : str, optional
        Required as ``?token=`` on ``GET /``.
    refused : Counter, optional
        Where to count refusals (default: a new one).
    require_origin : bool
        Refuse ``/ws`` and non-GET requests without an ``Origin`` header (a keyed GUI).
    """

    def __init__(
        self,
        app: Callable[[Scope, Receive, Send], Awaitable[None]],
        *,
        page_token: str,
        allowed_hosts: Iterable[str],
        access_token: str | None = None,
        refused: Counter[str] | None = None,
        require_origin: bool = False,
    ) -> None:
        self.app = app
        self.page_token = page_token
        self.access_token = access_token
        self.require_origin = require_origin
        self.allowed_hosts = {h.strip("[]").lower() for h in allowed_hosts}
        self.refused: Counter[str] = refused if refused is not None else Counter()
        """Requests refused, by reason (``host``, ``origin``, ``token``, ``access``,
        ``content-type``)."""

    def _verdict(self, scope: Scope) -> tuple[str, int, str] | None:
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        name = host.rsplit(":", 1)[0] if not host.startswith("[") else host.split("]")[0][1:]
        if "*" not in self.allowed_hosts and name.strip("[]").lower() not in self.allowed_hosts:
            return "host", 403, f"host {host!r} is not this server's"
        path = scope.get("path", "")
        websocket = scope["type"] == "websocket"
        method = "GET" if websocket else scope.get("method", "GET")
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        token = (query.get("token") or [None])[0]
        if self.access_token is not None and path == "/" and not websocket:
            if not _same(token, self.access_token):
                return "access", 401, "this page needs ?token=<the GUI's access token>"
            return None
        if not (websocket or method not in _SAFE or path.startswith("/api/")):
            return None
        origin = headers.get("origin")
        scheme = {"ws": "http", "wss": "https"}.get(scope.get("scheme", "http"), scope["scheme"])
        if origin is not None and origin != f"{scheme}://{host}":
            return "origin", 403, f"cross-origin request from {origin!r} refused"
        if origin is None and self.require_origin and (websocket or method not in _SAFE):
            return "origin", 403, "a keyed GUI needs this page's Origin header on this request"
        supplied = headers.get(TOKEN_HEADER)
        if websocket and supplied is None:
            supplied = token  # a browser cannot set headers on a websocket
        if not _same(supplied, self.page_token):
            return "token", 403, "missing or wrong page token"
        if method == "POST":
            kind = headers.get("content-type", "").split(";")[0].strip().lower()
            if kind != "application/json":
                return (
                    "content-type",
                    415,
                    f"POST needs Content-Type application/json, got {kind!r}",
                )
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        verdict = self._verdict(scope)
        if verdict is None:
            await self.app(scope, receive, send)
            return
        reason, status, message = verdict
        self.refused[reason] += 1
        client = scope.get("client") or ("?", 0)
        log.warning(
            "refused %s %s from %s: %s", scope["type"], scope.get("path"), client[0], message
        )
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": reason})
            return
        body = message.encode()
        await send(
            {
                "type": "http.response.start",
                "status": status,
                "headers": [
                    (b"content-type", b"text/plain; charset=utf-8"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})
