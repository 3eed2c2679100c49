"""The Simultaneous Planning and Execution Monitor, and the two baselines it is compared with.

SPEM: a producer streams actions into a FIFO buffer while the robot executes. Before dispatching each
buffered action the monitor checks (a) whether the goal has changed and (b) whether the action is
applicable in the latest *observed* state (the shared simulator). If either fails it cancels the
producer, clears the buffer and replans from the observed state towards the current goal.

sense-plan-act: the whole plan is computed before the first action; on any mismatch, stop and replan.
naive: plan, execute only the first action, restart (the paper notes this can loop).

Timing: planning runs for real; execution advances the executor's simulated clock. An action produced
r seconds after a (re)plan started at clock time T is available at T + r, so waiting and idle times mix
real planner time with simulated execution time exactly as a robot would see them.
"""

from __future__ import annotations

import queue
import time
from dataclasses import dataclass, field

from ..pddl import Task
from .producer import DONE, Produced, Producer, make_stream
from .simulated import Executor

MODES = ("spem", "sense-plan-act", "naive")


@dataclass
class Episode:
    success: bool = False
    replans: int = 0  # restarts after the first plan
    waits: list[float] = field(default_factory=list)  # waiting time before each (re)start of execution
    idle: float = 0.0  # total time the executor had nothing to do (planning included)
    actions: int = 0
    inapplicable_dispatched: int = 0
    disturbances: int = 0
    goal_changes: int = 0
    duration: float = 0.0  # executor clock at the end
    failure: str | None = None  # loop | action-limit | no-plan


def run_episode(task: Task, executor: Executor, planner, mode: str = "spem", max_actions: int = 200,
                max_replans: int = 100, cold: bool = False) -> Episode:
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; choose one of {MODES}")
    ep = Episode()
    seen: set[tuple] = set()
    while True:
        goal = executor.goal()
        current = task.with_goal(goal)
        state = executor.observe()
        if current.is_goal(state):
            ep.success = True
            break
        if ep.actions >= max_actions or ep.replans >= max_replans:
            ep.failure = "action-limit"
            break
        if mode == "naive":  # a state seen again under the same goal means the restarts go round in circles
            if ep.disturbances != _disturbances(executor):  # the world moved: earlier states do not count
                seen.clear()
                ep.disturbances = _disturbances(executor)
            if (state, goal) in seen:
                ep.failure = "loop"
                break
            seen.add((state, goal))
        if ep.waits:
            ep.replans += 1
        finished = _execute_plan(current, executor, planner, mode, ep, goal, max_actions, cold)
        if finished == "no-plan":
            ep.failure = "no-plan"
            break
    ep.inapplicable_dispatched = getattr(executor, "inapplicable_dispatched", 0)
    ep.disturbances = _disturbances(executor)
    ep.goal_changes = getattr(executor, "goal_changes", 0)
    ep.duration = executor.now
    return ep


def _execute_plan(task: Task, executor: Executor, planner, mode: str, ep: Episode, goal, max_actions: int,
                  cold: bool) -> str:
    """Run one (re)plan until it is used up or invalidated. Returns why it ended."""
    buffer: queue.Queue = queue.Queue()
    t_real, t_clock = time.perf_counter(), executor.now
    stream = make_stream(planner, task, executor.observe(), cold)
    if mode == "sense-plan-act":
        items = []  # the whole plan first: consume the stream synchronously
        for a in stream:
            items.append(a)
        done_at = time.perf_counter()
        for a in items:
            buffer.put(Produced(a, done_at))
        buffer.put(DONE)
        producer = None
    else:
        producer = Producer(stream, buffer)
    first = True
    try:
        while True:
            item = buffer.get()
            if item is DONE:
                if producer is not None and producer.error is not None:
                    raise producer.error
                if first:
                    ep.waits.append(time.perf_counter() - t_real)
                    executor.wait(time.perf_counter() - t_real)
                    return "no-plan"
                return "exhausted"
            available = t_clock + (item.at - t_real)
            if available > executor.now:  # nothing to execute until the planner delivers
                gap = available - executor.now
                ep.idle += gap
                executor.wait(gap)
            if first:
                ep.waits.append(item.at - t_real)
                first = False
            # --- the monitor's two checks, on the latest observation
            if executor.goal() != goal:
                return "goal-changed"
            if not task.is_applicable(executor.observe(), item.action):
                return "precondition-failed"
            executor.dispatch(item.action)
            ep.actions += 1
            if mode == "naive":
                return "restart"
            if ep.actions >= max_actions:
                return "action-limit"
    finally:
        if producer is not None:
            producer.cancel()



def _disturbances(executor: Executor) -> int:
    return getattr(executor, "disturbances", 0)
