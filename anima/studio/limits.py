"""What the studio lets in, by size and number: enforced while reading, once, here.

- :class:`BodyLimit`: a request body over ``Limits.body_bytes`` is answered 413 when
  its ``Content-Length`` says so, before any of it is read, and otherwise as soon as
  the bytes read pass the limit (the rest is never read).
- :class:`SocketLimit`: at most ``Limits.play_sessions`` play sockets and
  ``Limits.metrics_sockets`` metrics sockets open at once; one more is accepted only
  to be told why (an error frame with ``"status": 429``) and closed (code 1013).
- :func:`load_json`: JSON read with a bound on nesting and on the number of values,
  so that 3,000 nested lists are one :class:`Malformed` line, not a RecursionError.
- A WebSocket message over ``Limits.message_bytes`` is refused by the server's
  protocol layer before it is buffered (``ws_max_size``, see
  :func:`anima.studio.make_server`), the socket closed with code 1009.

The number of trainers at once (``Limits.trainers``, default the machine's cores) is
counted where they start (:meth:`anima.studio.runs.Runs.start`).

``anima studio --max-trainers N --max-play-sessions N --max-body-kb KIB
--max-message-kb KIB`` set the fields of :class:`Limits` (:func:`anima.studio.limits_of`),
each within its ``MOST_*`` bound here. The command line reads this module while it
builds its parser, so the module loads nothing of the server (the 413 is plain ASGI).
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any

KIB = 1024                # bytes (the command line gives sizes in KiB)
MAX_BODY = 1024 * KIB     # bytes of one request body
MAX_MESSAGE = 64 * KIB    # bytes of one WebSocket message
MAX_DEPTH = 32            # nested lists and objects in a body or a message (a spec needs ~5)
MAX_VALUES = 100_000      # values in one parsed body (YAML aliases can repeat one many times)
PLAY_SESSIONS = 8         # live simulations at once (each steps a physics model in real time)
METRICS_SOCKETS = 64      # metrics sockets at once (each polls a file four times a second)
TRY_AGAIN_LATER = 1013    # the WebSocket close code of a refusal for want of room
NOT_JSON = "not valid JSON"

# The most `anima studio --max-*` may set: past them one body, one message or the work
# at once would exhaust the machine's memory or time before doing anything useful.
MOST_TRAINERS = 1024
MOST_PLAY_SESSIONS = 1024
MOST_BODY_KB = 16 * 1024   # 16 MiB (a spec is a few KiB)
MOST_MESSAGE_KB = 1024     # 1 MiB (a play command is under 100 bytes)


def cores() -> int:
    return os.cpu_count() or 1


@dataclasses.dataclass(frozen=True)
class Limits:
    """The studio's bounds; the defaults suit one user on one machine."""

    body_bytes: int = MAX_BODY
    message_bytes: int = MAX_MESSAGE
    trainers: int = dataclasses.field(default_factory=cores)
    play_sessions: int = PLAY_SESSIONS
    metrics_sockets: int = METRICS_SOCKETS


class Malformed(ValueError):
    """A body or a message that cannot be read: the message is one line saying why."""


class BodyTooLarge(Exception):
    """Raised from a request's ``receive`` once its body passes the limit (HTTP 413)."""

    def __init__(self, limit: int):
        super().__init__(f"request body too large (at most {limit} bytes)")


def check_shape(value: Any, max_depth: int = MAX_DEPTH, max_values: int = MAX_VALUES) -> None:
    """Malformed when ``value`` nests lists and mappings more than ``max_depth`` deep or
    holds more than ``max_values`` values (a value reached twice counts twice)."""
    stack, seen = [(value, 0)], 0
    while stack:
        item, depth = stack.pop()
        seen += 1
        if seen > max_values:
            raise Malformed(f"too big: more than {max_values} values")
        if isinstance(item, (list, dict)):
            if depth >= max_depth:
                raise Malformed(f"nested more than {max_depth} levels deep")
            children = item.values() if isinstance(item, dict) else item
            stack.extend((child, depth + 1) for child in children)


def load_json(text: str | bytes, max_depth: int = MAX_DEPTH) -> Any:
    """The JSON value of ``text``; Malformed (one line) when it is not JSON or nests too deep."""
    try:
        value = json.loads(text)
    except RecursionError:  # the decoder's own bound, far past ours
        raise Malformed(f"nested more than {max_depth} levels deep") from None
    except (ValueError, UnicodeDecodeError):
        raise Malformed(NOT_JSON) from None
    check_shape(value, max_depth)
    return value


def _content_length(scope) -> int | None:
    for key, value in scope["headers"]:
        if key.lower() == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None


class BodyLimit:
    """Request bodies of at most ``limit`` bytes, counted as they arrive."""

    def __init__(self, app, limit: int = MAX_BODY):
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        declared = _content_length(scope)
        if declared is not None and declared > self.limit:
            return await self._refuse(send)
        read = 0

        async def counted():
            nonlocal read
            message = await receive()
            read += len(message.get("body", b""))
            if read > self.limit:
                raise BodyTooLarge(self.limit)
            return message

        await self.app(scope, counted, send)

    async def _refuse(self, send) -> None:
        """413 with the JSON error line, before any of the body is read."""
        body = json.dumps({"error": str(BodyTooLarge(self.limit))}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


class SocketLimit:
    """At most ``limits[prefix]`` WebSockets open at once on the paths under ``prefix``."""

    def __init__(self, app, limits: dict[str, tuple[int, str]]):
        """``limits``: path prefix -> (how many, what they are, e.g. "play sessions")."""
        self.app, self.limits = app, limits
        self.open = dict.fromkeys(limits, 0)

    def _prefix(self, path: str) -> str | None:
        return next((p for p in self.limits if path.startswith(p)), None)

    async def __call__(self, scope, receive, send):
        prefix = self._prefix(scope["path"]) if scope["type"] == "websocket" else None
        if prefix is None:
            return await self.app(scope, receive, send)
        most, what = self.limits[prefix]
        if self.open[prefix] >= most:
            return await self._refuse(receive, send, f"too many {what} open (at most {most}): "
                                                     "close one and try again")
        self.open[prefix] += 1
        try:
            await self.app(scope, receive, send)
        finally:
            self.open[prefix] -= 1

    @staticmethod
    async def _refuse(receive, send, why: str) -> None:
        """Accept only to say why (the page shows error frames), then close."""
        await receive()  # websocket.connect
        await send({"type": "websocket.accept"})
        await send({"type": "websocket.send",
                    "text": json.dumps({"type": "error", "error": why, "status": 429})})
        await send({"type": "websocket.close", "code": TRY_AGAIN_LATER, "reason": why[:120]})
