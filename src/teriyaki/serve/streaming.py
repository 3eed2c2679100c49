"""A plan's actions as an async stream: decoding runs in worker threads, one action at a time, so a slow or
vanished client holds only its own stream; a client that goes away cancels its plan at the next action."""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator

import anyio

from ..model.base import PlanStream


async def actions(stream: PlanStream, seconds: float, counters: dict[str, int]) -> AsyncIterator:
    """The plan's actions as they are decoded; cancels the plan when the client goes or time is up."""
    counters["active_streams"] += 1
    counters["streams"] += 1
    deadline = time.perf_counter() + seconds
    finished = False
    try:
        while True:
            action = await anyio.to_thread.run_sync(next, stream, None)
            if action is None:
                finished = True
                return
            yield action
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


async def numbered(it: AsyncIterator) -> AsyncIterator[tuple[int, object]]:
    """(0, x0), (1, x1), ... of an async iterator."""
    i = 0
    async for x in it:
        yield i, x
        i += 1


def sse(event: str, data: dict) -> str:
    """One server-sent event."""
    return f"event: {event}\ndata: {json.dumps(data)}\n\n"
