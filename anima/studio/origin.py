"""Same-origin middleware: the studio answers only pages of its own site."""

from __future__ import annotations

import os
from urllib.parse import urlsplit

from starlette.responses import JSONResponse

# more origins allowed, e.g. a front-end dev server: ANIMA_STUDIO_ORIGINS=http://localhost:5173
ORIGINS_ENV = "ANIMA_STUDIO_ORIGINS"


def _headers(scope) -> dict[str, str]:
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}


class SameOrigin:
    """Refuse (403) a request or WebSocket whose ``Origin`` is another site than its ``Host``
    (a page elsewhere driving the studio from the user's browser), and, with
    ``allowed_hosts``, any ``Host`` not in it (DNS rebinding). Requests without an
    Origin (curl, scripts, the test client) pass."""

    def __init__(self, app, allowed_hosts=None):
        self.app = app
        self.allowed = None if allowed_hosts is None else {h.lower() for h in allowed_hosts}
        self.origins = {o.strip().lower().rstrip("/") for o in
                        os.environ.get(ORIGINS_ENV, "").split(",") if o.strip()}

    def refusal(self, host: str, origin: str | None) -> str | None:
        """Why a request from ``origin`` to ``host`` is refused; None when it is served."""
        hostname = host.rsplit(":", 1)[0] if not host.endswith("]") else host
        if self.allowed is not None and hostname.lower() not in self.allowed:
            return f"host {host!r} is not served here"
        if origin is None or origin.lower().rstrip("/") in self.origins:
            return None
        if origin == "null":
            return "cross-origin request from an opaque origin refused"
        if urlsplit(origin).netloc.lower() != host.lower():
            return f"cross-origin request from {origin!r} refused"
        return None

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = _headers(scope)
        why = self.refusal(headers.get("host", ""), headers.get("origin"))
        if why is None:
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": why})
            return
        await JSONResponse({"error": why}, status_code=403)(scope, receive, send)
