"""A world that runs in real time, for watching SPEM work: actions take their (scaled) durations on the
wall clock, and a person can turn a joint or ask for a new goal at any moment (the web page does).

It implements the `Executor` protocol of `simulated.py`, so `spem.run_episode` drives it unchanged;
every change of state or goal is reported to `on_change`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from ..pddl import GroundAction, Task
from .simulated import Durations

SLICE_S = 0.02  # sleeping is cut into slices so that `stop()` and speed changes take effect at once


class Stopped(Exception):
    """Raised inside the monitor's thread when the session is closed."""


class LiveWorld:
    def __init__(self, task: Task, goal: frozenset[tuple[str, ...]], on_change: Callable[[str], None],
                 durations: Durations | None = None, speed: float = 1.0) -> None:
        self.task, self._goal, self.on_change = task, goal, on_change
        self.state = task.init
        self.durations = durations or Durations()
        self.speed = speed
        self.t0 = time.monotonic()
        self.inapplicable_dispatched = self.disturbances = self.goal_changes = 0
        self.executing: GroundAction | None = None
        self._lock = threading.Lock()
        self._stopped = threading.Event()

    # ------------------------------------------------------------ the Executor protocol
    @property
    def now(self) -> float:
        return time.monotonic() - self.t0

    def observe(self) -> int:
        with self._lock:
            return self.state

    def goal(self) -> frozenset[tuple[str, ...]]:
        with self._lock:
            return self._goal

    def dispatch(self, action: GroundAction) -> None:
        with self._lock:
            if self.task.is_applicable(self.state, action):
                self.state = self.task.apply(self.state, action)
            else:  # the monitor exists to make this impossible; counted, never hidden
                self.inapplicable_dispatched += 1
            self.executing = action
        self.on_change("dispatch")
        try:
            self._sleep(self.durations(action), scaled=True)
        finally:
            self.executing = None

    def wait(self, seconds: float) -> None:
        self._sleep(seconds, scaled=False)  # planner time is real time: never scaled

    # ------------------------------------------------------------ the person
    def set_facts(self, remove: list[tuple[str, ...]], add: list[tuple[str, ...]]) -> None:
        """A disturbance: some fluents made false, others true (e.g. a joint turned by hand)."""
        with self._lock:
            facts = [f for f in self.task.facts(self.state) if f not in set(remove)]
            self.state = self.task.state_from_facts(facts + list(add))
            self.disturbances += 1
        self.on_change("disturbance")

    def set_goal(self, goal: frozenset[tuple[str, ...]]) -> None:
        with self._lock:
            if goal == self._goal:
                return
            self._goal = goal
            self.goal_changes += 1
        self.on_change("goal")

    def stop(self) -> None:
        self._stopped.set()

    @property
    def stopped(self) -> bool:
        return self._stopped.is_set()

    def _sleep(self, seconds: float, scaled: bool) -> None:
        end = time.monotonic() + seconds / (self.speed if scaled else 1.0)
        while (left := end - time.monotonic()) > 0:
            if self._stopped.wait(min(SLICE_S, left)):
                raise Stopped
