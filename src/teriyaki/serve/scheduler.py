"""The planning threads of one server process, most urgent step first.

Every step of work a request needs (parsing and grounding its problem, then each action of its plan) is
queued with a priority: the number of actions its stream has already sent. So when 50 robots ask at once,
all 50 first actions are decided before any second action, instead of every stream's steps interleaving
(the first action is what a robot waits for; the rest of the plan streams while it acts).

One thread plans, because threads share the interpreter lock: on this 2-core machine 50 clients got 39
plans/s from one planning thread, 33 from two and 27 from four (the lock's hand-offs cost more than they
give). But a step can be long (a fallback search of seconds), so when every thread has been on its step for
`patience` seconds and steps are waiting, another thread starts (at most `threads`); extra threads end
when they find nothing to do. A request that goes away stops waiting at once (its step, if started, is
cancelled by its stream's cancel token, see `streaming.py`).
"""

from __future__ import annotations

import asyncio
import itertools
import queue
import threading
import time
from collections.abc import Callable
from typing import Any


class StepScheduler:
    """Planning threads taking (priority, arrival) order from one queue: one, and up to `threads` while
    steps wait behind long ones."""

    def __init__(self, threads: int = 4, patience: float = 0.05) -> None:
        if threads < 1:
            raise ValueError("a scheduler needs at least one thread")
        self.max_threads, self.patience = threads, patience
        self._queue: queue.PriorityQueue = queue.PriorityQueue()
        self._arrival = itertools.count()
        self._busy_since: dict[int, float | None] = {}  # thread number -> when its step started (None: idle)
        self._numbers = itertools.count()
        self._lock = threading.Lock()
        self._start_thread(permanent=True)
        if threads > 1:
            threading.Thread(target=self._watch, name="teriyaki-plan-watch", daemon=True).start()

    async def run(self, priority: int, fn: Callable[..., Any], *args: Any) -> Any:
        """`fn(*args)` on a planning thread once no more urgent step waits; lower `priority` goes first."""
        loop = asyncio.get_running_loop()
        done = loop.create_future()
        self._queue.put((priority, next(self._arrival), fn, args, loop, done))
        return await done  # cancelled (the client left): returns now; a queued step is then skipped

    def queued(self) -> int:
        """Steps waiting for a thread."""
        return self._queue.qsize()

    def threads(self) -> int:
        """Planning threads running now."""
        return len(self._busy_since)

    def _start_thread(self, permanent: bool) -> None:
        me = next(self._numbers)
        with self._lock:
            self._busy_since[me] = None
        threading.Thread(target=self._work, args=(me, permanent), name=f"teriyaki-plan-{me}", daemon=True).start()

    def _watch(self) -> None:
        while True:
            time.sleep(self.patience / 2)
            if self._queue.empty():
                continue
            now = time.perf_counter()
            with self._lock:
                stuck = all(s is not None and now - s > self.patience for s in self._busy_since.values())
                room = len(self._busy_since) < self.max_threads
            if stuck and room:
                self._start_thread(permanent=False)

    def _work(self, me: int, permanent: bool) -> None:
        while True:
            try:
                _, _, fn, args, loop, done = self._queue.get(timeout=None if permanent else 1.0)
            except queue.Empty:  # an extra thread with nothing to do
                with self._lock:
                    del self._busy_since[me]
                return
            if done.cancelled():
                continue
            self._busy_since[me] = time.perf_counter()
            try:
                result, error = fn(*args), None
            except BaseException as e:  # noqa: BLE001 (handed to the awaiting request)
                result, error = None, e
            self._busy_since[me] = None
            try:
                loop.call_soon_threadsafe(_settle, done, result, error)
            except RuntimeError:  # the event loop has closed (the server stopped)
                return


def _settle(done: asyncio.Future, result: Any, error: BaseException | None) -> None:
    if done.done():
        return
    if error is None:
        done.set_result(result)
    else:
        done.set_exception(error)
