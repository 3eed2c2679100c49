"""Faults a real robot stack has, injected on purpose: an action that fails or times out, a sensor that
reports a stale or corrupted state, a planner that raises or hangs. `run_episode` (spem.py) must stop
or recover by rule and never dispatch an inapplicable action; these wrappers let tests and
`benchmarks/spem_faults.py` measure that.

What the monitor relies on (and a robot stack should provide): an executor raises `ActionFailed` or
`ActionTimeout` instead of returning silently; an observation carries the clock time it was sensed
(`observe_stamped`). A corrupted reading is caught by reading twice (independent sensor noise makes
two equal corrupted readings vanishingly rare).
"""

from __future__ import annotations

import random
import threading
from collections.abc import Iterator

from ..pddl import GroundAction, Task
from .producer import make_stream
from .simulated import SimulatedWorld


class ExecutionFault(Exception):
    """The executor could not confirm that a dispatched action happened as planned."""


class ActionFailed(ExecutionFault):
    """The action was refused or aborted; the world is as before."""


class ActionTimeout(ExecutionFault):
    """No confirmation in time: the action may or may not have happened."""


class FaultyExecutor:
    """Wraps a simulated world; every dispatch or observation draws its own fault at the given rates."""

    def __init__(self, world: SimulatedWorld, rng: random.Random, action_fail: float = 0.0,
                 action_timeout: float = 0.0, stale: float = 0.0, corrupt: float = 0.0,
                 timeout_seconds: float = 5.0) -> None:
        self.world, self.rng = world, rng
        self.action_fail, self.action_timeout, self.stale, self.corrupt = action_fail, action_timeout, stale, corrupt
        self.timeout_seconds = timeout_seconds
        self.injected = {"action-failed": 0, "action-timeout": 0, "stale": 0, "corrupt": 0}
        self._previous = (world.observe(), world.now)  # what a stale sensor reports

    # the Executor protocol, delegated
    @property
    def now(self) -> float:
        return self.world.now

    @property
    def inapplicable_dispatched(self) -> int:
        return self.world.inapplicable_dispatched

    @property
    def disturbances(self) -> int:
        return self.world.disturbances

    @property
    def goal_changes(self) -> int:
        return self.world.goal_changes

    def goal(self) -> frozenset[tuple[str, ...]]:
        return self.world.goal()

    def wait(self, seconds: float) -> None:
        self.world.wait(seconds)

    def observe(self) -> int:
        return self.observe_stamped()[0]

    def observe_stamped(self) -> tuple[int, float]:
        truth = (self.world.observe(), self.world.now)
        r = self.rng.random()
        if r < self.stale:
            self.injected["stale"] += 1
            return self._previous
        if r < self.stale + self.corrupt:
            self.injected["corrupt"] += 1
            return _flip_bits(truth[0], len(self.world.task.atoms), self.rng), truth[1]
        return truth

    def dispatch(self, action: GroundAction) -> None:
        self._previous = (self.world.observe(), self.world.now)
        r = self.rng.random()
        if r < self.action_fail:
            self.injected["action-failed"] += 1
            self.world.wait(self.world.durations(action) / 2)
            raise ActionFailed(f"{action} failed")
        if r < self.action_fail + self.action_timeout:
            self.injected["action-timeout"] += 1
            if self.rng.random() < 0.5:  # it did happen, unconfirmed
                self.world.dispatch(action)
            self.world.wait(self.timeout_seconds)
            raise ActionTimeout(f"{action}: no confirmation within {self.timeout_seconds} s")
        self.world.dispatch(action)


def _flip_bits(state: int, n_atoms: int, rng: random.Random) -> int:
    for _ in range(rng.randint(1, 3)):
        state ^= 1 << rng.randrange(max(1, n_atoms))
    return state


class PlannerFault(RuntimeError):
    pass


class FaultyPlanner:
    """Wraps a planner (a model planner or a symbolic planner's name): each plan stream may raise after
    a random number of actions, or hang until it is cancelled."""

    def __init__(self, planner, rng: random.Random, raise_rate: float = 0.0, hang_rate: float = 0.0) -> None:
        self.planner, self.rng = planner, rng
        self.raise_rate, self.hang_rate = raise_rate, hang_rate
        self.injected = {"planner-raised": 0, "planner-hung": 0}

    def plan(self, task: Task, state: int) -> _FaultyStream:
        r = self.rng.random()
        fault = "raise" if r < self.raise_rate else "hang" if r < self.raise_rate + self.hang_rate else None
        if fault is not None:
            self.injected["planner-raised" if fault == "raise" else "planner-hung"] += 1
        return _FaultyStream(make_stream(self.planner, task, state), fault, self.rng.randrange(3))


class _FaultyStream:
    def __init__(self, inner, fault: str | None, after: int) -> None:
        self.inner, self.fault, self.after = inner, fault, after
        self._cancelled = threading.Event()

    def cancel(self) -> None:
        self._cancelled.set()
        self.inner.cancel()

    def __iter__(self) -> Iterator[GroundAction]:
        for i, a in enumerate(self.inner):
            if self.fault is not None and i == self.after:
                if self.fault == "raise":
                    raise PlannerFault("injected planner failure")
                self._cancelled.wait()  # hangs until the monitor gives up on it
                return
            yield a
        if self.fault == "raise":
            raise PlannerFault("injected planner failure")
        if self.fault == "hang":
            self._cancelled.wait()
