"""What the relational policy is taught at each state: the teacher's one action, or every optimal action.

One teacher action per state teaches the teacher's tie-breaking too: a state with three equally short
continuations is labelled with one of them, and the other two are pushed down as if they were mistakes.
Where the state space is small enough for a full breadth-first search from the initial state (4- and
5-link joint_bar), `optimal_labels` replaces each pair's plan by bfs's canonical shortest plan and labels
every step with *all* the actions that stay on some shortest path; the loss then maximises the
probability of the whole set (`train.batch_losses`). A pair whose search runs past its time limit keeps
its teacher plan and single labels, so the option is safe on any data set. The searches are the slow part
of a run (10 min for 2000 joint_bar pairs on 2 cores), so their results are kept beside the data
(`DATA/optimal_labels.json`, see `LabelCache`) and a later run on the same pairs reuses them.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from ...atomic import atomic_write_json
from ...pddl import GroundAction, TeriyakiError
from ...planners.base import PlannerTimeout
from ...planners.bfs import optimal_actions
from ..pairs import Pair


@dataclass
class LabelledPlan:
    """The plan a pair is trained on and, per step, the actions that count as right (None: the plan's own)."""

    plan: list[GroundAction]
    choices: list[list[GroundAction]] | None = None


def teacher_labels(pairs: list[Pair]) -> list[LabelledPlan]:
    """Each pair's own plan, one right action per step."""
    return [LabelledPlan(p.plan) for p in pairs]


class LabelCache:
    """The searches' results for one data set's pairs: per pair, the optimal choices of each step as action
    names, or None where the search ran out of its time limit (reused only for a limit no longer than that).
    Keyed by pair id and the problem's text, under the domain's text, so an edited data set is searched again."""

    FILE = "optimal_labels.json"

    def __init__(self, data_dir: str | Path, domain_text: str) -> None:
        self.path = Path(data_dir) / self.FILE
        self.domain = hashlib.sha256(domain_text.encode()).hexdigest()
        self.entries: dict[str, dict] = {}
        self.changed = False
        try:
            stored = json.loads(self.path.read_text())
            if stored.get("domain_sha256") == self.domain:
                self.entries = stored["pairs"]
        except (OSError, ValueError, KeyError, AttributeError):
            pass  # no cache yet, or one this code cannot read: searched again and rewritten

    def get(self, pair: Pair, time_limit: float) -> tuple[bool, list[list[str]] | None]:
        """(hit, names): names of every optimal action per step, None for a search that timed out."""
        e = self.entries.get(pair.id)
        if e is None or e.get("problem_sha256") != _sha(pair.task.problem.text):
            return False, None
        if e["steps"] is None and e["limit"] < time_limit:
            return False, None  # it may finish with more time
        return True, e["steps"]

    def put(self, pair: Pair, time_limit: float, names: list[list[str]] | None) -> None:
        self.entries[pair.id] = {"problem_sha256": _sha(pair.task.problem.text), "limit": time_limit, "steps": names}
        self.changed = True

    def save(self) -> None:
        if self.changed:
            try:
                atomic_write_json(self.path, {"domain_sha256": self.domain, "pairs": self.entries})
            except OSError as e:  # a read-only data set: the labels are used, just not kept
                print(f"relational labels: not cached in {self.path}: {e.strerror}", file=sys.stderr)
            self.changed = False


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


_PAIRS: list[Pair] = []  # read by forked workers (inherited, never pickled)


def optimal_labels(pairs: list[Pair], time_limit: float = 10.0, workers: int | None = None,
                   caches: list[LabelCache | None] | None = None) -> tuple[list[LabelledPlan], dict]:
    """Every optimal action per step (see the module's doc), and counts: how many pairs were relabelled,
    how many of those had a teacher plan longer than the optimum, how many kept their teacher's labels, how
    many came from the caches. `caches`: one per pair (its data set's), or None."""
    global _PAIRS
    caches = caches or [None] * len(pairs)
    found: list[list[list[str]] | None] = [None] * len(pairs)
    todo = []
    for i, (p, cache) in enumerate(zip(pairs, caches)):
        hit, names = cache.get(p, time_limit) if cache is not None else (False, None)
        if hit:
            found[i] = names
        else:
            todo.append(i)
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    _PAIRS = pairs
    try:
        if workers == 1:
            searched = [_search(i, time_limit) for i in todo]
        else:
            with multiprocessing.get_context("fork").Pool(workers) as pool:
                searched = pool.starmap(_search, [(i, time_limit) for i in todo], chunksize=8)
    finally:
        _PAIRS = []
    for i, names in zip(todo, searched):
        found[i] = names
        if caches[i] is not None:
            caches[i].put(pairs[i], time_limit, names)
    for cache in {id(c): c for c in caches if c is not None}.values():
        cache.save()
    out, stats = [], {"pairs": len(pairs), "relabelled": 0, "teacher_longer": 0, "kept_teacher": 0,
                      "from_cache": len(pairs) - len(todo), "steps": 0, "optimal_actions_per_step": 0.0}
    for p, ids in zip(pairs, found):
        if ids is None:
            out.append(LabelledPlan(p.plan))
            stats["kept_teacher"] += 1
            continue
        labelled = _rebuild(p, ids)
        out.append(labelled)
        stats["relabelled"] += 1
        stats["teacher_longer"] += len(p.plan) > len(labelled.plan)
        stats["steps"] += len(labelled.plan)
        stats["optimal_actions_per_step"] += sum(len(c) for c in labelled.choices or [])
    stats["optimal_actions_per_step"] = round(stats["optimal_actions_per_step"] / max(1, stats["steps"]), 3)
    return out, stats


def _search(i: int, time_limit: float) -> list[list[str]] | None:
    """Every optimal choice per step of pair `i` (`name arg ...`), or None (timeout, unreachable goal)."""
    task = _PAIRS[i].task
    try:
        found = optimal_actions(task, time_limit=time_limit)
    except PlannerTimeout:
        return None
    except MemoryError:
        print(f"relational labels: pair {_PAIRS[i].id}: out of memory, teacher's labels kept", file=sys.stderr)
        return None
    finally:
        task.successor_cache_clear()
    if found is None:
        return None
    return [[" ".join((a.name, *a.args)) for a in good] for good in found[1]]


def _rebuild(pair: Pair, names: list[list[str]]) -> LabelledPlan:
    """Ground actions of `pair`'s task from their names (the first of each step is the plan's)."""
    task = pair.task
    choices = []
    for step in names:
        good = [task.find_action(n, tuple(args)) for n, *args in (x.split() for x in step)]
        if any(a is None for a in good):  # cannot happen for a cache that matched the problem's text
            raise TeriyakiError(f"{pair.id}: its optimal labels name an action its task does not have")
        choices.append(good)
    return LabelledPlan([c[0] for c in choices], choices)
