"""The relational planner: a greedy policy over the engine's applicable actions, streaming one action
at a time; when the greedy policy stalls (every successor already visited) or runs past its step
bound, a best-first search ordered by the model's value head continues from where it stands; the
symbolic fallback is the last resort. Every action comes from `applicable_actions`, so every emitted
action is applicable by construction, whatever the model scores.

This is the state-fed setting: the engine gives the model the state before each action.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...pddl import DomainModel, GroundAction, Task, TeriyakiError
from ...planners.base import current_token
from ..base import Planner, PlanStream, PlanSummary
from .graph import TaskGraphs, collate

if TYPE_CHECKING:
    from ...planners.deadends import StateEquation

PACE_STEPS = 5  # greedy steps timed before the pace check (plan-task only: it sets a policy deadline)
# Above this many ground actions an LP per step costs too much (childsnack medium p15, 43,716 actions: 57 ms median)
DEAD_END_MAX_ACTIONS = 50_000
# tests without a dead end found, after which a task's test is switched off (spanner hard: the first at the 46th-52nd)
DEAD_END_TRIAL = 100
RELAXED_TRIAL_S = 0.5  # seconds of relaxed dead-end tests finding none, after which they stop (IPC hard: 20 ms each)


@dataclass
class RelationalSummary(PlanSummary):
    search_actions: int = 0  # of the model's actions, those found by the value-guided search
    expanded: int = 0

    @property
    def greedy(self) -> bool:
        """Reached the goal with the policy alone (no search, no fallback)."""
        return self.reached_goal and self.search_actions == 0 and self.fallback_actions == 0


class RelationalStream(PlanStream):
    """Iterator over the actions of one plan, produced as they are chosen; `cancel()` stops it."""

    summary_type = RelationalSummary
    summary: RelationalSummary

    def _run(self) -> Iterator[GroundAction]:
        p, task, s = self.planner, self.task, self.summary
        t0 = time.perf_counter()
        graphs = p.graphs(task)
        visited = {self.state}
        start_goals = _unachieved(task, self.state)
        paced_from, trial_from = t0, 0.0
        max_steps = p.max_steps if p.max_steps is not None else 5 * len(task.objects) + 20
        try:
            while True:
                if self._cancelled:
                    s.stop_reason = "cancelled"
                    return
                if task.is_goal(self.state):
                    s.stop_reason = "goal"
                    break
                if s.model_actions >= max_steps:
                    s.stop_reason = "max-steps"
                    break
                if p.deadline is not None and time.perf_counter() > p.deadline:
                    s.stop_reason = "time-limit"
                    break
                if p.policy_deadline is not None and time.perf_counter() > p.policy_deadline \
                        and not self._on_course(task, start_goals, t0):
                    s.stop_reason = "policy-time"  # the search and the fallback go on from here
                    break
                if p.policy_deadline is not None and s.model_actions == PACE_STEPS + 1 \
                        and not self._fast_enough(task, paced_from, trial_from):
                    s.stop_reason = "policy-pace"  # the fallback takes over, with all the time left
                    break
                action = p.choose(graphs, self.state, visited)
                if action is None:
                    s.stop_reason = "stalled"
                    break
                s.model_actions += 1
                if s.model_actions == 1:
                    paced_from = time.perf_counter()  # the first step also fills the encoder's tables
                    trial = self._trial()
                    trial_from = trial.seconds if trial else 0.0
                yield self._emit(action, t0)
                visited.add(self.state)
            # The value search costs a forward pass per state: too slow where the policy's own steps were
            if not task.is_goal(self.state) and p.search and not self._cancelled and s.stop_reason != "policy-pace":
                plan = p.value_search(task, graphs, self.state, s)
                for a in plan or []:
                    if self._cancelled:
                        return
                    s.model_actions += 1
                    s.search_actions += 1
                    yield self._emit(a, t0)
            s.reached_goal = task.is_goal(self.state)
            if not s.reached_goal and p.fallback is not None and not self._cancelled:
                # after a few steps the policy has barely left the start: a restart from there would not differ
                limit = None if s.stop_reason == "policy-pace" else p.fallback_time_limit
                if p.deadline is not None:
                    limit = max(0.1, min(limit or float("inf"), p.deadline - time.perf_counter()))
                yield from self._fallback(t0, limit)
        finally:
            s.total_s = time.perf_counter() - t0

    def _fallback_options(self) -> dict:
        return self.planner.search_options(self.task, self.planner.fallback)

    def _on_course(self, task: Task, start_goals: int, t0: float) -> bool:
        """Past its share of the time, the policy goes on while the pace at which it has achieved goal atoms says
        it will reach the goal before the deadline (with a quarter to spare): on the hard IPC tasks the greedy
        policy solves in 900-1,600 steps (blocksworld, ferry), the search that would take over from it rarely
        ends, and stopping it at half the time lost those tasks."""
        deadline = self.planner.deadline
        left, done = _unachieved(task, self.state), start_goals - _unachieved(task, self.state)
        if deadline is None or done <= 0:
            return False
        now = time.perf_counter()
        return now + 1.25 * (now - t0) * left / done < deadline

    def _trial(self) -> RelaxedDeadEnds | None:
        """The relaxed dead-end test while it is on trial (it has found none yet), else None."""
        cached = self.planner._relaxed_tests.get(id(self.task))
        return cached[1] if cached and cached[0] is self.task and not cached[1].found else None

    def _fast_enough(self, task: Task, since: float, trial_from: float) -> bool:
        """Whether the policy, at the pace of its last `PACE_STEPS` steps, could take as many steps as FF's relaxed
        plan from here has actions before the deadline. A relaxed plan is rarely longer than a real one, so a
        policy that fails this cannot finish alone; handing the time to the fallback at once beats letting it run
        to its share of the time (miconic hard p25: 150 ms a step against 988 relaxed actions; ff alone solves it
        in 29 s, after the policy's 30 s it did not). The relaxed dead-end test's trial, which ends after
        RELAXED_TRIAL_S where it finds none, is a one-off cost, not the pace (ferry hard p13 fails this check
        by 0.9 s in one run out of three: 37.7 ms a step measured, 24 ms in the others)."""
        from ...planners.compiled_ff import make_ff  # noqa: PLC0415 (the kernel the fallback reuses, built once)

        deadline = self.planner.deadline
        if deadline is None:
            return True
        now, trial = time.perf_counter(), self._trial()
        tested, rest = (trial.seconds - trial_from, max(0.0, RELAXED_TRIAL_S - trial.seconds)) if trial else (0, 0)
        h = make_ff(task)(self.state)
        return now + rest + (now - since - tested) / PACE_STEPS * h < deadline


def _open(state: int, visited: set[int], tests: tuple) -> bool:
    """Whether the greedy policy may go to `state`: not visited, and not proven a dead end by one of `tests` (the
    relaxation, the state equation; None: off): a proven one joins `visited`, so it is tested once."""
    if state in visited:
        return False
    if any(test is not None and test.dead_end(state) for test in tests):
        visited.add(state)
        return False
    return True


class RelaxedDeadEnds:
    """FF's relaxation as a dead-end test: from the state even the delete relaxation cannot reach the goal. On
    woodworking-sat11 p05 a model learned from p10 reached such a state within 30 steps and walked 410 more."""

    def __init__(self, task: Task) -> None:
        from ...planners.compiled_ff import make_ff  # noqa: PLC0415 (the kernel the fallback reuses, built once)

        self.h = make_ff(task)
        self.calls = self.found = 0
        self.seconds = 0.0

    def dead_end(self, state: int) -> bool:
        t0 = time.perf_counter()
        dead = self.h(state) == float("inf")
        self.calls += 1
        self.found += dead
        self.seconds += time.perf_counter() - t0
        return dead

    def idle(self) -> bool:
        """Whether the test has cost its trial (DEAD_END_TRIAL tests or RELAXED_TRIAL_S) without finding one."""
        return not self.found and (self.calls >= DEAD_END_TRIAL or self.seconds >= RELAXED_TRIAL_S)


def _unachieved(task: Task, state: int) -> int:
    """How many positive goal atoms `state` lacks."""
    return (task.goal.pos & ~state).bit_count()


class RelationalPlanner(Planner):
    """Plans any problem of the model's domain, with any objects and any number of them. `net` is the torch
    `RelationalNet` or its numpy forward pass (`NumpyRelationalNet`: no torch import), with the same methods."""

    stream_type = RelationalStream
    default_fallback = "gbfs"  # fast on the large problems this family is for
    options = frozenset({"mask", "max_steps", "search"})

    def __init__(self, net: object, fallback: str | None = "gbfs", search: bool = True,
                 max_steps: int | None = None, search_expansions: int = 5000, search_time_limit: float = 60.0,
                 fallback_time_limit: float | None = 60.0, iterations: int | None = None, tag: str = "",
                 deadline: float | None = None) -> None:
        self.net = net.eval()
        if iterations is not None:
            self.net.cfg.iterations = iterations
        self.fallback, self.search, self.max_steps = fallback, search, max_steps
        self.search_expansions, self.search_time_limit = search_expansions, search_time_limit
        self.fallback_time_limit = fallback_time_limit
        self.tag = tag
        self.deadline = deadline  # time.perf_counter() value after which no phase starts or goes on
        # after which the greedy policy goes on only while it is on course to reach the goal before `deadline`
        # (plan-task: a policy whose steps cost ~0.6 s on a hard task must leave time for the search that
        # continues from where it stopped)
        self.policy_deadline: float | None = None
        # > 0: the `ff` fallback also takes the policy's `preferred_k` best actions in each state as preferred
        # operators, in a queue of their own (planners.lazy)
        self.preferred_k = 0
        self.value_queue = False  # True: the `ff` fallback also keeps a queue ordered by the value head
        self.fallback_landmarks: bool | None = None  # the `ff` fallback's landmark queues (None: ff's default)
        # True: `choose` skips successors that the state equation proves dead ends (planners.deadends), in tasks
        # with resources to run out of and at most DEAD_END_MAX_ACTIONS ground actions (an LP per step)
        self.dead_ends = False
        # True: the greedy policy skips successors from which FF's relaxed plan does not exist (a sound dead-end
        # test, one compiled FF evaluation per step, off for a task after DEAD_END_TRIAL tests or RELAXED_TRIAL_S
        # found none: on blocksworld hard p13 an evaluation costs 23 ms beside the policy's 33 ms step, on ferry
        # hard p13 20 ms beside 36 ms)
        self.relaxed_dead_ends = True
        self._relaxed_tests: dict[int, tuple[Task, RelaxedDeadEnds]] = {}
        self._graphs: dict[int, TaskGraphs] = {}
        self._dead_end_tests: dict[int, tuple[Task, object]] = {}

    @classmethod
    def load(cls, path: str | Path, mask: bool = True, **kw) -> RelationalPlanner:
        """The model (a folder or a DK file) at `path`, with the numpy forward pass."""
        if not mask:
            raise TeriyakiError(f"{path}: a relational model only scores applicable actions; --no-mask is for "
                                "sequence models")
        from .numpy_net import load_numpy_relational  # inference needs no torch

        net, meta = load_numpy_relational(path)
        return cls(net, tag=meta.get("tag", ""), **kw)

    @classmethod
    def from_checkpoint(cls, path: Path, domain: DomainModel, fallback: str | None, **options) -> RelationalPlanner:
        planner = cls.load(path, fallback=fallback, **options)
        planner.net.vocab.check_domain(domain, str(path))
        return planner

    def graphs(self, task: Task) -> TaskGraphs:
        """The task's graph encoder (cached per task object; a domain the model does not know fails here)."""
        g = self._graphs.get(id(task))
        if g is None or g.task is not task:
            self.net.vocab.check_domain(task.domain, str(task.problem.file or "problem"))
            if len(self._graphs) > 64:
                self._graphs.clear()
            g = self._graphs[id(task)] = TaskGraphs(self.net.vocab, task)
        return g

    def check(self, task: Task) -> None:
        self.graphs(task)  # a wrong domain fails here, before any action

    def action_scores(self, graphs: TaskGraphs, state: int, actions: list[GroundAction]):
        """One score per action (a numpy array, or a torch tensor with the torch network)."""
        b = collate([graphs.encode(state)], [graphs.actions(actions)])
        with _inference(self.net):
            h, ctx = self.net.embed(b)
            return self.net.action_scores(b, h, ctx)

    def choose(self, graphs: TaskGraphs, state: int, visited: set[int]) -> GroundAction | None:
        """The best-scored applicable action whose successor is not in `visited` (None if there is none): the
        argmax over the unvisited successors, found by applying actions in score order rather than applying
        every action first (childsnack hard: 207,668 applicable actions, one or two successors needed)."""
        task = graphs.task
        actions = task.applicable_actions(state)
        if not actions:
            return None
        scores = np.asarray(self.action_scores(graphs, state, actions), dtype=np.float32)
        tests = (self.relaxed_test(task), self.dead_end_test(task))
        best = int(scores.argmax())
        if _open(task.apply(state, actions[best]), visited, tests):
            return actions[best]
        for i in np.argsort(-scores, kind="stable"):  # ties: the earlier action, as argmax over a filtered list
            if _open(task.apply(state, actions[i]), visited, tests):
                return actions[i]
        return None

    def relaxed_test(self, task: Task) -> RelaxedDeadEnds | None:
        """The relaxed dead-end test for `task` (built once), or None where it is off, or where its trial found
        no dead end (blocksworld: none to find)."""
        if not self.relaxed_dead_ends:
            return None
        cached = self._relaxed_tests.get(id(task))
        if cached is None or cached[0] is not task:
            if len(self._relaxed_tests) > 64:
                self._relaxed_tests.clear()
            cached = self._relaxed_tests[id(task)] = (task, RelaxedDeadEnds(task))
        return None if cached[1].idle() else cached[1]

    def dead_end_test(self, task: Task) -> StateEquation | None:
        """The state equation's dead-end test for `task` (a `StateEquation`), or None where it is off or does not
        apply; built once per task."""
        if not self.dead_ends:
            return None
        cached = self._dead_end_tests.get(id(task))
        if cached is None or cached[0] is not task:
            from ...planners.deadends import StateEquation  # noqa: PLC0415 (highspy: only where it is used)

            test = None
            if len(task.actions) <= DEAD_END_MAX_ACTIONS and StateEquation.applies_to(task):
                try:
                    test = StateEquation(task)
                except TeriyakiError:  # highspy missing: the policy goes on without the test, as before it
                    test = None
            if len(self._dead_end_tests) > 64:
                self._dead_end_tests.clear()
            cached = self._dead_end_tests[id(task)] = (task, test)
        test = cached[1]
        if test is not None and test.calls >= DEAD_END_TRIAL and not test.found:
            return None  # none on the way so far: the LPs cost more than they find here (miconic: no dead ends)
        return test

    def search_options(self, task: Task, planner: str | None) -> dict:
        """Keyword arguments that put the policy inside the symbolic search `planner`, where it takes them."""
        if planner != "ff":
            return {}
        graphs, k, options = self.graphs(task), self.preferred_k, {}

        def best(state: int, actions: list[GroundAction]) -> set[int]:
            if not actions:
                return set()
            scores = np.asarray(self.action_scores(graphs, state, actions), dtype=np.float32)
            return {actions[i].id for i in np.argsort(-scores, kind="stable")[:k]}

        def value(state: int) -> float:
            return float(self.state_values(graphs, [state])[0])

        if k > 0:
            options["preferred"] = best
        if self.value_queue:
            options["value"] = value
        if self.fallback_landmarks is not None:
            options["landmarks"] = self.fallback_landmarks
        return options

    def state_values(self, graphs: TaskGraphs, states: list[int], chunk: int = 64,
                     max_atoms: int = 200_000, deadline: float | None = None) -> list[float] | None:
        """Values of many states, at most `chunk` graphs and `max_atoms` atoms per forward pass: a childsnack
        state has thousands of successors, and a rovers hard state is a graph of 46,000 atoms (64 of them in
        one batch took 8 GB). None if `deadline` (time.perf_counter) passes first: the 366 successors of one
        rovers hard state take ~45 s."""
        out: list[float] = []
        batch: list = []
        atoms = 0
        token = current_token()
        for i, s in enumerate(states):
            g = graphs.encode(s)
            batch.append(g)
            atoms += sum(len(codes) for codes, _ in g.atoms.values())
            if len(batch) == chunk or atoms >= max_atoms or i == len(states) - 1:
                if (deadline is not None and time.perf_counter() > deadline) or (token is not None and token.is_set()):
                    return None
                b = collate(batch)
                with _inference(self.net):
                    h, ctx = self.net.embed(b)
                    out += self.net.values(b, h, ctx).tolist()
                batch, atoms = [], 0
        return out

    def value_search(self, task: Task, graphs: TaskGraphs, start: int,
                     summary: RelationalSummary) -> list[GroundAction] | None:
        """Greedy best-first search on the value head (ties: fewer steps, then insertion order)."""
        deadline = time.perf_counter() + self.search_time_limit
        if self.deadline is not None:
            deadline = min(deadline, self.deadline)
        parent: dict[int, tuple[int, GroundAction] | None] = {start: None}
        counter = itertools.count()
        frontier = [(0.0, 0, next(counter), start)]
        token = current_token()  # the stream's cancel token: a cancel stops the search at the next state
        while frontier and summary.expanded < self.search_expansions and time.perf_counter() < deadline:
            if token is not None and token.is_set():
                return None
            _, g, _, s = heapq.heappop(frontier)
            if task.is_goal(s):
                plan = []
                while parent[s] is not None:
                    s, a = parent[s]
                    plan.append(a)
                return plan[::-1]
            summary.expanded += 1
            new = []
            for a in task.applicable_actions(s):
                t = task.apply(s, a)
                if t not in parent:
                    parent[t] = (s, a)
                    new.append(t)
            if new:
                values = self.state_values(graphs, new, deadline=deadline)
                if values is None:
                    return None
                for t, v in zip(new, values):
                    heapq.heappush(frontier, (v, g + 1, next(counter), t))
        return None


def _inference(net: object) -> contextlib.AbstractContextManager:
    """torch.no_grad() for the torch network (imported only when that is the network), nothing for numpy."""
    if type(net).__module__.endswith("numpy_net"):
        return contextlib.nullcontext()
    import torch

    return torch.no_grad()
