"""The live page: `/` and `/ui/` (static HTML, CSS and JavaScript, no build step) and its WebSocket `/v1/live`,
one SPEM session per page (see `serve/live.py`)."""

from __future__ import annotations

import asyncio
from pathlib import Path

import anyio
from fastapi import APIRouter, Depends, FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import RedirectResponse
from fastapi.staticfiles import StaticFiles

from ...pddl import TeriyakiError
from ..deps import GUARDS, ServerState, websocket_key_ok
from ..live import LiveSession

STATIC = Path(__file__).parent.parent / "static"

router = APIRouter()


@router.get("/", dependencies=[Depends(g) for g in GUARDS])
async def root() -> RedirectResponse:
    """The live page."""
    return RedirectResponse("/ui/")


def mount_static(app: FastAPI) -> None:
    """The page's files under /ui (open without the API key: the page asks for it)."""
    app.mount("/ui", StaticFiles(directory=STATIC, html=True), name="ui")


@router.websocket("/v1/live")
async def live(ws: WebSocket) -> None:
    """One page, one session: events out as JSON messages, commands in (see `live.py`)."""
    if not websocket_key_ok(ws):
        await ws.close(code=1008, reason="missing or wrong API key (?key=KEY)")
        return
    await ws.accept()
    state: ServerState = ws.app.state.server
    loop = asyncio.get_running_loop()
    outbox: asyncio.Queue = asyncio.Queue()

    def send(event: dict) -> None:  # called from the monitor's threads
        loop.call_soon_threadsafe(outbox.put_nowait, event)

    session = await _start_session(ws, state, send)
    if session is None:
        return
    state.counters["live_sessions"] += 1

    async def pump() -> None:
        while True:
            await ws.send_json(await outbox.get())

    pumping = asyncio.create_task(pump())
    try:
        while True:
            message = await ws.receive_json()
            try:
                await anyio.to_thread.run_sync(session.command, message)
            except (TeriyakiError, KeyError, ValueError, TypeError) as e:
                send({"type": "error", "message": f"{message.get('cmd', '?')}: {e}"})
    except (WebSocketDisconnect, RuntimeError):
        pass  # the page closed (or the connection broke): end its session
    finally:
        pumping.cancel()
        await anyio.to_thread.run_sync(session.close)
        state.counters["live_sessions"] -= 1


async def _start_session(ws: WebSocket, state: ServerState, send) -> LiveSession | None:
    """The session the page's query asks for (domain, planner, mode, speed, seed, links), started; None (and
    the socket closed with the reason) for a bad query."""
    q = ws.query_params
    try:
        session = LiveSession(state.registry, send, domain=q.get("domain", "joint_bar_macro"),
                              planner=q.get("planner", "model"), mode=q.get("mode", "spem"),
                              speed=float(q.get("speed", 1.0)), seed=int(q["seed"]) if "seed" in q else None,
                              links=int(q.get("links", 4)), problem=q.get("problem"))
        await anyio.to_thread.run_sync(session.start)
    except (TeriyakiError, ValueError) as e:
        await ws.send_json({"type": "error", "message": str(e)})
        await ws.close(code=1008)
        return None
    return session
