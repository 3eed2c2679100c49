"""A symbolic search running beside the caller, in a forked process on another core: what a learned planner races
so that it is never slower than the search it stands on.

Why a process: the policy's forward passes and a search both hold the interpreter (numpy releases it only in part),
so a thread would share one core; a fork shares the ground task already built (copy on write: nothing is parsed or
ground twice) and runs the very call `teriyaki solve --planner NAME` runs, so its plan comes as soon as that
command's would, less the parsing and grounding the parent has already done. Measured on untuned domains (issue 43):
the policy wandering for its share of the limit made `plan-task` 3-16x slower than `ff` alone; with the race it
cannot be slower than ff by more than the fork and the check of ff's plan.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection

from ..pddl import GroundAction, Task, TeriyakiError

Named = list[tuple[str, tuple[str, ...]]]


class BackgroundSearch:
    """`PLANNERS[name](task, state, time_limit)` in a forked child; `plan()` is its plan once it has one (mapped back
    onto the caller's task), None while it runs or where it found none; `on_answer(f)` calls `f` the moment it has
    a plan. `stop()` kills it (and is safe to repeat). A reader thread waits on the child's pipe."""

    def __init__(self, task: Task, name: str, time_limit: float | None, state: int | None = None) -> None:
        if "fork" not in multiprocessing.get_all_start_methods():
            raise TeriyakiError("racing a search needs fork (Linux, macOS)")
        self.task, self.name = task, name
        _preload(name)
        receive, send = multiprocessing.Pipe(duplex=False)
        ctx = multiprocessing.get_context("fork")
        self._process = ctx.Process(target=_child, args=(task, name, state, time_limit, send), daemon=True)
        self._process.start()
        send.close()
        self._result: tuple[Named | None, str | None] = (None, None)
        self._answered = threading.Event()
        self._callbacks: list[Callable[[], None]] = []
        self._lock = threading.Lock()
        threading.Thread(target=self._read, args=(receive,), daemon=True, name=f"race-{name}").start()

    def _read(self, receive: Connection) -> None:
        try:
            self._result = receive.recv()
        except (EOFError, OSError):  # it died (stopped, killed at a limit, out of memory)
            self._result = (None, f"the {self.name} search ended without an answer")
        finally:
            receive.close()
        with self._lock:
            self._answered.set()
            callbacks = list(self._callbacks) if self._result[0] is not None else []
        for f in callbacks:
            f()

    def wait(self, timeout: float | None = None) -> bool:
        """Whether the child has answered (a plan or none) within `timeout` seconds (None: until it does)."""
        return self._answered.wait(timeout)

    def done(self) -> bool:
        return self._answered.is_set()

    def plan(self) -> list[GroundAction] | None:
        if not self.done() or self._result[0] is None:
            return None
        return [self.task.find_action(n, a) for n, a in self._result[0]]

    @property
    def error(self) -> str | None:
        return self._result[1]

    def on_answer(self, callback: Callable[[], None]) -> None:
        """Call `callback` as soon as the child has a plan (at once if it has one already; never if it has none)."""
        with self._lock:
            if not self._answered.is_set():
                self._callbacks.append(callback)
                return
        if self._result[0] is not None:
            callback()

    def stop(self) -> None:
        if self._process.is_alive():
            try:
                os.kill(self._process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self._process.join(timeout=5)

    def __enter__(self) -> BackgroundSearch:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _preload(name: str) -> None:
    """Import what the search imports on its first call here, before the fork, so that the child does not (~10 ms
    of ff's 17 ms on a tiny task)."""
    if name == "ff":
        from . import lazy, postprocess  # noqa: F401, PLC0415


def _child(task: Task, name: str, state: int | None, time_limit: float | None, send: Connection) -> None:
    from . import PLANNERS  # noqa: PLC0415 (the registry imports this package's modules)
    from .base import NoPlan, PlannerTimeout  # noqa: PLC0415

    try:
        result = PLANNERS[name](task, state=state, time_limit=time_limit)
        plan = None if result.plan is None else [(a.name, tuple(a.args)) for a in result.plan]
        send.send((plan, None if plan is not None else "no plan (search space exhausted)"))
    except (PlannerTimeout, NoPlan, TeriyakiError) as e:
        send.send((None, str(e)))
    finally:
        send.close()
