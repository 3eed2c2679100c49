"""Planners as action producers feeding a FIFO buffer from a background thread."""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

from ..pddl import GroundAction, Task
from ..planners import PLANNERS

DONE = object()  # end-of-plan marker in the buffer


@dataclass
class Produced:
    action: GroundAction
    at: float  # real (perf_counter) time the action became available


class SymbolicStream:
    """A symbolic planner delivers its plan only when the search is over: all actions at once."""

    def __init__(self, name: str, task: Task, state: int, time_limit: float | None = 60.0, cold: bool = False) -> None:
        self.name, self.task, self.state, self.time_limit = name, task, state, time_limit
        self.cold = cold
        self._cancelled = False

    def cancel(self) -> None:
        self._cancelled = True

    def __iter__(self) -> Iterator[GroundAction]:
        if self.cold:  # plan from scratch, as a separate planner process (Probe, Fast Downward) would
            self.task.successor_cache_clear()
        result = PLANNERS[self.name](self.task, state=self.state, time_limit=self.time_limit)
        for a in result.plan or []:
            if self._cancelled:
                return
            yield a


def make_stream(planner, task: Task, state: int, cold: bool = False):
    """`planner` is a NeuralPlanner (streams) or the name of a symbolic planner (whole plans); `cold`
    clears the symbolic planners' shared successor cache first."""
    if isinstance(planner, str):
        return SymbolicStream(planner, task, state, cold=cold)
    return planner.plan(task, state)


class Producer:
    """Runs a plan stream in a thread, pushing `Produced` items (then DONE) into `buffer`."""

    def __init__(self, stream, buffer: queue.Queue) -> None:
        self.stream, self.buffer = stream, buffer
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        try:
            for a in self.stream:
                self.buffer.put(Produced(a, time.perf_counter()))
        except BaseException as e:  # reported to the monitor, never lost in a thread
            self.error = e
        finally:
            self.buffer.put(DONE)

    def cancel(self) -> None:
        self.stream.cancel()
        self.thread.join(timeout=30)
