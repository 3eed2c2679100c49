"""A plan's actions as an async stream: each action is a step on the planning threads (`scheduler.py`), so a
slow or vanished client holds only its own stream. A client that goes away, or a request over its time,
cancels its plan at once: the await is dropped and the stream's cancel token stops the step in progress,
a fallback or value search included (the server counts how long that took: /healthz `cancel_ms_*`)."""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator

from ..model.base import PlanStream
from .deps import ServerState


async def actions(stream: PlanStream, seconds: float, state: ServerState) -> AsyncIterator:
    """The plan's actions as they are decoded; cancels the plan when the client goes or time is up."""
    counters = state.counters
    counters["active_streams"] += 1
    counters["streams"] += 1
    stream.on_stopped = state.stream_stopped
    deadline = time.perf_counter() + seconds
    finished = False
    try:
        while True:
            # priority: the actions this stream has sent, so that every waiting first action goes first
            batch = await state.scheduler.run(len(stream.plan), take, stream)
            for action in batch:
                yield action
            if not batch:
                finished = True
                return
            if time.perf_counter() > deadline:
                stream.cancel()
                stream.summary.stop_reason, stream.summary.error = "time-limit", f"over {seconds} s"
                finished = True
                return
    finally:
        counters["active_streams"] -= 1
        if not finished:  # the client went away (or the server is stopping)
            stream.cancel()
            counters["cancelled"] += 1


def take(stream: PlanStream, slice_s: float = 0.005) -> list:
    """The stream's next action alone if it has sent none (the first action goes out at once), else the
    actions it decides within `slice_s` (fewer hops between the planning thread and the event loop);
    [] at its end."""
    out: list = []
    t0 = time.perf_counter()
    while not out or (len(stream.plan) > len(out) and time.perf_counter() - t0 < slice_s):
        action = next(stream, None)
        if action is None:
            break
        out.append(action)
    return out


async def numbered(it: AsyncIterator) -> AsyncIterator[tuple[int, object]]:
    """(0, x0), (1, x1), ... of an async iterator."""
    i = 0
    async for x in it:
        yield i, x
        i += 1


def sse(event: str, data: dict) -> str:
    """One server-sent event."""
    return f"event: {event}\ndata: {json.dumps(data)}\n\n"
