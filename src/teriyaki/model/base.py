"""The planner protocol every model family implements, and the stream a plan comes in.

A planner is loaded once and then plans many problems: `plan(task, state)` returns a `PlanStream`, an
iterator that yields ground actions as they are decided (so a robot can start on the first one), exposes
`summary` (why it stopped, how many actions came from the model and from the symbolic fallback) and
stops at `cancel()`. `Planner.plan` is the public method: it checks the request and builds the family's
stream; a family writes its stream's `_run` and, if it loads from a checkpoint folder, `from_checkpoint`
(see `families.py`, which maps a checkpoint's family name to its class).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from ..pddl import DomainModel, GroundAction, Task, TeriyakiError
from ..pddl.lazy import LazyTask
from ..planners.base import PlannerCancelled, cancel_scope


@dataclass
class PlanSummary:
    """How one plan went; filled in while it streams, final when the stream ends."""

    reached_goal: bool = False
    valid: bool = True  # every emitted action applicable (always true when masked)
    model_actions: int = 0
    fallback_actions: int = 0
    stop_reason: str = ""  # goal | end-token | loop | max-steps | malformed | inapplicable | no-action | cancelled
    first_action_s: float | None = None
    total_s: float = 0.0
    error: str | None = None

    @property
    def steps(self) -> int:
        """Actions emitted, by the model and by the fallback."""
        return self.model_actions + self.fallback_actions

    def to_dict(self) -> dict:
        """The summary as the CLI's `--json` and the server print it."""
        return {"reached_goal": self.reached_goal, "valid": self.valid, "steps": self.steps,
                "model_actions": self.model_actions, "fallback_actions": self.fallback_actions,
                "stop_reason": self.stop_reason, "first_action_s": self.first_action_s, "total_s": self.total_s,
                "error": self.error}


class PlanStream:
    """Iterator over the actions of one plan, produced as they are decided; `cancel()` stops it.
    Each family's stream writes `_run` (a generator of actions that keeps `summary` up to date and calls
    `_emit` for every action) and may set a richer `summary_type`; the rest is shared."""

    summary_type: type[PlanSummary] = PlanSummary

    def __init__(self, planner, task: Task | LazyTask, state: int | None) -> None:
        self.planner, self.task = planner, task
        self.state = task.init if state is None else state
        self.summary = self.summary_type()
        self.plan: list[GroundAction] = []
        self.on_stopped: Callable[[float], None] | None = None  # called once after a cancel, with its latency
        self.cancel_latency_s: float | None = None  # from cancel() to this stream's work stopping
        self._token = threading.Event()  # read by the searches of this stream's steps (cancel_scope)
        self._cancel_at = 0.0
        self._busy = False
        self._stop_lock = threading.Lock()
        self._iter = self._run()

    @property
    def _cancelled(self) -> bool:
        return self._token.is_set()

    def cancel(self) -> None:
        """Stop now: the decoder between two actions, a search (fallback, value search) at its next check."""
        if self._token.is_set():
            return
        self._cancel_at = time.perf_counter()
        self._token.set()
        if not self._busy:  # no step running: nothing left to stop
            self._stopped()

    def _stopped(self) -> None:
        with self._stop_lock:
            if self.cancel_latency_s is not None:
                return
            self.cancel_latency_s = time.perf_counter() - self._cancel_at
            if not self.summary.reached_goal:
                self.summary.stop_reason = "cancelled"
        if self.on_stopped is not None:
            self.on_stopped(self.cancel_latency_s)

    def __iter__(self) -> Iterator[GroundAction]:
        return self

    def __next__(self) -> GroundAction:
        self._busy = True
        try:
            with cancel_scope(self._token):
                return next(self._iter)
        except PlannerCancelled:  # raised inside a step (a network's pass) once cancelled: the stream ends
            raise StopIteration from None
        finally:
            self._busy = False
            if self._token.is_set():
                self._stopped()

    def _run(self) -> Iterator[GroundAction]:
        raise NotImplementedError

    def _emit(self, a: GroundAction, t0: float) -> GroundAction:
        if self.summary.first_action_s is None:
            self.summary.first_action_s = time.perf_counter() - t0
        self.plan.append(a)
        self.state = self.task.apply(self.state, a)
        return a

    def _fallback_options(self) -> dict:
        """Extra keyword arguments for the fallback planner (the relational stream passes its policy to ff)."""
        return {}

    def _fallback(self, t0: float, time_limit: float | None) -> Iterator[GroundAction]:
        """Completes the plan from the current state with the symbolic fallback planner."""
        from ..planners import PLANNERS  # noqa: PLC0415 (model -> planners only for the fallback)

        task, state = self.task, self.state
        if isinstance(task, LazyTask):  # its actions were checked one by one; a search needs them all grounded
            task, state = task.grounded(), task.to_grounded(state)
        try:
            result = PLANNERS[self.planner.fallback](task, state=state, time_limit=time_limit,
                                                     **self._fallback_options())
        except PlannerCancelled:
            self.summary.stop_reason = "cancelled"
            return
        except TeriyakiError as e:  # its timeout: the plan stops short of the goal, and the summary says why
            self.summary.error = str(e)
            return
        for a in result.plan or []:
            if self._cancelled:
                return
            self.summary.fallback_actions += 1
            yield self._emit(a if task is self.task else self.task.find_action(a.name, a.args), t0)
        self.summary.reached_goal = self.task.is_goal(self.state)


class Planner:
    """Base of every planner family: the sequence models, the relational model, Hugging Face models, remote
    (OpenAI-compatible) models and the router between two models.

    Implementers set `stream_type` (their `PlanStream` subclass), `fallback` (a symbolic planner's name, or
    None) and `fallback_time_limit`; they may override `check` (refuse a task before any action) and, to be
    found through a checkpoint's config, `from_checkpoint` with `default_fallback` and the `options` it takes.
    """

    stream_type: ClassVar[type[PlanStream]]
    default_fallback: ClassVar[str] = "bfs"  # what "auto" means for this family
    options: ClassVar[frozenset[str]] = frozenset({"mask", "max_steps"})  # what `from_checkpoint` accepts
    fallback: str | None = None
    fallback_time_limit: float | None = 60.0

    def plan(self, task: Task, state: int | None = None) -> PlanStream:
        """Stream a plan for `task` from `state` (default: its initial state)."""
        if state is not None and (not isinstance(state, int) or state < 0):
            raise TeriyakiError(f"state {state!r}: expected a state of the task (a non-negative int)")
        self.check(task)
        return self.stream_type(self, task, state)

    def check(self, task: Task) -> None:
        """Raise TeriyakiError if this planner cannot plan `task` (e.g. a domain the model was not trained on)."""

    @classmethod
    def from_checkpoint(cls, path: Path, domain: DomainModel, fallback: str | None, **options) -> Planner:
        """The planner saved at `path`, ready for problems of `domain`; `options` are among `cls.options`."""
        raise TeriyakiError(f"{path}: the {cls.__name__} family cannot be loaded from a checkpoint")
