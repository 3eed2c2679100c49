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
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from ..pddl import Task, TeriyakiError, load_domain, load_problem
from ..pddl.grounding import conjuncts
from ..pddl.lifted import Atom, Not, ProblemModel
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


MAX_GOAL_KIND_FACTOR = 6.0  # the goal kinds' growth at most, where they are a small part of the objects


def goal_kind_factor(domain_file: str | Path, example_file: str | Path, objects: float) -> float:
    """The `scale` (how many times the kinds the goal is about grow) that gives the example `objects` times its
    objects, at least `objects` and at most `MAX_GOAL_KIND_FACTOR` times: gripper's goal is about 2 of its 7 objects,
    so 3x its objects is 8x its balls, capped at 6x (12 balls, 17 objects)."""
    grows, total = _goal_kind_counts(str(domain_file), str(example_file))
    if grows == 0 or objects <= 1:
        return objects
    return max(objects, min(MAX_GOAL_KIND_FACTOR, (objects * total - (total - grows)) / grows))


@functools.lru_cache(maxsize=64)  # asked by every settings key the pipeline writes; each asking grounds the example
def _goal_kind_counts(domain_file: str, example_file: str) -> tuple[int, int]:
    domain = load_domain(domain_file)
    task = Task(domain, load_problem(example_file, domain))
    return sum(len(v) for v in _goal_kinds(task).values()), len(task.problem.objects)


def _goal_kinds(task: Task) -> dict[str, list[str]]:
    """The kinds a task grows in: the narrowest kinds (those holding no other kind) of the objects its goal is
    about, the first arguments of its goal atoms (gripper: balls, not rooms or grippers; logistics: packages;
    blocksworld: blocks), or every declared type where the goal names no object (goldminer: `(holds-gold)`).
    Measured: scaling every kind of gripper (4 rooms, 4 grippers) taught a worse policy."""
    about = {atom[1] for atom, _ in _goal_literals(task) if len(atom) > 1}
    kinds = _kinds(task)
    leaves = {k: v for k, v in kinds.items() if not any(set(w) < set(v) for w in kinds.values())}
    if not about & {o for v in leaves.values() for o in v}:  # `(holds-gold)`: the goal names no object, all grow
        by_type: dict[str, list[str]] = {}
        for obj, typ in task.problem.objects.items():
            by_type.setdefault(typ, []).append(obj)
        return by_type
    return {k: v for k, v in leaves.items() if about & set(v)}


def _goal_shapes(task: Task, positive: bool = True) -> dict[str, set[str]]:
    """Goal predicate -> the objects of the narrowest kinds its first argument (what the goal is about) has in the
    example's goal literals of that polarity: logistics asks where packages are, so `at` over a truck is no goal
    atom for its tasks."""
    kinds = [set(v) for v in _kinds(task).values()]
    shapes: dict[str, set[str]] = {}
    for atom, polarity in _goal_literals(task):
        if polarity != positive:
            continue
        args = atom[1:]
        mine = [k for k in kinds if args and args[0] in k]
        narrowest = [k for k in mine if not any(w < k for w in mine)]
        shapes.setdefault(atom[0], set()).update(set(args[:1]), *narrowest)  # a constant: itself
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
    """`generate(n, seed)` -> n distinct problem texts from random walks over `example`'s task.

    A goal is a set of literals of the example goal's shape: positive atoms true after the walk, and, where the example
    asks for atoms to be false (`(not (on light1))`), negated atoms false after it, negative ones in the example's
    share. Literals the walk changed (not so at the new initial state) come first; at least as many as in the example
    must have changed, else the goal walk goes on (up to `EXTEND` times its drawn length) and, failing that, the pair
    that changed most of `ATTEMPTS` is kept: where the example's goal is mostly true at its start, a short walk changes
    one atom and the task is a few steps from its goal where the user's is many."""

    EXTEND = 4
    ATTEMPTS = 4  # walk pairs per task at most, where fewer goal literals than the example's changed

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
        literals = _goal_literals(task)
        if not literals:
            raise TeriyakiError(f"{example_file}: the goal has no literal (an atom or a negated atom) to draw new "
                                "goals from")
        if settings.goal_size is not None and settings.goal_size < 1:
            raise TeriyakiError(f"--goal-size {settings.goal_size}: expected at least 1")
        self.goal_size = settings.goal_size or max(1, round(settings.scale * len(literals)))
        negative = sum(1 for _, positive in literals if not positive)
        self.negative_share = negative / len(literals)
        index = {a: i for i, a in enumerate(task.atoms)}
        fresh = sum(1 for atom, positive in literals if (task.init >> index[atom] & 1 if atom in index else 0)
                    != positive)
        # the example's share of goal literals not yet true at its start, at least one
        self.fresh_target = max(1, round(self.goal_size * fresh / len(literals)))
        if not task.applicable_actions(task.init):
            raise TeriyakiError(f"{example_file}: no action is applicable in the initial state, so a random walk "
                                "cannot move: give an example task whose initial state is not stuck")
        self.fluent = [i for i, a in enumerate(task.atoms) if a[0] not in task.derived_predicates]
        shapes = {True: _goal_shapes(task, True), False: _goal_shapes(task, False)}
        self.candidates = {polarity: [i for i, a in enumerate(task.atoms) if a[0] in shapes[polarity]
                                      and _fits(a, shapes[polarity])] for polarity in (True, False)}
        self.goal_predicates = sorted({a[0] for a, _ in literals})
        self._head = _problem_head(task)

    def generate(self, n: int, seed: int) -> list[str]:
        return distinct_texts(n, lambda k, found: self._one(random.Random(f"{seed}:{k}"), found + 1),
                              MAX_TRIES_PER_TASK, lambda found: (
                                  f"{self.example}: {MAX_TRIES_PER_TASK} walks in a row gave no new task after "
                                  f"{found} of {n}: the reachable states are too few (or the walks too short) for "
                                  "that many distinct tasks; ask for fewer or widen --goal-steps"))

    def generate_some(self, n: int, seed: int) -> list[str]:
        """Up to `n` distinct texts: those found before `MAX_TRIES_PER_TASK` walks in a row gave nothing new (a small
        example's reachable states hold few distinct tasks)."""
        out: dict[str, str] = {}  # key -> text (a task drawn twice is named by its count: texts differ, keys not)

        def draw(k: int, found: int) -> tuple[str, str] | None:
            made = self._one(random.Random(f"{seed}:{k}"), found + 1)
            if made is not None:
                out.setdefault(*made)
            return made

        try:
            distinct_texts(n, draw, MAX_TRIES_PER_TASK, str)
        except TeriyakiError:
            pass
        return list(out.values())

    def example_goal(self, n: int, seed: int) -> list[str]:
        """Up to `n` distinct tasks with the example's own goal (its literals) from initial states a walk of
        `goal_steps` away from its start (`_walk_away`: undoing goal literals where it can): the user's task from
        elsewhere, as hard as the example's or harder. Not solvable by construction where actions cannot be undone
        (the walk may have spent what the goal needs): the caller checks them (the pipeline keeps those its teacher
        solves). None at all where the example's goal is more than a conjunction of literals."""
        literals = _goal_literals(self.task)
        if len(literals) != len(conjuncts(self.task.problem.goal)):
            return []
        out: dict[str, str] = {}

        def draw(k: int, found: int) -> tuple[str, str] | None:
            rng = random.Random(f"{seed}:example-goal:{k}")
            start = _walk_away(self.task, self.task.init, rng.randint(*self.settings.goal_steps), rng)
            if self.task.is_goal(start):
                return None
            init = [i for i in self.fluent if start >> i & 1]
            key = hashlib.sha256(repr((init, "example goal")).encode()).hexdigest()
            text = self._head.format(name=f"goal-{found + 1}-{key[:8]}") + _init_and_goal(
                self.task, [self.task.atoms[i] for i in init], literals)
            out.setdefault(key, text)
            return key, text

        try:
            distinct_texts(n, draw, MAX_TRIES_PER_TASK, str)
        except TeriyakiError:
            pass
        return list(out.values())

    def _one(self, rng: random.Random, number: int) -> tuple[str, str] | None:
        """(canonical key, problem text) of one walk pair, or None where the goal would already hold."""
        s, task = self.settings, self.task
        best = None
        for _ in range(self.ATTEMPTS):  # the walk pair that changed most goal literals, up to the example's count
            start = _walk(task, task.init, rng.randint(*s.init_steps), rng)
            steps = rng.randint(*s.goal_steps)
            end, walked = _walk(task, start, steps, rng), steps
            while len(self._fresh(start, end)) < self.fresh_target and walked < self.EXTEND * max(steps, 1):
                end = _walk(task, end, max(1, steps // 2), rng)
                walked += max(1, steps // 2)
            if best is None or len(self._fresh(start, end)) > len(self._fresh(*best)):
                best = start, end
            if len(self._fresh(*best)) >= self.fresh_target:
                break
        start, end = best
        fresh = self._fresh(start, end)
        if not fresh:
            return None
        kept = [(i, True) for i in self.candidates[True] if end >> i & 1 and start >> i & 1]
        kept += [(i, False) for i in self.candidates[False] if not end >> i & 1 and not start >> i & 1]
        chosen = self._pick(fresh, rng, self.goal_size)  # changed literals first: the walk's work is the task
        goal = sorted(chosen + self._pick(kept, rng, self.goal_size - len(chosen)))
        init = [i for i in self.fluent if start >> i & 1]
        key = hashlib.sha256(repr((init, goal)).encode()).hexdigest()
        atoms = task.atoms
        text = self._head.format(name=f"walk-{number}-{key[:8]}") + _init_and_goal(
            task, [atoms[i] for i in init], [(atoms[i], positive) for i, positive in goal])
        return key, text

    def _fresh(self, start: int, end: int) -> list[tuple[int, bool]]:
        """Goal literals true at `end` and not at `start`."""
        out = [(i, True) for i in self.candidates[True] if end >> i & 1 and not start >> i & 1]
        return out + [(i, False) for i in self.candidates[False] if start >> i & 1 and not end >> i & 1]

    def _pick(self, literals: list[tuple[int, bool]], rng: random.Random, k: int) -> list[tuple[int, bool]]:
        """Up to `k` of `literals` at random, negative ones in the example's share where both kinds are there."""
        pos = [x for x in literals if x[1]]
        neg = [x for x in literals if not x[1]]
        rng.shuffle(pos)
        rng.shuffle(neg)
        want_neg = round(k * self.negative_share) if pos and neg else k
        picked = neg[:want_neg] + pos[:k]
        return (picked + neg[want_neg:])[:k]


GROWTH_ROUNDS = 3  # times a too small example's goal kinds are doubled before taking the tasks that exist


def generate_growing(domain_file: str | Path, example_file: str | Path, settings: WalkSettings, n: int, seed: int,
                     say: Callable[[str], None] = print) -> list[str]:
    """`n` distinct tasks from `example_file` (fewer only where growing did not make them): where its reachable
    states hold fewer, the kinds its goal is about are doubled (`resized`: three discs, one fridge) up to
    `GROWTH_ROUNDS` times, each time said in one line, and the tasks of every size are kept."""
    texts: list[str] = []
    scale = settings.scale
    for growth in range(GROWTH_ROUNDS + 1):
        made = WalkGenerator(domain_file, example_file, replace(settings, scale=scale)).generate_some(
            n - len(texts), seed)
        texts += [t for t in made if t not in texts]
        if len(texts) >= n:
            break
        if growth == GROWTH_ROUNDS:
            say(f"{example_file}: {len(texts)} distinct tasks of {n} asked for, up to {scale:g}x its objects; "
                "going on with those")
            break
        say(f"{example_file}: {len(texts)} distinct tasks of {n} at {scale:g}x its objects; adding objects "
            f"({2 * scale:g}x the kinds its goal is about) for the rest")
        scale *= 2
    return texts


def _goal_literals(task: Task) -> list[tuple[tuple[str, ...], bool]]:
    """The example goal's top-level literals as (atom, positive)."""
    out = []
    for c in conjuncts(task.problem.goal):
        if isinstance(c, Not) and isinstance(c.arg, Atom):
            out.append(((c.arg.pred, *c.arg.args), False))
        elif isinstance(c, Atom):
            out.append(((c.pred, *c.args), True))
    return out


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


def _walk_away(task: Task, state: int, steps: int, rng: random.Random) -> int:
    """A walk like `_walk` that moves, among the successors not visited yet, to one with the fewest goal literals
    true (ties at random): measured on untuned domains, plain walks from the example's start reached states nearer
    its goal (tsp: the walk visits cities; median teacher cost 1 against the example's 3; tyreworld 13 against 19)."""
    goal = task.goal
    visited = {state}
    for _ in range(steps):
        successors = [t for _, t in task.successors(state)]
        if not successors:
            break
        fresh = [t for t in successors if t not in visited] or successors
        true = [(t & goal.pos).bit_count() + (goal.neg & ~t).bit_count() for t in fresh]
        fewest = min(true)
        state = rng.choice([t for t, n in zip(fresh, true) if n == fewest])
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


def _init_and_goal(task: Task, fluents: list[tuple[str, ...]], goal: list[tuple[tuple[str, ...], bool]]) -> str:
    """`:init` (the example's static facts and function values, the walk's fluent facts), `:goal`, `:metric`."""
    lines = [_fact(f) for f in sorted(task.static_facts)] + [_fact(f) for f in fluents]
    lines += [f"(= {_fact(f)} {v:g})" for f, v in task.problem.functions.items()]
    init = "\n".join("    " + x for x in lines)
    goals = "\n".join("      " + (_fact(g) if positive else f"(not {_fact(g)})") for g, positive in goal)
    metric = "  (:metric minimize (total-cost))\n" if task.metric else ""
    return f"  (:init\n{init})\n  (:goal (and\n{goals}))\n{metric})\n"
