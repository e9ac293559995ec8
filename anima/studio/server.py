"""The studio's ASGI app (Starlette): the JSON API, the WebSockets, the static page.

See docs/studio.md for the API. :func:`create_app` mounts the routes of each
resource (:mod:`anima.studio.routes`) over one :class:`~anima.studio.state.Studio`
state, and serves the built page; errors are JSON one-liners
(:mod:`anima.studio.routes.errors`). Every request and WebSocket passes, in order:
the frame headers and the Host and Origin rules (:mod:`anima.studio.origin`), the
token (:mod:`anima.studio.token`), then the bounds on sockets and bodies
(:mod:`anima.studio.limits`).
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
from pathlib import Path

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.responses import FileResponse, HTMLResponse, JSONResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from anima.studio.limits import BodyLimit, Limits, SocketLimit
from anima.studio.origin import FrameDenied, SameOrigin
from anima.studio.routes import play, poses, presets, reference, runs, specs
from anima.studio.routes.errors import EXCEPTION_HANDLERS
from anima.studio.state import Studio, studio_of
from anima.studio.token import TokenGate

STATIC = Path(__file__).parent / "static"
RESOURCES = (reference, presets, specs, poses, runs, play)
SHUTDOWN_WAIT_S = 30.0  # how long the studio, stopping, waits for its trainers to checkpoint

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


def guards(allowed_hosts, token: str | None, limits: Limits) -> list[Middleware]:
    """The middleware every request and WebSocket passes, outermost first."""
    sockets = {"/ws/play/": (limits.play_sessions, "play sessions"),
               "/ws/runs/": (limits.metrics_sockets, "metrics sockets")}
    return [Middleware(FrameDenied), Middleware(SameOrigin, allowed_hosts=allowed_hosts),
            Middleware(TokenGate, token=token), Middleware(SocketLimit, limits=sockets),
            Middleware(BodyLimit, limit=limits.body_bytes)]


def stop_trainers(studio: Studio) -> None:
    """Ask each running trainer to checkpoint and stop (once), and wait for them."""
    running = studio.runs.running()
    if running:
        print(f"anima studio: stopping {len(running)} training(s), each checkpoints after its "
              f"current iteration: {', '.join(running)}", file=sys.stderr, flush=True)
        studio.runs.shutdown(SHUTDOWN_WAIT_S)


def create_app(workspace: Path | str, allowed_hosts=None, token: str | None = None,
               limits: Limits | None = None) -> Starlette:
    """The studio app over ``workspace``. ``allowed_hosts``: the Host names served besides
    IP addresses (None: any); ``token``: the token every request must present (None:
    none); ``limits``: the bounds on bodies, sockets and trainers (default :class:`Limits`)."""
    limits = limits or Limits()
    studio = Studio.open(workspace, limits)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        await asyncio.to_thread(stop_trainers, studio)

    page = [Route("/", index), Route("/index.html", index), Route("/api", api_index)]
    app = Starlette(routes=[*page, *(r for m in RESOURCES for r in m.routes),
                            Mount("/", StaticPage(), name="static")],
                    middleware=guards(allowed_hosts, token, limits),
                    lifespan=lifespan, exception_handlers=EXCEPTION_HANDLERS)
    app.state.studio = studio
    return app
