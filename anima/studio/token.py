"""The studio's token: required when it listens beyond loopback (as Jupyter's).

``anima studio --host 0.0.0.0`` makes a token (or takes ``ANIMA_STUDIO_TOKEN``) and
prints it in the URL, ``http://HOST:PORT/?token=...``. :class:`TokenGate` serves a
request or WebSocket only when it presents the token, in one of three ways:

- ``?token=...`` in the address: the answer then sets a cookie holding it
  (``HttpOnly``, ``SameSite=Strict``), so the page's own requests and sockets carry it;
- that cookie, ``anima_studio_token_PORT`` (one per port: two studios on one machine
  keep their own);
- ``Authorization: Bearer ...`` (scripts).

Anything else is refused: 403, or a WebSocket closed with 1008.
"""

from __future__ import annotations

import hmac
import secrets
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs

from anima.studio.origin import headers_of, refuse

TOKEN_ENV = "ANIMA_STUDIO_TOKEN"
COOKIE_PREFIX = "anima_studio_token_"


def new_token() -> str:
    return secrets.token_urlsafe(24)


def cookie_name(scope) -> str:
    server = scope.get("server") or ("", 0)
    return f"{COOKIE_PREFIX}{server[1]}"


def presented(scope) -> tuple[str | None, bool]:
    """The token the request presents (None: none) and whether it came in the address."""
    query = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token")
    if query:
        return query[0], True
    headers = headers_of(scope)
    scheme, _, value = headers.get("authorization", "").partition(" ")
    if scheme.lower() == "bearer" and value:
        return value.strip(), False
    cookie = SimpleCookie()
    try:
        cookie.load(headers.get("cookie", ""))
    except CookieError:  # a malformed Cookie header: as if there were none
        return None, False
    morsel = cookie.get(cookie_name(scope))
    return (morsel.value if morsel else None), False


class TokenGate:
    """Serves only what presents ``token`` (None: everything)."""

    def __init__(self, app, token: str | None):
        self.app, self.token = app, token

    def accepts(self, given: str | None) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), self.token.encode())

    async def __call__(self, scope, receive, send):
        if self.token is None or scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        given, in_address = presented(scope)
        if not self.accepts(given):
            why = ("this studio needs its token: open the address it printed "
                   "(http://HOST:PORT/?token=...), or send Authorization: Bearer <token>")
            return await refuse(scope, receive, send, 403, why)
        if not (in_address and scope["type"] == "http"):
            return await self.app(scope, receive, send)
        cookie = (f"{cookie_name(scope)}={self.token}; Path=/; HttpOnly; SameSite=Strict"
                  ).encode("latin-1")

        async def with_cookie(message):
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []),
                                                  (b"set-cookie", cookie)]}
            await send(message)

        await self.app(scope, receive, with_cookie)
