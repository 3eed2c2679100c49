"""Derived predicates (PDDL 2.2 axioms): ground rules and their evaluation after every action.

A derived atom is true in a state exactly when some rule derives it from the state's basic atoms and the
derived atoms of lower strata (the least fixpoint per stratum, negation only over lower strata: the
semantics of PDDL 2.2, Thiebaux, Hoffmann & Nebel 2005, and of Fast Downward). Derived atoms are bits of
the state like any other fluent atom, so preconditions, goals, the validator and the learned models read
them without knowing they are derived; `Task.apply` recomputes them after each action.

Evaluation is a work list per stratum: a rule is tried first only where it can hold (the mask closure: its watched
positive atom is true; the sparse closure: all its positive atoms are), and again when an atom its condition mentions
has just been derived (a rule is watched by the atoms of its condition).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from .actions import Condition
from .errors import PDDLError
from .grounding import GFALSE, GTRUE, Grounder, conjuncts, evaluate
from .lifted import And, Atom, DomainModel, Eq, Formula, Not, Or, Quantified


def strata(domain: DomainModel) -> dict[str, int]:
    """The stratum of each derived predicate: at least that of every derived predicate its rules use, and one more
    than that of every one they use under a negation. A cycle through a negation is a one-line PDDLError."""
    derived = {a.pred for a in domain.axioms}
    level = dict.fromkeys(derived, 0)
    edges = [(a.pred, q, negative) for a in domain.axioms for q, negative in _uses(a.body, False) if q in derived]
    for _ in range(len(derived) + 1):
        changed = False
        for p, q, negative in edges:
            need = level[q] + (1 if negative else 0)
            if level[p] < need:
                level[p], changed = need, True
        if not changed:
            return level
    raise PDDLError("derived predicates are not stratifiable (a cycle goes through a negation)", domain.file)


def _uses(f: Formula, negative: bool) -> list[tuple[str, bool]]:
    if isinstance(f, Atom):
        return [(f.pred, negative)]
    if isinstance(f, Eq):
        return []
    if isinstance(f, Not):
        return _uses(f.arg, not negative)
    if isinstance(f, Quantified):
        return _uses(f.body, negative)
    if isinstance(f, (And, Or)):
        return [u for x in f.args for u in _uses(x, negative)]
    return []


SPARSE_AFTER = 4096  # atoms beyond which rules keep atom lists, not bit masks (psr-large p35: 182,488 atoms)


class AxiomEvaluator:
    """The ground rules of a task's axioms, by stratum; `derive(state)` sets exactly the derived atoms that hold.

    A rule's condition is bit masks where the task has at most SPARSE_AFTER atoms (one AND per test), and lists of
    atom ids beyond: a mask costs as many bytes as the task has atoms / 8, so 300,000 rules over 182,488 atoms
    held ~7 GB as masks (psr-large p35), and a few MB as lists; the state is then read once into a set per
    evaluation."""

    def __init__(self, domain: DomainModel, grounder: Grounder, atom_id: Callable[[tuple[str, ...]], int],
                 atoms: list[tuple[str, ...]]) -> None:
        levels = strata(domain)
        ordered: dict[int, list[tuple[int, tuple]]] = {}
        derived = {a.pred for a in domain.axioms}
        # derived atoms the actions mention (true only where a rule derives them), and every rule's head
        heads = {i for i, atom in enumerate(atoms) if atom[0] in derived}
        for axiom in domain.axioms:
            seen: set[tuple[int, tuple]] = set()
            for variables, body_formula in rule_bodies(axiom.parameters, axiom.body):
                for b in grounder.bindings(variables, body_formula, {}):
                    body = grounder.ground(body_formula, b)
                    head = atom_id((axiom.pred, *(b[v] for v, _ in axiom.parameters)))
                    heads.add(head)
                    if body != GFALSE and (head, body) not in seen:
                        seen.add((head, body))
                        ordered.setdefault(levels[axiom.pred], []).append((head, body))
        # the atom table grows while rules are grounded (heads no action mentions): count what the rules name
        top = max([len(atoms), *(h + 1 for h in heads),
                   *(a + 1 for rules in ordered.values() for _, body in rules for a in _formula_atoms(body))])
        self.sparse = top > SPARSE_AFTER
        self.nbytes = (top + 7) // 8
        self.derived_mask = self._mask(sorted(heads))
        self.strata = [_Stratum(ordered[k], self.sparse) for k in sorted(ordered)]

    def rules(self) -> list[tuple[int, list[int], list[int], tuple | None]]:
        """Every ground rule as (derived atom, positive atoms, negated atoms, the rest of its condition or None),
        stratum by stratum (for the relaxed heuristics)."""
        return [r for st in self.strata for r in st.listed()]

    def derive(self, state: int) -> int:
        """`state` with its derived atoms recomputed from its basic atoms."""
        s = state & ~self.derived_mask
        if not self.sparse:
            for stratum in self.strata:
                s = stratum.close(s)
            return s
        import numpy as np  # noqa: PLC0415 (large tasks only; the CLI's cold start imports no numpy)

        size = max(self.nbytes, (s.bit_length() + 7) // 8)
        bits = np.unpackbits(np.frombuffer(s.to_bytes(size, "little"), dtype=np.uint8), bitorder="little")
        true = set(np.flatnonzero(bits).tolist())
        made: list[int] = []
        for stratum in self.strata:
            stratum.close_sparse(true, made, lambda: s | self._mask(made))
        return s | self._mask(made)

    def _mask(self, atoms: list[int]) -> int:
        if len(atoms) < 64 or not self.sparse:
            out = 0
            for a in atoms:
                out |= 1 << a
            return out
        import numpy as np  # noqa: PLC0415

        bits = np.zeros(self.nbytes * 8, dtype=np.uint8)
        bits[atoms] = 1
        return int.from_bytes(np.packbits(bits, bitorder="little").tobytes(), "little")


class _Stratum:
    """One stratum's rules: heads, conditions (Condition masks, or with `sparse` atom lists) and watchers."""

    def __init__(self, rules: list[tuple[int, tuple]], sparse: bool) -> None:
        self.head_ids = [h for h, _ in rules]
        self.heads = [1 << h for h in self.head_ids] if not sparse else []
        self.lists = [_literals(body) for _, body in rules]
        self.conds = [] if sparse else [Condition(body) for _, body in rules]
        self.watchers: dict[int, list[int]] = {}  # the mask closure: the rules each atom appears in
        self.unconditioned: list[int] = []  # both closures: the rules with no positive atom, tested in every state
        # The sparse closure: per rule the number of distinct positive atoms, the rules each positive atom and each
        # atom of a rule's other condition appear in.
        self.need: list[int] = []
        self.pos_watchers: dict[int, list[int]] = {}
        self.rest_watchers: dict[int, list[int]] = {}
        # The mask closure's first pass: each rule watches one positive atom (the one in the fewest rules), and only
        # the rules whose watched atom is true are tested.
        self.by_watch: dict[int, list[int]] = {}
        self.watch_mask = 0
        if not sparse:
            uses = Counter(a for pos, _, _ in self.lists for a in set(pos))
            for i, (pos, neg, rest) in enumerate(self.lists):
                for atom in [*pos, *neg, *_formula_atoms(rest)]:
                    self.watchers.setdefault(atom, []).append(i)
                if pos:
                    w = min(pos, key=uses.__getitem__)
                    self.by_watch.setdefault(w, []).append(i)
                    self.watch_mask |= 1 << w
                else:
                    self.unconditioned.append(i)
            self.lists = [(list(p), list(n), r) for p, n, r in self.lists]
            return
        self.need = [len(set(p)) for p, _, _ in self.lists]
        for i, (pos, _, rest) in enumerate(self.lists):
            for atom in set(pos):
                self.pos_watchers.setdefault(atom, []).append(i)
            for atom in set(_formula_atoms(rest)):
                self.rest_watchers.setdefault(atom, []).append(i)
        self.unconditioned = [i for i, n in enumerate(self.need) if n == 0]

    def listed(self) -> list[tuple[int, list[int], list[int], tuple | None]]:
        return [(h, list(p), list(n), r) for h, (p, n, r) in zip(self.head_ids, self.lists)]

    def close(self, s: int) -> int:
        """The stratum's fixpoint from `s`. A rule whose watched atom is false in `s` can only come to hold once that
        atom is derived here, and then it is tested as one of the atom's watchers. Why: testing all 264 rules in
        every state was 60 % of ff's time on philosophers p23 (on random walks, 27 of them watch a true atom)."""
        heads, conds, watchers, by_watch = self.heads, self.conds, self.watchers, self.by_watch
        todo = self.unconditioned.copy()
        hits = s & self.watch_mask
        while hits:
            low = hits & -hits
            todo.extend(by_watch[low.bit_length() - 1])
            hits ^= low
        while todo:
            i = todo.pop()
            bit = heads[i]
            if not s & bit and conds[i].holds(s):
                s |= bit
                todo.extend(watchers.get(bit.bit_length() - 1, ()))
        return s

    def close_sparse(self, true: set[int], made: list[int], state: Callable[[], int]) -> None:
        """The same fixpoint over a set of true atoms; derived heads go to `true` and `made`. `state()`: the state
        as an int, for the rare rule whose condition is not a conjunction of literals. Each rule counts its positive
        atoms not yet true (as FD's axiom evaluator does) and is tested only when that count reaches 0; its negated
        atoms are fixed by then (a lower stratum's or basic). Why: testing every rule in every state was 98 % of
        ff's time on psr-middle p45 (15,500 rule tests a state, 38 ms)."""
        heads, lists, pos_watchers, rest_watchers = self.head_ids, self.lists, self.pos_watchers, self.rest_watchers
        need = self.need.copy()
        todo = self.unconditioned.copy()
        for a in true:
            for i in pos_watchers.get(a, ()):
                need[i] -= 1
                if not need[i]:
                    todo.append(i)
        while todo:
            i = todo.pop()
            h = heads[i]
            if h in true:
                continue
            _, neg, rest = lists[i]
            if any(a in true for a in neg) or (rest is not None and not evaluate(rest, state())):
                continue
            true.add(h)
            made.append(h)
            for j in pos_watchers.get(h, ()):
                need[j] -= 1
                if not need[j]:
                    todo.append(j)
            for j in rest_watchers.get(h, ()):
                if not need[j]:
                    todo.append(j)  # its other condition reads h: test it again


def _literals(g: tuple) -> tuple[tuple[int, ...], tuple[int, ...], tuple | None]:
    """A ground formula as (positive atom ids, negated atom ids, the rest as a formula or None)."""
    pos, neg, rest = [], [], []
    for c in (g[1] if g[0] == "and" else (g,)) if g != GTRUE else ():
        if c[0] == "atom":
            pos.append(c[1])
        elif c[0] == "not" and c[1][0] == "atom":
            neg.append(c[1][1])
        else:
            rest.append(c)
    return tuple(pos), tuple(neg), ("and", tuple(rest)) if rest else None


def _formula_atoms(g: tuple | None) -> list[int]:
    """The atoms a ground formula reads."""
    out, stack = [], [g] if g is not None else []
    while stack:
        x = stack.pop()
        if x[0] == "atom":
            out.append(x[1])
        elif x[0] == "not":
            stack.append(x[1])
        elif x[0] in ("and", "or"):
            stack.extend(x[1])
    return out


MAX_RULE_BODIES = 64  # rule bodies per axiom from splitting disjunctions; beyond, the rest stays a formula


def rule_bodies(parameters: tuple[tuple[str, str], ...], body: Formula) -> list[tuple[tuple[tuple[str, str], ...],
                                                                                     Formula]]:
    """An axiom as simple rules: `head(x) <- exists y: B(x, y)` becomes `head(x) <- B(x, y)` over x and y, and
    `head <- A and (B or C)` the two rules `head <- A and B`, `head <- A and C` (a derived atom holds where any of
    its rules' bodies does). The grounder then joins each body's static atoms instead of expanding quantifiers over
    every object (optical-telegraphs p31: 53.8 s -> 3.7 s to ground). A variable name already in use stays
    quantified; past MAX_RULE_BODIES, disjunctions stay formulas."""
    out: list[tuple[tuple[tuple[str, str], ...], Formula]] = []
    todo = [(list(parameters), list(conjuncts(body)), [])]
    while todo:
        variables, queue, kept = todo.pop()
        while queue:
            c = queue.pop(0)
            names = {v for v, _ in variables}
            if isinstance(c, Quantified) and not c.universal and not names & {v for v, _ in c.variables}:
                variables = variables + list(c.variables)
                queue.extend(conjuncts(c.body))
            elif isinstance(c, Or) and len(out) + len(todo) + len(c.args) <= MAX_RULE_BODIES:
                for d in c.args[1:]:
                    todo.append((list(variables), queue + conjuncts(d), list(kept)))
                queue.extend(conjuncts(c.args[0]))
            else:
                kept.append(c)
        out.append((tuple(variables), And(tuple(kept)) if len(kept) != 1 else kept[0]))
    return out
