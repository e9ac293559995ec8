"""The studio's ASGI app (Starlette): the JSON API, the WebSockets, the static page.

See docs/studio.md for the API. :func:`create_app` mounts the routes of each
resource (:mod:`anima.studio.routes`) over one :class:`~anima.studio.state.Studio`
state, and serves the built page; errors are JSON one-liners
(:mod:`anima.studio.routes.errors`).
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.responses import FileResponse, HTMLResponse, JSONResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from anima.studio.origin import SameOrigin
from anima.studio.routes import play, poses, presets, reference, runs, specs
from anima.studio.routes.errors import EXCEPTION_HANDLERS
from anima.studio.state import Studio, studio_of

STATIC = Path(__file__).parent / "static"
RESOURCES = (reference, presets, specs, poses, runs, play)

# Served at / when the page is not built (anima/studio/static/ is the Vite build of
# anima/studio/web/: `make web`).
FALLBACK_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Anima studio</title>
<style>body { font-family: system-ui, sans-serif; max-width: 46rem; margin: 2rem auto;
padding: 0 1rem; color: #222; } code { background: #f3f3f3; padding: 0 .2rem; }</style>
</head><body><h1>Anima studio</h1>
<p id="status">The studio page is not built. Build it with <code>make web</code> (or
<code>npm --prefix anima/studio/web ci &amp;&amp; npm --prefix anima/studio/web run build</code>)
and reload. The server and its API work without it: <a href="/api">GET /api</a> lists the
routes, <code>docs/studio.md</code> documents them.</p>
</body></html>
"""


class StaticPage:
    """The built page's files (StaticFiles over STATIC); 404 while it is not built."""

    def __init__(self):
        self.files: StaticFiles | None = None

    async def __call__(self, scope, receive, send):
        if not STATIC.is_dir():
            raise HTTPException(404, "not found (the studio page is not built: make web)")
        if self.files is None or Path(self.files.directory) != STATIC:
            self.files = StaticFiles(directory=STATIC, html=True)
        await self.files(scope, receive, send)


async def index(request):
    if (STATIC / "index.html").is_file():
        return FileResponse(STATIC / "index.html")
    return HTMLResponse(FALLBACK_PAGE)  # the page is not built (make web)


def route_line(route) -> str:
    """``GET /api/x`` (its methods) or ``WS /ws/x``, as ``GET /api`` lists a route."""
    methods = getattr(route, "methods", None)
    return f"{' '.join(sorted(methods - {'HEAD'})) if methods else 'WS'} {route.path}"


async def api_index(request):
    routes = [route_line(r) for r in request.app.routes if r.path.startswith(("/api", "/ws"))]
    return JSONResponse({"workspace": str(studio_of(request).workspace.root), "docs": "docs/studio.md",
                         "routes": routes})


def create_app(workspace: Path | str, allowed_hosts=None) -> Starlette:
    """The studio app over ``workspace``; ``allowed_hosts`` (e.g. 127.0.0.1, localhost):
    the Host names accepted (None: any)."""
    studio = Studio.open(workspace)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        await asyncio.to_thread(studio.runs.shutdown)  # each trainer checkpoints

    page = [Route("/", index), Route("/index.html", index), Route("/api", api_index)]
    app = Starlette(routes=[*page, *(r for m in RESOURCES for r in m.routes),
                            Mount("/", StaticPage(), name="static")],
                    lifespan=lifespan, exception_handlers=EXCEPTION_HANDLERS)
    app.add_middleware(SameOrigin, allowed_hosts=allowed_hosts)
    app.state.studio = studio
    return app
