"""`teriyaki plan-task DK DOMAIN TASK PLAN`: the IPC 2023 learning track's planner entry point.

Loads the domain knowledge written by `teriyaki learn`, plans TASK with the relational planner
(greedy policy, then a short value-guided search, then the `ff` fallback -- lazy greedy search with the
FF heuristic -- from where the policy stopped; if all that fails, the value search and `ff` again from
the initial state, first with the landmark count's own preferred operators) within `--time-limit` seconds,
removes redundant actions, and writes `PLAN.1` in IPC format only if the validator accepts the plan: a
competition zeroes a whole domain for one invalid
plan, so an unvalidated plan is never written. With time left (`--improve-time`, a share of the limit)
`ff` plans from the initial state too, and a cheaper valid plan (shorter, without a metric) goes to `PLAN.2`.
"""

from __future__ import annotations

import contextlib
import gc
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from ..model.relational.numpy_net import load_numpy_relational
from ..model.relational.planner import RelationalPlanner, RelationalSummary
from ..pddl import DomainModel, GroundAction, Task, TeriyakiError, load_domain, load_problem
from ..pddl.plan import Step, write_plan
from ..pddl.validate import validate
from ..planners import PLANNERS, PlannerTimeout, cancel_scope
from ..planners.compiled_ff import make_ff
from ..planners.postprocess import eliminate_redundant
from ..planners.race import BackgroundSearch
from .config import (
    BESIDE_FIRST_SHARE,
    DEAD_ENDS,
    FALLBACK_LANDMARKS,
    IMPROVE_TIME,
    PREFERRED_K,
    RESTART_LM_PREFERRED,
    TIME_LIMIT,
    VALUE_QUEUE,
)


@dataclass
class TaskResult:
    """What `plan-task` did: whether a valid plan was written, which file, its length, the time and why it stopped."""

    solved: bool
    plan_file: Path | None  # the best plan written: the last PLAN.N
    steps: int | None  # of that plan
    seconds: float
    first_action_s: float | None
    greedy: bool  # the first plan came from the policy alone, no search, no fallback
    stop_reason: str
    error: str | None = None
    removed: int = 0  # redundant actions dropped from the first plan (the shorter one written as the next PLAN.N)
    first_plan_s: float | None = None  # when PLAN.1 (the first plan as found) was written
    first_steps: int | None = None  # of PLAN.1
    cost: float | None = None  # of the best plan (its actions' costs under a metric, else its length)
    winner: str = "policy"  # whose plan came first: the policy and its searches, or the search raced beside them


def plan_task(dk: str | Path, domain_file: str | Path | DomainModel, task_file: str | Path, plan_file: str | Path,
              time_limit: float = TIME_LIMIT, fallback: str | None = "ff", improve_time: float = IMPROVE_TIME,
              improve_share_of: float | None = None, policy_share: float = 0.5,
              preferred_k: int = PREFERRED_K, value_queue: bool = VALUE_QUEUE,
              dead_ends: bool = DEAD_ENDS, fallback_landmarks: bool = FALLBACK_LANDMARKS,
              race: bool = True) -> TaskResult:
    """Plans TASK and writes PLAN.1 as found; then the plan without its redundant actions as PLAN.2 if shorter;
    then, for `improve_time` x the time limit (or x `improve_share_of`, the user's limit when `time_limit` is what
    a watchdog left of it) at most, runs `fallback` from the initial state and writes that plan as the next PLAN.N
    if it costs less (IPC planners write PLAN.1, PLAN.2, ... and the last one counts for quality; the first one
    for the agile score). With a fallback, the greedy policy takes steps for
    `policy_share` of the time left after loading, and beyond it only while its pace on the goal atoms says it will
    reach the goal in time; the search and the fallback go on from its last state. `preferred_k` > 0: the `ff`
    fallback takes the policy's k best actions per state as preferred operators too (a third queue); `value_queue`:
    it also keeps a queue ordered by the policy's value head. `dead_ends`: the greedy policy skips successors that
    the state equation proves dead ends (`planners.deadends`). `fallback_landmarks`: whether the `ff` fallback from
    the policy's last state keeps lama-first's landmark queues; the restart from the initial state takes the other
    setting (a portfolio of the two). `race`: the fallback also runs from the initial state from the start, in a
    forked process (`planners.race`); the first plan of the two is taken and, where the policy's came first, the
    race's is the improvement (written if cheaper) instead of a second run of the fallback."""
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    net, _ = load_numpy_relational(dk)  # the numpy forward pass: no torch import, ~2 s less start-up
    domain = domain_file if isinstance(domain_file, DomainModel) else load_domain(domain_file)
    net.vocab.check_domain(domain, str(dk))
    with _no_collection():
        task = Task(domain, load_problem(task_file, domain))
        make_ff(task)  # FF's kernel, which the policy's dead-end test, pace check and the ff fallback share: frozen too
    remaining = max(0.1, deadline - time.perf_counter())
    # The fallback's own search from the initial state, at once, on the other core: the first valid plan of the two
    # wins, so learning can only make the planner faster than that search alone (planners.race).
    rival = BackgroundSearch(task, fallback, remaining) if fallback is not None and race else None
    options = dict(net=net, fallback=fallback, remaining=remaining, deadline=deadline, preferred_k=preferred_k,
                   value_queue=value_queue, dead_ends=dead_ends, fallback_landmarks=fallback_landmarks,
                   policy_share=policy_share)
    try:
        return _plan(options, task, plan_file, rival, t0, improve_time * (improve_share_of or time_limit))
    finally:
        if rival is not None:
            rival.stop()


def _plan(options: dict, task: Task, plan_file: str | Path, rival: BackgroundSearch | None, t0: float,
          window: float) -> TaskResult:
    """The policy, its search and the fallbacks, cancelled the moment `rival` has a plan; then the improvements."""
    fallback, deadline, remaining = options["fallback"], options["deadline"], options["remaining"]
    # The value search is weaker than ff on most of these domains, so it gets a small share; ff from the
    # policy's end state gets half of what is left and the restart from the initial state the rest.
    planner = RelationalPlanner(options["net"], fallback=fallback, search_expansions=10**9,
                                search_time_limit=min(remaining / 10, 60.0), fallback_time_limit=remaining / 2,
                                deadline=deadline)
    planner.preferred_k, planner.value_queue = options["preferred_k"], options["value_queue"]
    planner.dead_ends, planner.fallback_landmarks = options["dead_ends"], options["fallback_landmarks"]
    if fallback is not None:
        planner.policy_deadline = time.perf_counter() + options["policy_share"] * remaining
    if rival is not None:  # the stream is the policy alone: what runs after it is decided below, beside the rival
        planner.search, planner.fallback = False, None
    stream = planner.plan(task)
    if rival is not None:
        rival.on_answer(stream.cancel)
    plan = list(stream)
    s = stream.summary
    stop_reason, error, winner = s.stop_reason, s.error, "policy"
    if s.reached_goal:
        pass
    elif rival is not None:
        planner.fallback = fallback
        plan, error, winner, stop_reason = _beside(planner, task, stream, rival, deadline, fallback)
    elif time.perf_counter() < deadline:
        # The greedy prefix may have walked into a dead end (spanner: a spanner left behind; childsnack: the
        # wrong bread), where no search from its end can succeed. A plan file need not stream, so search
        # again from the initial state.
        plan, error = _from_start(planner, task, deadline, fallback)
        stop_reason = "restarted from the initial state"
    verdict = validate(task, [Step(a.name, a.args) for a in plan])
    if not verdict.valid:
        return TaskResult(False, None, None, time.perf_counter() - t0, s.first_action_s, False, stop_reason,
                          error or str(verdict.failure), winner=winner)
    # PLAN.1 as found, at once (the agile score counts its time); the plan without its redundant actions next
    # (ferry hard p13: 8.5 s for 1,841 steps, none redundant), and the improvement phase's, each as the next PLAN.N
    # only where it costs less: the last one written is the best (the watchdog reports it if it stops the run).
    out = Path(f"{plan_file}.1")
    write_plan(out, plan)
    result = TaskResult(True, out, len(plan), 0.0, s.first_action_s, s.greedy and winner == "policy", stop_reason,
                        removed=0, first_plan_s=time.perf_counter() - t0, first_steps=len(plan), cost=_cost(plan),
                        winner=winner)
    if winner != "race":  # the fallback's own plans come without redundant actions (`planners._ff`)
        shorter, result.removed = _shortened(task, plan, deadline)
        _keep_if_cheaper(result, shorter, plan_file)
    until = min(deadline, time.perf_counter() + window)
    if rival is not None and winner == "policy" and window > 0:  # the rival is the improvement: ff from the start
        if rival.wait(max(0.0, until - time.perf_counter())) and rival.plan() is not None:
            _keep_if_cheaper(result, rival.plan(), plan_file)
    elif rival is not None and winner == "race" and window > 0:  # and the policy is the rival's
        rival.stop()
        better = _policy_alone(planner, task, until)
        if better is not None:
            _keep_if_cheaper(result, better, plan_file)
    elif rival is None:
        better = _improve(task, fallback, until)
        if better is not None:
            _keep_if_cheaper(result, better, plan_file)
    result.seconds = time.perf_counter() - t0
    return result


def _policy_alone(planner: RelationalPlanner, task: Task, until: float) -> list[GroundAction] | None:
    """The greedy policy alone from the initial state until `until` (no search, no fallback), validated and without
    its redundant actions; None where it does not reach the goal. Where the rival's plan came first, the policy was
    cancelled, yet its plans are the cheaper ones where it plans at all (trained on optimal labels: gripper's 20
    suite tasks, all planned by the policy alone, cost no more than lama-first's; ff's first plans, on none)."""
    planner.search, planner.fallback = False, None
    planner.deadline = planner.policy_deadline = until
    stream = planner.plan(task)
    plan = list(stream)
    if not stream.summary.reached_goal or not validate(task, [Step(a.name, a.args) for a in plan]).valid:
        return None
    return _shortened(task, plan, until + 1.0)[0]


def _beside(planner: RelationalPlanner, task: Task, stream: object, rival: BackgroundSearch, deadline: float,
            fallback: str) -> tuple[list[GroundAction], str | None, str, str]:
    """(plan, error, winner, stop reason) after the policy stopped short of the goal, `rival` (the fallback from the
    initial state) still running. Where the policy got nearer the goal (fewer goal literals unachieved), the other
    halves of the portfolio (`_portfolio`), cancelled when the rival has a plan; where it did not, nothing here: a
    second search beside the rival slows it (hanoi, 11 discs: ff 4.8 s alone, 7.0 s with the value search and ff
    from the policy's stalled state beside it), and it is the bound a learned planner must keep. If the rival ends
    with no plan and time is left, the restarts of `_from_start`."""
    token = threading.Event()
    rival.on_answer(token.set)
    error = None
    if _unachieved(task, stream.state) < _unachieved(task, task.init) and not rival.done():
        for state, options, share in _portfolio(planner, task, stream.state, fallback):
            with cancel_scope(token):
                try:
                    left = deadline - time.perf_counter()
                    rest = PLANNERS[fallback](task, state=state, time_limit=max(0.1, share * left), **options).plan
                    if rest is not None and not token.is_set():
                        if state == stream.state:
                            return list(stream.plan) + rest, None, "policy", "the policy, then ff from its last state"
                        return rest, None, "policy", "ff with the landmarks' preferred operators from the start"
                except TeriyakiError as e:
                    error = str(e)
            if token.is_set() or time.perf_counter() >= deadline:
                break
    if rival.wait(max(0.0, deadline - time.perf_counter())) and rival.plan() is not None:
        return rival.plan(), None, "race", f"{fallback} beside the policy found a plan first"
    if time.perf_counter() < deadline - 0.5:
        with cancel_scope(token):
            plan, error = _from_start(planner, task, deadline, fallback)
        return plan, error, "policy", "restarted from the initial state"
    return [], error or rival.error, "policy", "time-limit"


def _portfolio(planner: RelationalPlanner, task: Task, state: int,
               fallback: str) -> list[tuple[int, dict, float]]:
    """(start state, options, share of the time left) of the searches run here, one after the other, beside the rival
    (ff from the initial state with lama-first's landmark queues): the halves of the portfolio it is not. ff from the
    policy's last state without the landmark queues (FALLBACK_LANDMARKS; sokoban medium p01: 3.7 s, no plan in 40 s
    with them), then ff from the initial state with the landmark count's preferred operators (depot p12 / p14: 1.5 /
    0.8 s alone; no plan in 60 s by ff's default, which the rival runs). Before the race these were the restart's."""
    runs = [(state, planner.search_options(task, fallback), BESIDE_FIRST_SHARE)]
    if fallback == "ff":
        runs.append((task.init, {"landmarks": True, "lm_preferred": True}, 1.0))
    return runs


def _unachieved(task: Task, state: int) -> int:
    return (task.goal.pos & ~state).bit_count() + (task.goal.neg & state).bit_count()


def _keep_if_cheaper(result: TaskResult, plan: list[GroundAction], plan_file: str | Path) -> None:
    """Write `plan` as the next PLAN.N if it costs less than the result's plan (cost where the task has a metric,
    else length), and make it the result's."""
    if _cost(plan) < result.cost:
        n = int(result.plan_file.suffix[1:]) + 1
        result.plan_file, result.steps, result.cost = Path(f"{plan_file}.{n}"), len(plan), _cost(plan)
        write_plan(result.plan_file, plan)


def _cost(plan: list[GroundAction]) -> float:
    return sum(a.cost for a in plan)


@contextlib.contextmanager
def _no_collection() -> Iterator[None]:
    """No cyclic garbage collection while the task is ground, then its objects frozen out of every later one.
    A hard task is millions of live objects (ferry hard p19: 578,000 ground actions); each full collection walks
    them all, and they live as long as the process: measured on ferry hard p19, ~10 % of grounding and a third of
    the policy's time per step (50 -> 34 ms) went to collections that freed nothing."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


def _shortened(task: Task, plan: list[GroundAction], deadline: float) -> tuple[list[GroundAction], int]:
    """`plan` without its redundant actions, and how many went (the result is validated all the same)."""
    shorter = eliminate_redundant(task, plan, time_limit=max(0.1, deadline - time.perf_counter()))
    if validate(task, [Step(a.name, a.args) for a in shorter]).valid:
        return shorter, len(plan) - len(shorter)
    return plan, 0


def _improve(task: Task, planner: str | None, until: float) -> list[GroundAction] | None:
    """Another plan from the initial state by `planner` before `until`, validated and shortened; or None."""
    if planner is None or until - time.perf_counter() < 0.5:
        return None
    try:
        plan = PLANNERS[planner](task, time_limit=until - time.perf_counter()).plan
    except TeriyakiError:
        return None
    if plan is None or not validate(task, [Step(a.name, a.args) for a in plan]).valid:
        return None
    return _shortened(task, plan, until + 1.0)[0]


def _from_start(planner: RelationalPlanner, task: Task, deadline: float,
                fallback: str | None) -> tuple[list[GroundAction], str | None]:
    """Value-guided search from the initial state for a third of the time left, then the fallback planner: `ff`
    first with the landmark count's preferred operators for `RESTART_LM_PREFERRED` of the time left, then with the
    landmark setting opposite to the first fallback's."""
    planner.search_time_limit = max(0.1, (deadline - time.perf_counter()) / 3)
    found = planner.value_search(task, planner.graphs(task), task.init, RelationalSummary())
    if found is not None or fallback is None:
        return found or [], None if found is not None else "value search from the start failed"
    options = planner.search_options(task, fallback)
    runs = [(options, 1.0)]
    if "landmarks" in options:
        flipped = {**options, "landmarks": not options["landmarks"]}  # the other half of the portfolio
        runs = [({**options, "landmarks": True, "lm_preferred": True}, RESTART_LM_PREFERRED), (flipped, 1.0)]
    error = "the fallback found no plan from the start"
    for run, share in runs:
        try:
            left = max(0.1, deadline - time.perf_counter())
            result = PLANNERS[fallback](task, time_limit=max(0.1, share * left), **run)
        except PlannerTimeout as e:
            error = str(e)
            continue
        except TeriyakiError as e:
            return [], str(e)
        if result.plan:
            return result.plan, None
    return [], error
