"""A plan's actions as an async stream: each action is a step on the planning threads (`scheduler.py`), so a
slow or vanished client holds only its own stream. A client that goes away, or a request over its time,
cancels its plan at once: the await is dropped and the stream's cancel token stops the step in progress,
a fallback or value search included (the server counts how long that took: /healthz `cancel_ms_*`)."""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections.abc import AsyncIterator, Callable

from ..model.base import PlanStream
from .deps import ServerState

_SLICE_END, _STREAM_END = object(), object()


async def actions(stream: PlanStream, seconds: float, state: ServerState) -> AsyncIterator:
    """The plan's actions as they are decoded; cancels the plan when the client goes or time is up."""
    counters = state.counters
    counters["active_streams"] += 1
    counters["streams"] += 1
    stream.on_stopped = state.stream_stopped
    deadline = time.perf_counter() + seconds
    finished = False
    inbox = _Inbox(asyncio.get_running_loop())
    step = None
    try:
        while True:
            # priority: the actions this stream has sent, so that every waiting first action goes first
            step = asyncio.ensure_future(state.scheduler.run(len(stream.plan), run_slice, stream, inbox.deliver))
            while (item := await inbox.get()) is not _SLICE_END:
                if item is _STREAM_END:
                    finished = True
                    return
                if isinstance(item, BaseException):
                    raise item
                yield item
            if time.perf_counter() > deadline:
                stream.cancel()
                stream.summary.stop_reason, stream.summary.error = "time-limit", f"over {seconds} s"
                finished = True
                return
    finally:
        counters["active_streams"] -= 1
        if step is not None and not step.done():
            step.cancel()  # a step still queued is skipped; one running stops at the cancel below
        if not finished:  # the client went away (or the server is stopping)
            stream.cancel()
            counters["cancelled"] += 1


class _Inbox:
    """Items from a planning thread to the event loop, each as soon as it is decided, with one wake-up of the
    loop per burst (actions decided faster than the loop runs share one) instead of one per action."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop, self._lock, self._wake = loop, threading.Lock(), asyncio.Event()
        self._pending: list[object] = []
        self._ready: list[object] = []

    def deliver(self, item: object) -> None:  # on the planning thread
        with self._lock:
            self._pending.append(item)
            first = len(self._pending) == 1
        if first:
            self._loop.call_soon_threadsafe(self._wake.set)

    async def get(self) -> object:  # on the event loop
        while not self._ready:
            await self._wake.wait()
            with self._lock:
                self._ready, self._pending = self._pending, []
                self._wake.clear()
        return self._ready.pop(0)


def run_slice(stream: PlanStream, deliver: Callable[[object], None], slice_s: float = 0.005) -> None:
    """One step on a planning thread: the stream's next action alone if it has sent none (the first action
    goes out at once), else the actions it decides within `slice_s` (fewer hops through the queue); each is
    delivered as soon as it is decided, so a long search after some actions does not hold them back."""
    t0 = time.perf_counter()
    first = not stream.plan
    try:
        while True:
            action = next(stream, None)
            if action is None:
                deliver(_STREAM_END)
                return
            deliver(action)
            if first or time.perf_counter() - t0 >= slice_s:
                deliver(_SLICE_END)
                return
    except Exception as e:  # noqa: BLE001 (raised to the request, as the step's own error would be)
        deliver(e)


async def numbered(it: AsyncIterator) -> AsyncIterator[tuple[int, object]]:
    """(0, x0), (1, x1), ... of an async iterator."""
    i = 0
    async for x in it:
        yield i, x
        i += 1


def sse(event: str, data: dict) -> str:
    """One server-sent event."""
    return f"event: {event}\ndata: {json.dumps(data)}\n\n"
