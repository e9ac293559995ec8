"""The studio's errors: every one is answered as JSON ``{"error": "one line", ...}``.

400: a refused path or a malformed request; 403: a refused Host, Origin or token
(:mod:`anima.studio.origin`, :mod:`anima.studio.token`); 404: a missing thing; 409: a
conflict (a run already running or already there, a file where a folder must go); 413:
a body too large; 422: content that breaks a rule, with ``path`` (the field) and
``rule``; 429: as many trainers running as the studio allows.
"""

from __future__ import annotations

from starlette.exceptions import HTTPException
from starlette.responses import JSONResponse

from anima.studio.limits import BodyTooLarge
from anima.studio.workspace import Invalid, PathRefused


class ApiError(Exception):
    """An answer other than success: ``status``, the ``error`` line, any extra keys."""

    def __init__(self, status: int, error: str, **extra):
        super().__init__(error)
        self.status, self.error, self.extra = status, error, extra


def error_response(status: int, error: str, **extra) -> JSONResponse:
    return JSONResponse({"error": error, **extra}, status_code=status)


def invalid_fields(err: Invalid) -> dict:
    """The 422 body of content that breaks a rule (also a spec file's ``invalid`` entry)."""
    return {"error": str(err), "path": err.path, "rule": err.rule}


async def _on_api_error(request, exc: ApiError):
    return error_response(exc.status, exc.error, **exc.extra)


async def _on_invalid(request, exc: Invalid):
    return JSONResponse(invalid_fields(exc), status_code=422)


async def _on_refused(request, exc: PathRefused):
    return error_response(400, str(exc), rule=str(exc))


async def _on_http(request, exc: HTTPException):
    return error_response(exc.status_code, exc.detail or "error")


async def _on_too_large(request, exc: BodyTooLarge):
    return error_response(413, str(exc))


async def _on_os_error(request, exc: OSError):  # e.g. a file where a folder must go
    return error_response(409, f"could not write or read in the workspace: {exc.strerror or exc}")


EXCEPTION_HANDLERS = {
    ApiError: _on_api_error, Invalid: _on_invalid, PathRefused: _on_refused,
    HTTPException: _on_http, OSError: _on_os_error, BodyTooLarge: _on_too_large,
}
