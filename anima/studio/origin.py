"""Who may call the studio and who may embed it: the Host, the Origin, the frame headers.

:class:`SameOrigin` refuses (403, or a WebSocket closed with 1008):

- a ``Host`` that is neither an IP address nor one of the names served (DNS
  rebinding: a page of another site whose name was pointed at this address);
- an ``Origin`` other than the studio's own site (a page elsewhere driving the studio
  from the user's browser), ``null`` included;
- a request that changes state (POST, PUT, PATCH, DELETE) with no ``Origin`` at all
  (the studio's page always sends one; a script sends ``Origin: http://HOST:PORT``).

:class:`FrameDenied` adds ``X-Frame-Options: DENY`` and
``Content-Security-Policy: frame-ancestors 'none'`` to every answer (no page of another
site can show the studio in a frame and steer the user's clicks), with
``Referrer-Policy: no-referrer`` (a token in the address never leaves in a Referer).
"""

from __future__ import annotations

import ipaddress
import os
from urllib.parse import urlsplit

from starlette.responses import JSONResponse

# more origins allowed, e.g. a front-end dev server: ANIMA_STUDIO_ORIGINS=http://localhost:5173
ORIGINS_ENV = "ANIMA_STUDIO_ORIGINS"
SAFE_METHODS = ("GET", "HEAD", "OPTIONS")
POLICY_VIOLATION = 1008  # the WebSocket close code of a refused connection
NO_ORIGIN = ("a request that changes state must carry an Origin header (the studio's page "
             "sends one; a script sends Origin: http://HOST:PORT)")
FRAME_HEADERS = [(b"x-frame-options", b"DENY"),
                 (b"content-security-policy", b"frame-ancestors 'none'"),
                 (b"x-content-type-options", b"nosniff"),
                 (b"referrer-policy", b"no-referrer")]


def headers_of(scope) -> dict[str, str]:
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}


def host_name(host: str) -> str:
    """The name part of a ``Host`` header (``[::1]:8765`` -> ``::1``, ``a.b:80`` -> ``a.b``)."""
    if host.startswith("["):
        return host[1:].partition("]")[0].lower()
    return host.rsplit(":", 1)[0].lower() if host.count(":") == 1 else host.lower()


def is_address(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


async def refuse(scope, receive, send, status: int, why: str) -> None:
    """Answer ``why``: a JSON ``{"error": ...}`` with ``status``, or, for a WebSocket,
    a close (code 1008) before it is accepted (the client sees HTTP 403)."""
    if scope["type"] == "websocket":
        await receive()  # websocket.connect
        await send({"type": "websocket.close", "code": POLICY_VIOLATION, "reason": why[:120]})
        return
    await JSONResponse({"error": why}, status_code=status)(scope, receive, send)


class SameOrigin:
    """The Host, Origin and Origin-less rules above; ``allowed_hosts``: the names served
    besides IP addresses (None: any Host)."""

    def __init__(self, app, allowed_hosts=None):
        self.app = app
        self.allowed = None if allowed_hosts is None else {host_name(h) for h in allowed_hosts}
        self.origins = {o.strip().lower().rstrip("/") for o in
                        os.environ.get(ORIGINS_ENV, "").split(",") if o.strip()}

    def host_refusal(self, host: str) -> str | None:
        name = host_name(host)
        if self.allowed is None or name in self.allowed or is_address(name):
            return None
        return (f"host {host!r} is not served here (served: addresses and "
                f"{', '.join(sorted(self.allowed))}; more with ANIMA_STUDIO_HOSTS)")

    def origin_refusal(self, host: str, origin: str | None, changes_state: bool) -> str | None:
        if origin is None:
            return NO_ORIGIN if changes_state else None
        if origin.lower().rstrip("/") in self.origins:
            return None
        if origin == "null":
            return "cross-origin request from an opaque origin refused"
        if urlsplit(origin).netloc.lower() != host.lower():
            return f"cross-origin request from {origin!r} refused"
        return None

    def refusal(self, scope) -> str | None:
        """Why the request or WebSocket ``scope`` is refused; None when it is served."""
        headers = headers_of(scope)
        host = headers.get("host", "")
        changes_state = scope["type"] == "http" and scope["method"] not in SAFE_METHODS
        return self.host_refusal(host) or self.origin_refusal(host, headers.get("origin"),
                                                              changes_state)

    async def __call__(self, scope, receive, send):
        why = self.refusal(scope) if scope["type"] in ("http", "websocket") else None
        if why is None:
            return await self.app(scope, receive, send)
        await refuse(scope, receive, send, 403, why)


class FrameDenied:
    """Adds FRAME_HEADERS to every HTTP answer (pages, files, API, errors)."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def with_headers(message):
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), *FRAME_HEADERS]}
            await send(message)

        await self.app(scope, receive, with_headers)
