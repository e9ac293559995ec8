"""Request bodies: JSON, or YAML text for a spec; size, encoding and NUL bytes checked."""

from __future__ import annotations

import json
from pathlib import Path

from starlette.requests import Request

from anima import spec as spec_lib
from anima.studio.routes.errors import ApiError
from anima.studio.workspace import Workspace

MAX_BODY = 1024 * 1024  # bytes of one request body
YAML_TYPES = ("application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml", "text/plain")


class YamlText(str):
    """A body sent as YAML (or plain) text rather than JSON."""


async def read_body(request: Request):
    """The request body: a JSON value (None when empty), or :class:`YamlText`."""
    raw = await request.body()
    if len(raw) > MAX_BODY:
        raise ApiError(413, f"request body too large: {len(raw)} bytes (at most {MAX_BODY})")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ApiError(400, "request body must be UTF-8") from None
    if "\x00" in text:
        raise ApiError(400, "request body: NUL bytes are not allowed")
    if request.headers.get("content-type", "").split(";")[0].strip().lower() in YAML_TYPES:
        return YamlText(text)
    try:
        return json.loads(text) if text.strip() else None
    except ValueError:
        raise ApiError(400, "request body is not valid JSON (send YAML as Content-Type: "
                            "application/yaml)") from None


async def read_pose_body(request: Request):
    """A pose body: ``{DoF: deg}`` or ``{"pose": {DoF: deg}}`` (the inner mapping)."""
    body = await read_body(request)
    if isinstance(body, dict) and isinstance(body.get("pose"), dict):
        return body["pose"]
    return body


def spec_from_body(ws: Workspace, body, base_dir: Path) -> spec_lib.Spec:
    """The spec a body holds, relative files resolved from ``base_dir`` (or Invalid)."""
    if isinstance(body, YamlText):
        return ws.validate_text(body, base_dir)
    return ws.validate(body, base_dir)
