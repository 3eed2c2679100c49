"""A problem generator for any domain, from one example task: random walks in the task's own state space.

Why: the paper's pipeline, Plansformer and the field's pddl-generators all need a generator written per domain;
a user of a new domain has a domain file and one example. Every state a walk reaches from the example's initial
state is a state the domain's actions can produce, so

- a new task's initial state is a state reached by a walk of `init_steps` from the example's initial state;
- its goal is a set of atoms true together in a state reached by a further walk of `goal_steps`, of the example's
  goal's shape (its predicates over the same kinds of objects: packages' places in logistics, not trucks'), as
  many as the example's goal has (at least one not already true),

and every task generated is solvable by construction (the second walk is a plan) and reads like the user's tasks
(same objects, static facts, action costs and metric). Where the user asks, the example is resized first (more or
fewer objects of a type, `resized`), so a model trained on its tasks meets other sizes. Walks prefer states not
visited yet, so they go somewhere rather than back and forth; their lengths are drawn per task from the ranges
given, which spreads difficulty.
Tasks are distinct (a canonical hash of their initial state and goal), deterministic for `seed` and prefix-stable
(task i depends only on the seed and on the tasks before it): the contract of `family.Generator`.
"""

from __future__ import annotations

import functools
import hashlib
import random
from dataclasses import dataclass, replace
from pathlib import Path

from ..pddl import Task, TeriyakiError, load_domain, load_problem
from ..pddl.grounding import conjuncts
from ..pddl.lifted import Atom, ProblemModel
from .family import distinct_texts

MAX_TRIES_PER_TASK = 50  # walks per wanted task before giving up (duplicates, goals already true)


@dataclass(frozen=True)
class WalkSettings:
    """Walk lengths (inclusive ranges, in actions), the goal's size (None: the example's) and the objects: `scale`
    multiplies the example's count of the kinds its goal is about (`_goal_kinds`), `objects` sets a kind's count
    (see `resized`)."""

    init_steps: tuple[int, int] = (0, 30)
    goal_steps: tuple[int, int] = (3, 40)
    goal_size: int | None = None
    scale: float = 1.0
    objects: tuple[tuple[str, int], ...] = ()


def resized(task: Task, counts: dict[str, int], rng: random.Random) -> ProblemModel:
    """The example with `counts[kind]` objects of each kind, a kind being a declared type or a unary static
    predicate (`ball` in untyped gripper). More by cloning the kind's objects in turn, fewer by dropping the last
    ones with every fact naming them. A clone gets its original's static facts (a new room has its doors) and its
    fluent facts except where the fact, read as a function of its other arguments, has one value at the clone's
    position in every state seen on random walks: a new room gets no robot and no balls (`at-robby`, `at ?b
    ?room` are functions), a new ball lies where its original lies (many balls share a room), a new gripper is
    free. The walks then run in the resized task's own state space, so its tasks are still solvable by
    construction."""
    problem = task.problem
    functional = _functional_positions(task, rng)
    objects = dict(problem.objects)
    init, functions = set(problem.init), dict(problem.functions)
    kinds = _kinds(task)
    for kind, want in counts.items():
        mine = kinds.get(kind, [])
        if not mine:
            raise TeriyakiError(f"{problem.file or 'example'}: no objects of kind {kind!r} to resize (kinds: "
                                f"{', '.join(sorted(kinds))})")
        if want < 1:
            raise TeriyakiError(f"--objects {kind}={want}: expected at least 1")
        for gone in mine[want:]:
            del objects[gone]
            init = {a for a in init if gone not in a.args}
            functions = {k: v for k, v in functions.items() if gone not in k[1:]}
        for k in range(want - len(mine)):
            source, clone = mine[k % len(mine)], _fresh(f"{kind}-{k + 1}", objects)
            objects[clone] = problem.objects[source]
            for a in problem.init:
                if source in a.args and (a.pred in task.static_predicates or not any(
                        (a.pred, i) in functional for i, x in enumerate(a.args) if x == source)):
                    init.add(Atom(a.pred, tuple(clone if x == source else x for x in a.args)))
            functions |= {(f[0], *(clone if x == source else x for x in f[1:])): v
                          for f, v in problem.functions.items() if source in f[1:]}
    return replace(problem, objects=objects, init=frozenset(init), functions=functions)


def _goal_kinds(task: Task) -> dict[str, list[str]]:
    """The kinds a task grows in: the narrowest kinds (those holding no other kind) of the objects its goal is
    about, the first arguments of its goal atoms (gripper: balls, not rooms or grippers; logistics: packages;
    blocksworld: blocks). Measured: scaling every kind of gripper (4 rooms, 4 grippers) taught a worse policy."""
    about = {c.args[0] for c in conjuncts(task.problem.goal) if isinstance(c, Atom) and c.args}
    kinds = _kinds(task)
    leaves = {k: v for k, v in kinds.items() if not any(set(w) < set(v) for w in kinds.values())}
    return {k: v for k, v in leaves.items() if about & set(v)}


def single_goal_kinds(domain_file: str | Path, example_file: str | Path) -> list[str]:
    """The kinds the example's goal is about (`_goal_kinds`) of which it has a single object (zenotravel's p01: one
    plane): its tasks never show the policy a choice between two of them."""
    return list(_single_goal_kinds(str(domain_file), str(example_file)))


@functools.lru_cache(maxsize=16)  # the pipeline asks once per settings key it writes; each asking grounds the example
def _single_goal_kinds(domain_file: str, example_file: str) -> tuple[str, ...]:
    domain = load_domain(domain_file)
    kinds = _goal_kinds(Task(domain, load_problem(example_file, domain)))
    return tuple(sorted(k for k, v in kinds.items() if len(v) == 1))


def _goal_shapes(task: Task) -> dict[str, set[str]]:
    """Goal predicate -> the objects of the narrowest kinds its first argument (what the goal is about) has in the
    example's goal: logistics asks where packages are, so `at` over a truck is no goal atom for its tasks."""
    kinds = [set(v) for v in _kinds(task).values()]
    shapes: dict[str, set[str]] = {}
    for atom in conjuncts(task.problem.goal):
        if isinstance(atom, Atom):
            mine = [k for k in kinds if atom.args and atom.args[0] in k]
            narrowest = [k for k in mine if not any(w < k for w in mine)]
            shapes.setdefault(atom.pred, set()).update(set(atom.args[:1]), *narrowest)  # a constant: itself
    return shapes


def _fits(atom: tuple[str, ...], shapes: dict[str, set[str]]) -> bool:
    return len(atom) == 1 or atom[1] in shapes.get(atom[0], ())


def _kinds(task: Task) -> dict[str, list[str]]:
    """Kind -> the example's objects of that kind, in order: by declared type, and by unary static predicate."""
    out: dict[str, list[str]] = {}
    for obj, typ in task.problem.objects.items():
        out.setdefault(typ, []).append(obj)
    for fact in sorted(task.static_facts):
        if len(fact) == 2 and fact[1] in task.problem.objects:
            out.setdefault(fact[0], []).append(fact[1])
    return out


def _functional_positions(task: Task, rng: random.Random, walks: int = 40, steps: int = 40) -> set[tuple[str, int]]:
    """(fluent predicate, position) pairs where, in every state seen on random walks from the example's initial
    state, the atoms that agree on the other arguments have at most one value at that position."""
    states = {task.init}
    for _ in range(walks):
        s = task.init
        for _ in range(steps):
            successors = [t for _, t in task.successors(s)]
            if not successors:
                break
            s = rng.choice(successors)
            states.add(s)
    candidates = {(a[0], i) for a in task.atoms for i in range(1, len(a))}
    for s in states:
        seen: set[tuple] = set()
        for f in task.facts(s):
            for i in range(1, len(f)):
                if (f[0], i) in candidates:
                    key = (f[0], i, f[1:i] + f[i + 1:])
                    if key in seen:
                        candidates.discard((f[0], i))
                    seen.add(key)
    return {(p, i - 1) for p, i in candidates}  # positions among the arguments (0-based)


def parse_objects(items: list[str]) -> tuple[tuple[str, int], ...]:
    """`TYPE=N` items (--objects) -> ((type, n), ...) (one-line error otherwise)."""
    out = []
    for item in items:
        typ, sep, n = item.partition("=")
        if not sep or not typ or not n.isdigit():
            raise TeriyakiError(f"--objects {item!r}: expected TYPE=N (N objects of that type)")
        out.append((typ.lower(), int(n)))
    return tuple(out)


def _fresh(name: str, taken: dict[str, str]) -> str:
    out, k = name, 1
    while out in taken:
        k += 1
        out = f"{name}-{k}"
    return out


def parse_range(text: str, what: str) -> tuple[int, int]:
    """`A:B` or `N` -> (A, B), non-negative, A <= B (one-line error otherwise)."""
    lo, sep, hi = text.partition(":")
    try:
        pair = (int(lo), int(hi if sep else lo))
    except ValueError:
        raise TeriyakiError(f"{what} {text!r}: expected N or MIN:MAX (whole numbers of steps)") from None
    if pair[0] < 0 or pair[0] > pair[1]:
        raise TeriyakiError(f"{what} {text!r}: expected 0 <= MIN <= MAX")
    return pair


class WalkGenerator:
    """`generate(n, seed)` -> n distinct problem texts from random walks over `example`'s task."""

    def __init__(self, domain_file: str | Path, example_file: str | Path,
                 settings: WalkSettings = WalkSettings()) -> None:
        domain = load_domain(domain_file)
        task = Task(domain, load_problem(example_file, domain))
        counts = dict(settings.objects)
        if settings.scale != 1.0:
            counts = {k: max(1, round(settings.scale * len(v))) for k, v in _goal_kinds(task).items()} | counts
        if counts:
            task = Task(domain, resized(task, counts, random.Random(0)))
        self.task = task
        self.example = str(example_file)
        self.settings = settings
        goal_atoms = [c for c in conjuncts(task.problem.goal) if isinstance(c, Atom)]
        self.goal_predicates = sorted({a.pred for a in goal_atoms})
        if not self.goal_predicates:
            raise TeriyakiError(f"{example_file}: the goal has no positive atom to draw new goals from")
        self.goal_size = settings.goal_size or max(1, round(settings.scale * len(goal_atoms)))
        if settings.goal_size is not None and settings.goal_size < 1:
            raise TeriyakiError(f"--goal-size {settings.goal_size}: expected at least 1")
        if not task.applicable_actions(task.init):
            raise TeriyakiError(f"{example_file}: no action is applicable in the initial state, so a random walk "
                                "cannot move: give an example task whose initial state is not stuck")
        self.fluent = [i for i, a in enumerate(task.atoms) if a[0] not in task.derived_predicates]
        shapes = _goal_shapes(task)
        self.goal_candidates = [i for i, a in enumerate(task.atoms) if a[0] in self.goal_predicates
                                  and _fits(a, shapes)]
        self._head = _problem_head(task)

    def generate(self, n: int, seed: int) -> list[str]:
        return distinct_texts(n, lambda k, found: self._one(random.Random(f"{seed}:{k}"), found + 1),
                              MAX_TRIES_PER_TASK, lambda found: (
                                  f"{self.example}: {MAX_TRIES_PER_TASK} walks in a row gave no new task after "
                                  f"{found} of {n}: the reachable states are too few (or the walks too short) for "
                                  "that many distinct tasks; ask for fewer or widen --goal-steps"))

    def _one(self, rng: random.Random, number: int) -> tuple[str, str] | None:
        """(canonical key, problem text) of one walk pair, or None where the goal would already hold."""
        s = self.settings
        start = _walk(self.task, self.task.init, rng.randint(*s.init_steps), rng)
        end = _walk(self.task, start, rng.randint(*s.goal_steps), rng)
        fresh = [i for i in self.goal_candidates if end >> i & 1 and not start >> i & 1]
        if not fresh:
            return None
        kept = [i for i in self.goal_candidates if end >> i & 1 and start >> i & 1]
        rng.shuffle(fresh)
        rng.shuffle(kept)
        goal = sorted((fresh + kept)[:self.goal_size])
        init = [i for i in self.fluent if start >> i & 1]
        key = hashlib.sha256(repr((init, goal)).encode()).hexdigest()
        atoms = self.task.atoms
        text = self._head.format(name=f"walk-{number}-{key[:8]}") + _init_and_goal(
            self.task, [atoms[i] for i in init], [atoms[i] for i in goal])
        return key, text


def _walk(task: Task, state: int, steps: int, rng: random.Random) -> int:
    """The state after up to `steps` random actions from `state`, preferring successors not visited on this walk
    (stops early where no action applies)."""
    visited = {state}
    for _ in range(steps):
        successors = [t for _, t in task.successors(state)]
        if not successors:
            break
        new = [t for t in successors if t not in visited]
        state = rng.choice(new or successors)
        visited.add(state)
    return state


def _fact(atom: tuple[str, ...]) -> str:
    return f"({' '.join(atom)})"


def _problem_head(task: Task) -> str:
    """`(define (problem {name}) (:domain ...) (:objects ...)` of the example, `{name}` left to fill."""
    by_type: dict[str, list[str]] = {}
    for obj, typ in task.problem.objects.items():
        by_type.setdefault(typ, []).append(obj)
    objects = "\n".join(f"    {' '.join(objs)} - {typ}" for typ, objs in by_type.items())
    return "(define (problem {name})\n" + f"  (:domain {task.domain.name})\n  (:objects\n{objects})\n"


def _init_and_goal(task: Task, fluents: list[tuple[str, ...]], goal: list[tuple[str, ...]]) -> str:
    """`:init` (the example's static facts and function values, the walk's fluent facts), `:goal`, `:metric`."""
    lines = [_fact(f) for f in sorted(task.static_facts)] + [_fact(f) for f in fluents]
    lines += [f"(= {_fact(f)} {v:g})" for f, v in task.problem.functions.items()]
    init = "\n".join("    " + x for x in lines)
    goals = "\n".join("      " + _fact(g) for g in goal)
    metric = "  (:metric minimize (total-cost))\n" if task.metric else ""
    return f"  (:init\n{init})\n  (:goal (and\n{goals}))\n{metric})\n"
