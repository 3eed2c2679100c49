"""The Simultaneous Planning and Execution Monitor, and the two baselines it is compared with.

SPEM: a producer streams actions into a FIFO buffer while the robot executes. Before dispatching each
buffered action the monitor checks (a) whether the goal has changed and (b) whether the action is
applicable in the latest *observed* state (the shared simulator). If either fails it cancels the
producer, clears the buffer and replans from the observed state towards the current goal.

The check is the shared simulator's `is_applicable` on the action the planner named, so it costs one precondition
whatever the task's size; on a `LazyTask` (a remote model's plan, `plan --backend openai`) nothing is grounded unless
a fallback search needs it.

sense-plan-act: the whole plan is computed before the first action; on any mismatch, stop and replan.
naive: plan, execute only the first action, restart (the paper notes this can loop).

Faults (faults.py) are handled by rule, and each one is counted in the episode record: an action that
fails or times out, or a planner that raises or delivers nothing for `planner_timeout` real seconds,
ends the current plan and the monitor replans from a fresh observation (after `max_planner_faults`
planner faults in a row it stops: "planner-failed"); an observation is used only if it is fresh (sensed
at the executor's current clock time) and, for a sensor that stamps its readings (`observe_stamped`),
two consecutive readings agree; after `SENSE_TRIES` bad readings in a row it stops: "sensor-unreliable".

Timing: planning runs for real; execution advances the executor's simulated clock. An action produced
r seconds after a (re)plan started at clock time T is available at T + r, so waiting and idle times mix
real planner time with simulated execution time exactly as a robot would see them.
"""

from __future__ import annotations

import queue
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from ..pddl import Task
from ..pddl.lazy import LazyTask
from .faults import ActionFailed, ActionTimeout
from .producer import DONE, Produced, Producer, make_stream
from .simulated import Executor

MODES = ("spem", "sense-plan-act", "naive")
SENSE_TRIES = 10  # bad readings in a row before the monitor gives up on the sensor
SENSE_RETRY_S = 0.1  # executor-clock seconds between two tries


class SensorUnreliable(Exception):
    pass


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
    failure: str | None = None  # loop | action-limit | no-plan | planner-failed | sensor-unreliable | too-many-faults
    faults: dict[str, int] = field(default_factory=dict)  # faults seen and handled, by kind

    def fault(self, kind: str) -> None:
        self.faults[kind] = self.faults.get(kind, 0) + 1


OnEvent = Callable[[dict], None]  # for watching the monitor (the web page): plan-start, produced, check, ...


def run_episode(task: Task | LazyTask, executor: Executor, planner, mode: str = "spem", max_actions: int = 200,
                max_replans: int = 100, cold: bool = False, planner_timeout: float = 60.0,
                max_planner_faults: int = 5, max_faults: int = 100, on_event: OnEvent | None = None) -> Episode:
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; choose one of {MODES}")
    emit = on_event or _ignore
    ep = Episode()
    finished = "start"
    seen: set[tuple] = set()
    planner_faults = 0  # in a row
    while True:
        goal = executor.goal()
        current = task.with_goal(goal)
        try:
            state = sense(executor, ep)
        except SensorUnreliable:
            ep.failure = "sensor-unreliable"
            break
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
        if sum(ep.faults.values()) >= max_faults:
            ep.failure = "too-many-faults"
            break
        if ep.waits:
            ep.replans += 1
        emit({"type": "plan-start", "reason": finished, "replans": ep.replans})
        try:
            finished = _execute_plan(current, executor, planner, mode, ep, goal, max_actions, cold, state,
                                     planner_timeout, emit)
        except SensorUnreliable:
            ep.failure = "sensor-unreliable"
            break
        if finished == "no-plan":
            ep.failure = "no-plan"
            break
        planner_faults = planner_faults + 1 if finished in ("planner-error", "planner-timeout") else 0
        if planner_faults >= max_planner_faults:
            ep.failure = "planner-failed"
            break
    ep.inapplicable_dispatched = getattr(executor, "inapplicable_dispatched", 0)
    ep.disturbances = _disturbances(executor)
    ep.goal_changes = getattr(executor, "goal_changes", 0)
    ep.duration = executor.now
    return ep


def sense(executor: Executor, ep: Episode) -> int:
    """The latest observation the monitor may trust: fresh and, for a stamping sensor, confirmed by a
    second reading. Raises SensorUnreliable after SENSE_TRIES bad readings in a row."""
    stamped = getattr(executor, "observe_stamped", None)
    if stamped is None:  # an exact sensor (the simulators)
        return executor.observe()
    for _ in range(SENSE_TRIES):
        (s1, t1), (s2, t2) = stamped(), stamped()
        if t1 < executor.now or t2 < executor.now:
            ep.fault("stale")
        elif s1 != s2:
            ep.fault("sensor-disagree")
        else:
            return s1
        executor.wait(SENSE_RETRY_S)
    raise SensorUnreliable


def _execute_plan(task: Task | LazyTask, executor: Executor, planner, mode: str, ep: Episode, goal, max_actions: int,
                  cold: bool, state: int, planner_timeout: float, emit: OnEvent | None = None) -> str:
    """Run one (re)plan until it is used up or invalidated. Returns why it ended."""
    emit = emit or _ignore
    buffer: queue.Queue = queue.Queue()
    t_real, t_clock = time.perf_counter(), executor.now
    try:
        stream = make_stream(planner, task, state, cold)
    except Exception:  # noqa: BLE001 -- a planner that cannot even start is a planner fault
        ep.fault("planner-error")
        return "planner-error"
    if emit is not _ignore:
        stream = _Announced(stream, emit, t_real)
    producer = Producer(stream, buffer)
    first = True
    try:
        if mode == "sense-plan-act":  # the whole plan first, then execute it
            items = []
            while (item := _next(buffer, planner_timeout)) is not DONE:
                if item is None:
                    ep.fault("planner-timeout")
                    return "planner-timeout"
                items.append(item)
            if producer.error is not None:
                ep.fault("planner-error")
                return "planner-error"
            done_at = time.perf_counter()
            buffer = queue.Queue()
            for item in items:
                buffer.put(Produced(item.action, done_at))
            buffer.put(DONE)
        while True:
            item = _next(buffer, planner_timeout)
            if item is None:
                ep.fault("planner-timeout")
                return "planner-timeout"
            if item is DONE:
                if producer.error is not None:
                    ep.fault("planner-error")
                    return "planner-error"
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
                emit({"type": "first-action", "wait_s": item.at - t_real})
                first = False
            # --- the monitor's two checks, on the latest trusted observation
            goal_changed = executor.goal() != goal
            applicable = not goal_changed and task.is_applicable(sense(executor, ep), item.action)
            emit({"type": "check", "action": str(item.action), "goal_changed": goal_changed, "applicable": applicable})
            if goal_changed:
                return "goal-changed"
            if not applicable:
                return "precondition-failed"
            ep.actions += 1
            try:
                executor.dispatch(item.action)
            except ActionFailed:
                ep.fault("action-failed")
                return "action-failed"
            except ActionTimeout:  # the outcome is unknown: observe and replan
                ep.fault("action-timeout")
                return "action-timeout"
            if mode == "naive":
                return "restart"
            if ep.actions >= max_actions:
                return "action-limit"
    finally:
        producer.cancel()


def _ignore(event: dict) -> None:
    pass


class _Announced:
    """A plan stream that reports each action the moment the planner produces it."""

    def __init__(self, stream, emit: OnEvent, t0: float) -> None:
        self.stream, self.emit, self.t0 = stream, emit, t0

    def cancel(self) -> None:
        self.stream.cancel()

    def __iter__(self):
        for i, action in enumerate(self.stream):
            self.emit({"type": "produced", "index": i, "action": str(action), "t": time.perf_counter() - self.t0})
            yield action


def _next(buffer: queue.Queue, timeout: float):
    """The next buffered item, or None if the planner delivered nothing for `timeout` real seconds."""
    try:
        return buffer.get(timeout=timeout)
    except queue.Empty:
        return None


def _disturbances(executor: Executor) -> int:
    return getattr(executor, "disturbances", 0)
