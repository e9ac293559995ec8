"""``anima studio``: the web studio's server (docs/studio.md).

``anima studio [--host 127.0.0.1] [--port 8765] [--workspace DIR]`` serves the
JSON API, the WebSockets and the page's built files from ``anima/studio/static/``
on 127.0.0.1 unless told otherwise, reading and writing only inside the
workspace (default ``./studio-workspace``, created with specs/, poses/, runs/).
"""

from __future__ import annotations

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_WORKSPACE = "studio-workspace"


LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")


def create_app(workspace, allowed_hosts=None):
    from anima.studio.server import create_app as make

    return make(workspace, allowed_hosts)


def cli(args) -> int:
    from pathlib import Path

    import uvicorn

    from anima.errors import UsageError
    from anima.studio.workspace import Workspace

    try:
        ws = Workspace(Path(args.workspace))
    except OSError as exc:
        raise UsageError(f"studio: cannot use workspace {args.workspace!r}: {exc}") from None
    host = args.host
    # on a loopback address only loopback Host names are served (no DNS rebinding)
    app = create_app(ws.root, LOOPBACK if host in LOOPBACK else None)
    shown = f"[{host}]" if ":" in host else host
    print(f"anima studio: http://{shown}:{args.port}/  (workspace {ws.root})", flush=True)
    if host not in LOOPBACK:
        print(f"warning: listening on {host}: anyone who can reach this address can use the "
              "studio and its workspace", flush=True)
    try:
        uvicorn.run(app, host=host, port=args.port, log_level="warning")
    except OSError as exc:
        raise UsageError(f"studio: cannot listen on {host}:{args.port}: {exc}") from None
    return 0
