"""Live play of a run's policy: the model to draw, and ``/ws/play/{run}``, one
simulation per socket stepped at real time (:mod:`anima.studio.play`)."""

from __future__ import annotations

import asyncio
import contextlib
import time
from pathlib import Path

from starlette.responses import JSONResponse
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from anima import spec as spec_lib
from anima.studio import play as play_lib
from anima.studio.routes.errors import ApiError
from anima.studio.routes.reference import model_json
from anima.studio.state import Studio, studio_of
from anima.studio.workspace import Invalid, PathRefused

PAUSED_FRAME_S = 0.1     # the frame interval while paused
SIM_ERROR_PAUSE_S = 1.0  # after a step that raised, before the next try
MAX_LAG_S = 0.5          # further behind real time than this, the clock starts over


def playable_run(studio: Studio, name: str) -> tuple[Path, spec_lib.Spec]:
    """The run's directory and its spec, read through the workspace (so its plugins and
    files must lie inside it before anything loads them); 404 without a spec.yaml, 400
    for a link out of the workspace, 422 for a spec that breaks a rule."""
    d = studio.run_dir(name)
    if not (d / "spec.yaml").is_file():
        raise ApiError(404, f"runs/{name} is not a run directory (no spec.yaml)")
    studio.existing_run_dir(name)
    return d, studio.workspace.load_spec_file(d / "spec.yaml")


async def play_geoms(request):
    studio = studio_of(request)
    _, spec = await asyncio.to_thread(playable_run, studio, request.path_params["run"])

    def describe():
        from anima.physics.model import build

        model, layout = build(spec.character_desc, scene=spec.scene.type,
                              scene_options=spec.scene.options, pose_deg=spec.initial_pose,
                              locks=spec.locks, sim_dt=spec.physics.sim_dt)
        return model_json(model, layout, spec.character_desc.bodies)
    return JSONResponse(await asyncio.to_thread(describe))


class RealTimeClock:
    """Paces a loop at one tick per ``dt`` seconds of wall time."""

    def __init__(self, dt: float):
        self.dt = dt
        self.restart()

    def restart(self) -> None:
        self.start, self.ticks = time.perf_counter(), 0

    async def tick(self) -> None:
        """Wait until the next tick is due; far behind (a slow machine), start over
        rather than race to catch up."""
        self.ticks += 1
        ahead = self.start + self.ticks * self.dt - time.perf_counter()
        if ahead > 0:
            await asyncio.sleep(ahead)
        elif ahead < -MAX_LAG_S:
            self.restart()
        else:
            await asyncio.sleep(0)


class Sender:
    """Sends JSON on a socket from several tasks, one message at a time."""

    def __init__(self, socket: WebSocket):
        self.socket = socket
        self.lock = asyncio.Lock()

    async def __call__(self, obj: dict) -> None:
        async with self.lock:
            await self.socket.send_json(obj)


def opening_error(err: Exception) -> str:
    """One line saying why a run cannot be played (a user's mistake: its own message)."""
    from anima.errors import UsageError

    user_mistake = isinstance(err, (ApiError, Invalid, PathRefused, UsageError, FileNotFoundError))
    msg = str(err) if user_mistake else f"{type(err).__name__}: {err}"
    return msg.splitlines()[0] if msg else "error"


async def open_session(socket: WebSocket) -> play_lib.PlaySession | None:
    """A simulation of the socket's run; None (the reason sent, the socket closed) when
    the run cannot be played (:func:`playable_run`)."""
    try:
        d, _ = await asyncio.to_thread(playable_run, studio_of(socket), socket.path_params["run"])
        pol = await asyncio.to_thread(play_lib.policy_for, d)
        return await asyncio.to_thread(play_lib.PlaySession, pol)
    except Exception as err:  # a bad run: say why, then close
        await socket.send_json({"type": "error", "error": opening_error(err)})
        await socket.close(code=1008)
        return None


async def stream_frames(session: play_lib.PlaySession, send: Sender) -> None:
    """Step the simulation and send each frame, at real time (forever: cancel it)."""
    clock = RealTimeClock(session.dt)
    while True:
        try:
            frame = await asyncio.to_thread(session.advance)
        except Exception as err:  # the simulation broke: say so, keep the socket
            await send({"type": "error", "error": f"simulation: {type(err).__name__}: {err}"})
            await asyncio.sleep(SIM_ERROR_PAUSE_S)
            continue
        await send(frame)
        if session.paused:
            await asyncio.sleep(PAUSED_FRAME_S)
            clock.restart()
        else:
            await clock.tick()


async def relay_commands(socket: WebSocket, session: play_lib.PlaySession, send: Sender) -> None:
    """Until the client leaves: queue each valid command (ack) or answer why not (error)."""
    max_bytes = studio_of(socket).limits.message_bytes
    while True:
        msg = await socket.receive()
        if msg["type"] == "websocket.disconnect":
            return
        raw = msg.get("text") if msg.get("text") is not None else msg.get("bytes")
        try:
            command = play_lib.parse_message(raw if raw is not None else "", max_bytes)
            session.submit(command)
        except play_lib.BadMessage as err:
            await send({"type": "error", "error": str(err)})
            continue
        await send({"type": "ack", "of": command.type})


async def ws_play(socket: WebSocket):
    await socket.accept()
    session = await open_session(socket)
    if session is None:
        return
    send = Sender(socket)
    await send(await asyncio.to_thread(session.hello))
    stepper = asyncio.create_task(stream_frames(session, send))
    try:
        await relay_commands(socket, session, send)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        stepper.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await stepper
        await asyncio.to_thread(session.close)


routes = [
    Route("/api/play/{run}/geoms", play_geoms),
    WebSocketRoute("/ws/play/{run}", ws_play),
]
