"""Request bodies: JSON, or YAML text for a spec; encoding, NUL bytes and nesting
checked (the size is bounded while the body is read: :class:`anima.studio.limits.BodyLimit`)."""

from __future__ import annotations

from pathlib import Path

from starlette.requests import Request

from anima import spec as spec_lib
from anima.studio.limits import NOT_JSON, Malformed, check_shape, load_json
from anima.studio.routes.errors import ApiError
from anima.studio.workspace import Invalid, Workspace

YAML_TYPES = ("application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml", "text/plain")


class YamlText(str):
    """A body sent as YAML (or plain) text rather than JSON."""


async def read_body(request: Request):
    """The request body: a JSON value (None when empty), or :class:`YamlText`; 400 for
    one that cannot be read (not UTF-8, NUL bytes, not JSON, nested too deep)."""
    raw = await request.body()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ApiError(400, "request body must be UTF-8") from None
    if "\x00" in text:
        raise ApiError(400, "request body: NUL bytes are not allowed")
    if request.headers.get("content-type", "").split(";")[0].strip().lower() in YAML_TYPES:
        return YamlText(text)
    if not text.strip():
        return None
    try:
        return load_json(text)
    except Malformed as err:
        hint = " (send YAML as Content-Type: application/yaml)" if str(err) == NOT_JSON else ""
        raise ApiError(400, f"request body is {err}{hint}") from None


async def read_pose_body(request: Request):
    """A pose body: ``{DoF: deg}`` or ``{"pose": {DoF: deg}}`` (the inner mapping)."""
    body = await read_body(request)
    if isinstance(body, dict) and isinstance(body.get("pose"), dict):
        return body["pose"]
    return body


def spec_from_body(ws: Workspace, body, base_dir: Path) -> spec_lib.Spec:
    """The spec a body holds, relative files resolved from ``base_dir`` (or Invalid)."""
    if isinstance(body, YamlText):
        body = yaml_of(body)
    return ws.validate(body, base_dir)


def yaml_of(text: YamlText):
    """A YAML body's document, read as ``anima check`` reads a file (Invalid for a YAML
    mistake); 400 when it nests too deep or repeats an alias into too many values."""
    try:
        data = spec_lib.read_yaml(text)
        check_shape(data)
    except spec_lib.SpecError as err:
        raise Invalid(err.path, err.rule) from None
    except RecursionError:  # the YAML reader's own bound, far past ours
        raise ApiError(400, "request body is nested too deeply to read") from None
    except Malformed as err:
        raise ApiError(400, f"request body is {err}") from None
    return data
