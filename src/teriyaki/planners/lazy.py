"""Lazy greedy best-first search with the FF heuristic and preferred operators: lama-first without
its landmark heuristic, on the shared simulator.

Lazy: a successor is queued with its parent's h and evaluated only when it is taken out, so a state
with thousands of applicable actions (childsnack) costs one FF evaluation, not thousands. Two queues,
as in Fast Downward: all successors, and successors by a preferred (helpful) action; they alternate,
and every time h improves the preferred queue gets `boost` extra turns. States whose relaxed goal is
unreachable are dead ends and are pruned.

`preferred`, a second source of preferred operators from outside (the learned policy's best actions:
planners never import the model, the caller passes a function), fills a third queue that takes its turn
and its boost like FF's; it is asked only while the time spent in it stays within `preferred_share` of the
search's time, since one policy call costs 1-300 ms where an FF evaluation costs 0.05-2 ms.

`value`, a second heuristic from outside (the learned value head: estimated steps to the goal), orders one
more queue of all successors, lazily as FF's (by the parent's value), taking its turn in the round robin
but not the boost (FD's alternation over two heuristics' open lists); asked within `value_share` of the time.

`landmarks` adds LAMA's second heuristic, the landmark count (`landmarks.py`), with two queues of its own (all
successors, and those by FF's preferred actions, the latter boosted): lama-first's four queues; `lm_preferred` adds a
fifth, boosted, of the successors by the landmark count's own preferred actions (ordered by the landmark count; a
queue of their own rather than merged into FF's: depot p12 665 expansions instead of 11,465). Accepted landmarks
travel with the path (a bit set per closed state).
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable, Collection

from ..pddl import GroundAction, Task
from .base import Deadline, PlannerTimeout, SearchResult
from .compiled_ff import make_ff
from .landmarks import LandmarkCount
from .relaxed import INF

LANDMARKS = True  # lama-first's landmark queues by default (measured: docs/pddl_suite.md)
# The landmark count's preferred operators in a queue of their own: off, as lama-first. Measured (30 s each): on, they
# solve depot p06, p12, p14 in 1,544, 665, 178 expansions (no plan without), but blocksworld (IPC 2023 medium) p01 and
# p05 take 18,414 and 7,244 expansions (2,166 and 2,314 without): plan-task's restart runs them for a share of its time.
LM_PREFERRED = False


def lazy_ff(task: Task, state: int | None = None, time_limit: float | None = None, boost: int = 1000,
            preferred: Callable[[int, list[GroundAction]], Collection[int]] | None = None,
            preferred_share: float = 0.5, value: Callable[[int], float] | None = None,
            value_share: float = 0.5, landmarks: bool = LANDMARKS, cost_type: str = "one",
            lm_preferred: bool = LM_PREFERRED) -> SearchResult:
    """Lazy greedy best-first search with FF and preferred operators (FD's lazy_greedy([ff], preferred=[ff]) with
    `boost`; with `landmarks`, lama-first's lazy_greedy([ff, lmcount], preferred=[ff])): a plan, not an optimal one.
    `preferred(state, applicable)` -> ids of more preferred actions; `value(state)` -> a second heuristic's
    estimate (lower is better) for a queue of its own. `cost_type`: how FF counts action costs ("one", as
    lama-first; "plusone": cost + 1)."""
    t0 = time.perf_counter()
    deadline = Deadline(time_limit)
    ff = make_ff(task, cost_type)  # the compiled kernel where it was built, else numpy (same results)
    # with its own preferred operators, the landmark count takes FD's greedy-necessary orders (landmarks.py: measured)
    lm = LandmarkCount(task, first_achiever_orders=lm_preferred) if landmarks else None
    start = task.init if state is None else state
    queues = _Queues(preferred is not None, lm is not None, value is not None)
    policy, judge = _Budget(preferred, preferred_share, t0), _Budget(value, value_share, t0)
    closed: dict[int, tuple[int, GroundAction] | None] = {}  # state -> how it was reached
    accepted: dict[int, int] = {}  # state -> landmarks accepted on its path
    best_h, best_lm, expanded, generated = INF, INF, 0, 1
    goal, apply, applicable = task.goal, task.apply, task.applicable_actions
    # With axioms, a successor's basic atoms decide whether it was seen (its derived atoms follow from them), and the
    # axioms are evaluated for new ones only (philosophers p28: the axioms' share of ff's time 38 % -> 17 %).
    basic_successor = task.basic_successor if task.axioms is not None else None
    seen_basic: set[int] = set()

    def stats() -> dict:
        return {"best_h": best_h, "best_landmarks": best_lm, "kernel": ff.kernel, "preferred_calls": policy.calls,
                "preferred_s": round(policy.seconds, 3), "value_calls": judge.calls, "value_s": round(judge.seconds, 3)}

    try:
        while queues:
            p, a = queues.pop()
            if p is None:
                s = start
            elif basic_successor is not None:
                basic = basic_successor(p, a)
                if basic in seen_basic:
                    continue
                seen_basic.add(basic)
                s = task.derive(basic)
            else:
                s = apply(p, a)
            if s in closed:
                continue
            closed[s] = None if p is None else (p, a)
            if goal.holds(s):
                return SearchResult(_path(closed, s), expanded, generated, time.perf_counter() - t0, stats())
            h, helpful = ff.evaluate(s)
            if h == INF:
                continue
            if h < best_h:
                best_h, queues.bonus = h, queues.bonus + boost
            h_lm = None
            if lm is not None:
                acc = accepted[s] = lm.accepted(None if p is None else accepted.get(p), s)
                h_lm = lm.h(acc, s)
                if h_lm < best_lm:
                    best_lm, queues.bonus = h_lm, queues.bonus + boost
            expanded += 1
            if expanded & 15 == 0:
                deadline.check()
            actions = applicable(s)
            lm_helpful = lm.preferred(acc, s, [a.id for a in actions]) if lm is not None and lm_preferred else ()
            queues.push_successors(s, actions, h, helpful, policy(s, actions) or (), h_lm, judge(s), lm_helpful)
            generated += len(actions)
    except PlannerTimeout as e:
        e.stats = {"expanded": expanded, "generated": generated, "seconds": time.perf_counter() - t0, **stats()}
        raise
    return SearchResult(None, expanded, generated, time.perf_counter() - t0, stats())


class _Queues:
    """The open lists: FF's (all successors, preferred), the outside policy's preferred, the landmark count's (all,
    preferred) and the outside value's; the preferred ones take the boost. A successor state is computed only when
    its entry is taken out, as in Fast Downward's lazy search (rovers: ~170 generated per expansion).

    One entry per expanded state and list, not one per successor: `[key, tie, parent, actions, next]`. Every
    successor of a state has its key, and their ties in a list of entries would be consecutive, so a bucket taken
    out one action at a time (it stays at the top, its key unchanged) keeps exactly the order of one entry each,
    with a heap operation per expansion instead of per successor (miconic hard p13, 128 successors an expansion:
    the same 17,812 expansions in 7.3 s instead of 13.9 s)."""

    def __init__(self, policy: bool, landmarks: bool, value: bool) -> None:
        self.lists: list[list] = [[[0.0, 0, None, [None], 0]], []]
        self.boosted = [1]
        self.policy = self._add(True) if policy else -1
        self.lm_all, self.lm_preferred = (self._add(False), self._add(True)) if landmarks else (-1, -1)
        self.value = self._add(False) if value else -1
        self.lm_own = self._add(True) if landmarks else -1  # the landmark count's own preferred (lm_preferred)
        self.counter = itertools.count(1)
        self.bonus = self.turn = 0

    def _add(self, boosted: bool) -> int:
        self.lists.append([])
        if boosted:
            self.boosted.append(len(self.lists) - 1)
        return len(self.lists) - 1

    def __bool__(self) -> bool:
        return any(self.lists)

    def pop(self) -> tuple[int | None, GroundAction | None]:
        use = _next_queue(self.lists, self.bonus, self.turn, self.boosted)
        self.turn += 1
        self.bonus = max(0, self.bonus - (use in self.boosted))
        heap = self.lists[use]
        bucket = heap[0]
        action = bucket[3][bucket[4]]
        bucket[4] += 1
        if bucket[4] == len(bucket[3]):
            heapq.heappop(heap)
        return bucket[2], action

    def push_successors(self, s: int, actions: list[GroundAction], h: float, helpful: Collection[int],
                        liked: Collection[int], h_lm: float | None, v: float | None,
                        lm_helpful: Collection[int] = ()) -> None:
        if not actions:
            return
        push, lists, tie = heapq.heappush, self.lists, next(self.counter)
        preferred = [a for a in actions if a.id in helpful] if helpful else []
        push(lists[0], [h, tie, s, actions, 0])
        if preferred:
            push(lists[1], [h, tie, s, preferred, 0])
        if liked:
            chosen = [a for a in actions if a.id in liked]
            if chosen:
                push(lists[self.policy], [h, tie, s, chosen, 0])
        if v is not None:
            push(lists[self.value], [v, tie, s, actions, 0])
        if h_lm is not None:
            push(lists[self.lm_all], [h_lm, tie, s, actions, 0])
            if preferred:
                push(lists[self.lm_preferred], [h_lm, tie, s, preferred, 0])
            if lm_helpful:
                own = [a for a in actions if a.id in lm_helpful]
                push(lists[self.lm_own], [h_lm, tie, s, own, 0])


class _Budget:
    """An outside function, called only while the time spent in it stays within `share` of the search's time."""

    def __init__(self, fn: Callable | None, share: float, t0: float) -> None:
        self.fn, self.share, self.t0 = fn, share, t0
        self.seconds, self.calls = 0.0, 0

    def __call__(self, *args: object) -> object:
        if self.fn is None or self.seconds > self.share * (time.perf_counter() - self.t0):
            return None
        t1 = time.perf_counter()
        out = self.fn(*args)
        self.seconds += time.perf_counter() - t1
        self.calls += 1
        return out


def _next_queue(queues: list[list], bonus: int, turn: int, boosted: list[int]) -> int:
    """Round robin over the non-empty queues; while boosted, over the non-empty ones in `boosted` (the preferred
    queues). With two queues this is FD's alternation: the preferred queue on odd turns and while boosted."""
    if bonus > 0:
        ready_boosted = [q for q in boosted if queues[q]]
        if ready_boosted:
            return ready_boosted[turn % len(ready_boosted)]
    ready = [q for q in range(len(queues)) if queues[q]]
    return ready[turn % len(ready)]


def _path(parent: dict[int, tuple[int, GroundAction] | None], s: int) -> list[GroundAction]:
    plan = []
    while (link := parent[s]) is not None:
        s, a = link
        plan.append(a)
    plan.reverse()
    return plan
