"""``anima studio``: the web studio's server (docs/studio.md).

``anima studio [--host 127.0.0.1] [--port 8765] [--workspace DIR] [--max-trainers N]
[--max-play-sessions N] [--max-body-kb KIB] [--max-message-kb KIB]`` serves the
JSON API, the WebSockets and the page's built files from ``anima/studio/static/``
on 127.0.0.1 unless told otherwise, reading and writing only inside the
workspace (default ``./studio-workspace``, created with specs/, poses/, runs/), and
letting in as much as the ``--max-*`` options say (:mod:`anima.studio.limits`).

The command binds its socket itself before anything else, so a port out of range,
a port in use or an address not of this machine is one line and exit 2. Beyond
loopback it requires a token, printed in the URL (:mod:`anima.studio.token`); on any
address it serves only IP addresses and the names it knows as ``Host``
(:mod:`anima.studio.origin`). Ctrl-C stops it: each trainer it started gets one
SIGINT (it checkpoints), and the studio waits for them a while.
"""

from __future__ import annotations

import errno
import ipaddress
import os
import socket

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_WORKSPACE = "studio-workspace"
HOSTS_ENV = "ANIMA_STUDIO_HOSTS"  # more Host names served, e.g. studio.lan,gpu-box
TOKEN_CHARS = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_.~"
LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")


def create_app(workspace, allowed_hosts=None, token=None, limits=None):
    from anima.studio.server import create_app as make

    return make(workspace, allowed_hosts, token, limits)


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return host.lower() == "localhost"


def is_wildcard(host: str) -> bool:
    """Whether ``host`` means every address of the machine (0.0.0.0, ::)."""
    try:
        return ipaddress.ip_address(host.strip("[]")).is_unspecified
    except ValueError:
        return False


def served_hosts(host: str) -> tuple[str, ...]:
    """The Host names served (IP addresses always are): the loopback names, the address
    listened on, beyond loopback the machine's name, and ANIMA_STUDIO_HOSTS."""
    names = [*LOOPBACK, host]
    if not is_loopback(host):
        names.append(socket.gethostname())
    names += [h.strip() for h in os.environ.get(HOSTS_ENV, "").split(",") if h.strip()]
    return tuple(dict.fromkeys(n.lower() for n in names))


def check_port(port: int) -> None:
    from anima.errors import UsageError

    if not 0 <= port <= 65535:
        raise UsageError(f"studio: --port must be 0..65535 (0: any free port), got {port}")


def listen(host: str, port: int) -> socket.socket:
    """A socket listening on ``host``:``port``; UsageError, one line, when it cannot be."""
    from anima.errors import UsageError

    where = f"{host}:{port}"
    try:
        family, *_, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        both = family == socket.AF_INET6 and is_wildcard(host) and socket.has_dualstack_ipv6()
        return socket.create_server(address, family=family, dualstack_ipv6=both)
    except socket.gaierror:
        raise UsageError(f"studio: cannot listen on {host!r}: not a known address or "
                         "host name") from None
    except OSError as exc:
        why = {errno.EADDRINUSE: "the port is in use (another studio? choose one with --port)",
               errno.EADDRNOTAVAIL: "not an address of this machine",
               errno.EACCES: "permission denied (ports under 1024 need privileges)",
               }.get(exc.errno, exc.strerror or str(exc))
        raise UsageError(f"studio: cannot listen on {where}: {why}") from None


def token_for(host: str) -> str | None:
    """The token the studio requires: ANIMA_STUDIO_TOKEN when set, else a new one
    beyond loopback; None on loopback without ANIMA_STUDIO_TOKEN."""
    from anima.errors import UsageError
    from anima.studio.token import TOKEN_ENV, new_token

    given = os.environ.get(TOKEN_ENV)
    if given is not None:
        if len(given) < 16 or any(c not in TOKEN_CHARS for c in given):
            raise UsageError(f"studio: {TOKEN_ENV} must be at least 16 letters, digits or "
                             "'-_.~'")
        return given
    return None if is_loopback(host) else new_token()


def url(host: str, port: int, token: str | None) -> str:
    shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{port}/" + (f"?token={token}" if token else "")


def announcement(host: str, port: int, token: str | None, workspace) -> list[str]:
    """What the command prints once it listens: the URL first, then what it lets in."""
    reach = socket.gethostname() if is_wildcard(host) else host
    lines = [f"anima studio: {url(reach, port, token)}  (workspace {workspace})"]
    if is_wildcard(host):
        lines.append(f"  on this machine: {url('127.0.0.1', port, token)}")
    if not is_loopback(host):
        lines.append(f"listening on {host} (beyond this machine): every request needs the token "
                     "in the URL above (the page keeps it in a cookie; scripts send "
                     "Authorization: Bearer <token>); anyone who has it can use the studio, "
                     "its workspace and its trainers")
    return lines


def make_server(app, limits):
    """The uvicorn server of ``app``: WebSocket messages over ``limits.message_bytes``
    are refused by the protocol layer (close 1009) before they are buffered."""
    import uvicorn

    return uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on",
                                         ws_max_size=limits.message_bytes))


def limits_of(args):
    """The :class:`~anima.studio.limits.Limits` of the command's ``--max-*`` options
    (their bounds are checked as they are parsed, :mod:`anima.cli`)."""
    from anima.studio.limits import KIB, Limits, cores

    return Limits(body_bytes=args.max_body_kb * KIB, message_bytes=args.max_message_kb * KIB,
                  trainers=args.max_trainers or cores(), play_sessions=args.max_play_sessions)


def cli(args) -> int:
    from pathlib import Path

    from anima.errors import UsageError
    from anima.interrupts import let_sigint_through
    from anima.studio.workspace import Workspace

    check_port(args.port)
    try:
        ws = Workspace(Path(args.workspace))
    except OSError as exc:
        raise UsageError(f"studio: cannot use workspace {args.workspace!r}: {exc}") from None
    token = token_for(args.host)
    sock = listen(args.host, args.port)
    limits = limits_of(args)
    app = create_app(ws.root, served_hosts(args.host), token, limits)
    for line in announcement(args.host, sock.getsockname()[1], token, ws.root):
        print(line, flush=True)
    let_sigint_through()  # Ctrl-C's path (exit 130) even when started in the background
    try:
        make_server(app, limits).run(sockets=[sock])
    finally:
        left = app.state.studio.runs.shutdown(wait_s=0)  # a forced exit skipped the wait
        if left:
            print(f"anima studio: still checkpointing on their own: {', '.join(left)} "
                  "(their logs: runs/.logs/)", flush=True)
    return 0
