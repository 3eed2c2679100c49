"""The fluent atoms that the delete relaxation can reach from the initial state, found on the lifted task.

Why: static-atom joins prune bindings that can never hold, but not those whose fluent preconditions can never
become true. Caldera (IPC 2018) has an action of 8 parameters with 1,058,508 statically possible bindings, of
which Fast Downward's translator keeps the relaxed-reachable few: it grounds the task to 1,030 operators in 0.8 s
where a static join alone gave 292,756 actions in 52 s. Every add effect (and every axiom) is a Datalog rule,
    head atom <- the positive atoms of the precondition and of the effect's condition,
evaluated semi-naively (a rule is joined again only through an atom derived in the last round) to the
fixpoint, each rule first projected onto what its head needs (`_project`), then split into rules of two atoms
(`_split`) compiled per trigger atom (`_Trigger`), as FD's translator evaluates its rules; negative and non-conjunctive
conditions are ignored, so the set over-approximates the reachable atoms,
as the relaxation does. The grounder then keeps only bindings whose positive fluent preconditions are in it.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Callable, Iterator

from .grounding import StaticIndex, conjuncts
from .lifted import Atom, DomainModel, Eq, Formula, Or

Fact = tuple[str, ...]


class GrowingIndex(StaticIndex):
    """A StaticIndex that facts can be added to, its lookup tables kept up to date."""

    def __init__(self, facts: set[Fact]) -> None:
        super().__init__(set(facts))
        self._tables_of: dict[str, list[tuple[tuple[int, ...], dict]]] = defaultdict(list)

    def lookup(self, pred: str, positions: tuple[int, ...], values: tuple[str, ...]) -> list[tuple[str, ...]]:
        """The argument tuples of `pred` facts with `values` at `positions`."""
        return self.table(pred, positions).get(values, ())

    def table(self, pred: str, positions: tuple[int, ...]) -> dict[tuple[str, ...], list[tuple[str, ...]]]:
        """The `pred` facts by their values at `positions`, kept up to date as facts are added."""
        table = self._cache.get((pred, positions))
        if table is None:
            self.match(pred, tuple((p, "") for p in positions))  # builds the table
            table = self._cache[(pred, positions)]
            self._tables_of[pred].append((positions, table))
        return table

    def fanout(self, pred: str, positions: tuple[int, ...]) -> float:
        """The mean number of `pred` facts per value of the arguments at `positions` (all of them when none)."""
        facts = self._by_pred.get(pred, ())
        if not facts:
            return 0.0
        if len(positions) == len(facts[0]):
            return 0.5  # a test, not an enumeration: before any atom that can bind a variable
        if not positions:
            return float(len(facts))
        self.lookup(pred, positions, ("",) * len(positions))  # builds the table
        return len(facts) / len(self._cache[(pred, positions)])

    def add(self, fact: Fact) -> None:
        self.facts.add(fact)
        args = fact[1:]
        self._by_pred[fact[0]].append(args)
        for positions, table in self._tables_of.get(fact[0], ()):
            table[tuple(args[p] for p in positions)].append(args)


class _Rule:
    """heads <- body (positive atoms), over typed variables; join plans compiled per atom bound first (the
    reachability rules have one head, the grounder's joins none)."""

    __slots__ = ("variables", "body", "heads", "plans")

    def __init__(self, variables: tuple[tuple[str, str], ...], body: tuple[Atom, ...], heads: list[Atom]) -> None:
        self.variables, self.body, self.heads = variables, body, heads
        self.plans: dict[int, list] = {}

    def plan(self, first: int, bound: frozenset[str] = frozenset(), fanout: Callable | None = None) -> list:
        """The join order for the body without atom `first` (-1: the whole body), its variables (and `bound`) bound
        first: at each step the atom with the most arguments known, or with `fanout(pred, known positions)` the
        one with the fewest facts expected per binding; per step (pred, known positions, their terms, new variables
        by position)."""
        cached = self.plans.get(first)
        if cached is not None:
            return cached
        bound = set(bound) | ({x for x in self.body[first].args if x.startswith("?")} if first >= 0 else set())
        head_vars = {x for h in self.heads for x in h.args if x.startswith("?")}
        settled = [head_vars <= bound]  # settled[k]: the head is known once steps before k have bound their variables
        rest = [a for i, a in enumerate(self.body) if i != first]
        steps = []
        while rest:
            if fanout is None:
                best = max(rest, key=lambda a: sum(1 for x in a.args if x in bound or not x.startswith("?")))
            else:
                best = min(rest, key=lambda a: fanout(a.pred, tuple(
                    i for i, x in enumerate(a.args) if x in bound or not x.startswith("?"))))
            rest.remove(best)
            known = tuple(i for i, x in enumerate(best.args) if x in bound or not x.startswith("?"))
            fresh = tuple((i, x) for i, x in enumerate(best.args) if i not in known)
            steps.append((best.pred, known, tuple(best.args[i] for i in known), fresh))
            bound.update(x for _, x in fresh)
            settled.append(head_vars <= bound)
        free = tuple(v for v, _ in self.variables if v not in bound)
        self.plans[first] = plan = [steps, free, settled]
        return plan


def _positive(f: Formula) -> tuple[Atom, ...]:
    return tuple(c for c in conjuncts(f) if isinstance(c, Atom))


def rules(domain: DomainModel, objects_of_type: dict[str, list[str]],
          unary: dict[str, set[str]] | None = None) -> list[_Rule]:
    """The rules of every add effect and axiom, one per head, static unary atoms made types (`_unary_as_types`,
    which adds those types to `objects_of_type`), each projected (`_project`); rules left with the same
    variables and body merged (a join stops once all its heads are known to hold). A precondition's top-level
    disjunction gives one body per disjunct, its equalities substituted (as FD splits actions into disjuncts):
    folding's second pass moves a node only to a neighbouring cell, not to every free one."""
    merged: dict[tuple, _Rule] = {}
    projections: dict[tuple, Atom] = {}

    def add(variables: tuple, body: tuple[Atom, ...], head: Atom) -> None:
        if unary:
            variables, body = _unary_as_types(variables, body, unary, objects_of_type)
        projected = _project(variables, body, head, objects_of_type, projections)
        if projected is not None:
            variables, body = projected
            merged.setdefault((variables, body), _Rule(variables, body, [])).heads.append(head)

    for schema in domain.actions.values():
        for atoms, subst in _disjuncts(schema.precondition):
            for e in schema.effects:
                if e.is_add:
                    body = tuple(_rename(a, subst) for a in atoms + _positive(e.condition))
                    add(schema.parameters + e.variables, body, _rename(e.atom, subst))
    for axiom in domain.axioms:
        for atoms, subst in _disjuncts(axiom.body):
            head = Atom(axiom.pred, tuple(v for v, _ in axiom.parameters))
            add(axiom.parameters, tuple(_rename(a, subst) for a in atoms), _rename(head, subst))
    # each projection's rule: (#projK ?kept...) <- the atom it replaces, over that atom's variables
    out = [_Rule(typed, (source,), [aux]) for (source, typed, _), aux in projections.items()]
    joins: dict[tuple, Atom] = {}
    for rule in merged.values():
        out += _split(rule, joins)
    return out


def _split(rule: _Rule, joins: dict[tuple, Atom]) -> list[_Rule]:
    """The rule as a chain of rules of at most two body atoms, as Fast Downward's translator splits its rules (a
    greedy join order): while more than two atoms remain, the pair whose join needs the fewest variables kept
    (those of the heads and the other atoms), a filter of one of the two before a new relation, sharing the most,
    becomes an auxiliary atom with its own rule. Why: joined whole, each new fact redid the join of the atoms it
    does not touch; sokoban's push rule joined every new `(at ?b ?bloc)` with the robot's places and the adjacency
    again (hard p07: 2.2 M join steps, fixpoint 7.6 s), split it meets one auxiliary relation (the cells a stone
    can be pushed to from ?bloc; 4.4 s)."""
    body = list(rule.body)
    head_vars = {x for h in rule.heads for x in h.args if x.startswith("?")}
    if len(body) <= 2 or any({x for x in h.args if x.startswith("?")} != head_vars for h in rule.heads):
        # Heads over different variables (pipesworld's push-start: 4 heads, 6 variables) keep every variable, and
        # split, its pairs' relations grew large (p30: fixpoint 0.14 -> 0.9 s); such a rule is joined whole.
        return [rule]
    types = dict(rule.variables)
    out = []
    while len(body) > 2:
        best = None
        for i, j in itertools.combinations(range(len(body)), 2):
            a, b = body[i], body[j]
            needed = head_vars.union(*(body[k].args for k in range(len(body)) if k not in (i, j)))
            union = list(dict.fromkeys(x for x in a.args + b.args if x.startswith("?")))
            kept = tuple(x for x in union if x in needed)
            shared = len({x for x in a.args if x.startswith("?")} & {x for x in b.args if x.startswith("?")})
            grows = not (set(kept) <= set(a.args) or set(kept) <= set(b.args))  # not a filter of one of the two
            cost = (len(kept), grows, -shared)
            if best is None or cost < best[0]:
                best = (cost, i, j, kept, union)
        _, i, j, kept, union = best
        pair = (body[i], body[j])
        typed = tuple((v, types[v]) for v in union)
        key = (pair, typed, kept)
        aux = joins.get(key)
        if aux is None:
            aux = joins[key] = Atom(f"{PROJECTED}j{len(joins)}", kept)
            out.append(_Rule(typed, pair, [aux]))
        body = [a for k, a in enumerate(body) if k not in (i, j)] + [aux]
    names = {x for a in body for x in a.args} | head_vars
    out.append(_Rule(tuple((v, t) for v, t in rule.variables if v in names), tuple(body), rule.heads))
    return out


def _unary_as_types(variables: tuple[tuple[str, str], ...], body: tuple[Atom, ...], unary: dict[str, set[str]],
                    objects_of_type: dict[str, list[str]]) -> tuple[tuple[tuple[str, str], ...], tuple[Atom, ...]]:
    """A static unary atom on a variable (`(truck ?t)`, the types of untyped STRIPS) taken out of the body and
    made the variable's type (`#object:truck`, its objects added to `objects_of_type`). Why: a join then tests a
    candidate's type as it binds it, instead of a step per candidate (logistics98 loads: every object at a place
    was a candidate truck)."""
    declared = {v for v, _ in variables}
    restrict: dict[str, set[str]] = defaultdict(set)
    kept = []
    for a in body:
        if a.pred in unary and len(a.args) == 1 and a.args[0] in declared:
            restrict[a.args[0]].add(a.pred)
        else:
            kept.append(a)
    if not restrict:
        return variables, body
    typed = []
    for v, t in variables:
        preds = restrict.get(v)
        if preds:
            name = f"#{t}:" + ":".join(sorted(preds))
            if name not in objects_of_type:
                objects_of_type[name] = [o for o in objects_of_type.get(t, ()) if all(o in unary[p] for p in preds)]
            t = name
        typed.append((v, t))
    return tuple(typed), tuple(kept)


PROJECTED = "#proj"  # the prefix of an auxiliary predicate (no PDDL name can start with "#")


def _project(variables: tuple[tuple[str, str], ...], body: tuple[Atom, ...], head: Atom,
             objects_of_type: dict[str, list[str]],
             projections: dict[tuple, Atom]) -> tuple[tuple, tuple[Atom, ...]] | None:
    """The rule `head <- body` with what does not matter to its head taken out, as Fast Downward's translator
    normalises its rules: a variable in no atom and not in the head only needs an object of its type (None if
    there is none: the rule never fires); a body atom's variables found in no other atom and not in the head are
    projected out, the atom replaced by an auxiliary one over the rest (`(#projK ?l) <- (at ?p ?l)`). Why:
    transport's pick-up rule for `(capacity ?v ?s1)` joined every package at a location; its projection joins
    each location once."""
    head_vars = {x for x in head.args if x.startswith("?")}
    kept = []
    for v, t in variables:
        if v in head_vars or any(v in a.args for a in body):
            kept.append((v, t))
        elif not objects_of_type.get(t):
            return None
    new_body = []
    for i, atom in enumerate(body):
        elsewhere = head_vars.union(*(a.args for j, a in enumerate(body) if j != i))
        local = {x for x in atom.args if x.startswith("?") and x not in elsewhere}
        if not local:
            new_body.append(atom)
            continue
        rest = tuple(dict.fromkeys(x for x in atom.args if x.startswith("?") and x not in local))
        typed = tuple((v, t) for v, t in variables if v in atom.args)  # the projected variables keep their types
        key = (atom, typed, rest)
        aux = projections.get(key)
        if aux is None:
            aux = projections[key] = Atom(f"{PROJECTED}{len(projections)}", rest)
        new_body.append(aux)
    names = {x for a in new_body for x in a.args} | head_vars
    return tuple((v, t) for v, t in kept if v in names), tuple(new_body)


MAX_DISJUNCTS = 16  # bodies per rule from splitting disjunctions; beyond, the disjunctions are left out


def _disjuncts(f: Formula) -> list[tuple[tuple[Atom, ...], dict[str, str]]]:
    """(positive atoms, equality substitution) per combination of the disjuncts of `f`'s top-level disjunctions."""
    parts = conjuncts(f)
    ors = [c for c in parts if isinstance(c, Or)]
    base = [c for c in parts if not isinstance(c, Or)]
    combos: list[list[Formula]] = [base]
    for o in ors:
        if len(combos) * len(o.args) > MAX_DISJUNCTS:
            break
        combos = [c + conjuncts(d) for c in combos for d in o.args]
    out = []
    for combo in combos:
        subst: dict[str, str] = {}
        for e in (c for c in combo if isinstance(c, Eq)):
            left, right = _resolve(e.left, subst), _resolve(e.right, subst)
            if left == right:
                continue
            if left.startswith("?"):
                subst[left] = right
            elif right.startswith("?"):
                subst[right] = left
        out.append((tuple(c for c in combo if isinstance(c, Atom)), subst))
    return out


def _resolve(x: str, subst: dict[str, str]) -> str:
    while x in subst:
        x = subst[x]
    return x


def _rename(a: Atom, subst: dict[str, str]) -> Atom:
    return Atom(a.pred, tuple(_resolve(x, subst) for x in a.args)) if subst else a


def reachable_atoms(domain: DomainModel, static_preds: set[str], static_facts: set[Fact], init: set[Fact],
                    objects_of_type: dict[str, list[str]]) -> set[Fact]:
    """The fluent atoms reachable in the delete relaxation from `init` (fluent initial facts)."""
    index = GrowingIndex(static_facts | init)
    unary: dict[str, set[str]] = defaultdict(set)
    for f in static_facts:
        if len(f) == 2:
            unary[f[0]].add(f[1])
    for pred, types in domain.predicates.items():  # a static unary predicate with no facts: an empty type
        if len(types) == 1 and pred in static_preds:
            unary.setdefault(pred, set())
    objects_of_type = dict(objects_of_type)  # the rules' types are added to a copy
    all_rules = rules(domain, objects_of_type, dict(unary))
    typed = {t: set(objs) for t, objs in objects_of_type.items()}
    reached = set(init)
    new: set[Fact] = set()
    # Round 0: every binding of every rule, joined on what holds now. The join orders go by the arguments known
    # (fixed here); the facts' fan-out, good once they are complete (ReachableJoin), misleads here, where fluent
    # facts are few at first: sokoban hard p07's fixpoint took 7.1 s by arguments known, over 45 s by fan-out.
    for rule in all_rules:
        for b in _join(index, typed, objects_of_type, rule, rule.plan(-1), {}, (reached, new)):
            _derive(rule, b, reached, new)
    triggers: dict[tuple[int, int], _Trigger | None] = {}
    while new:
        for f in new:
            index.add(f)
        reached |= new
        delta: dict[str, list[Fact]] = defaultdict(list)
        for f in new:
            delta[f[0]].append(f)
        new = set()
        for rule in all_rules:
            for i, atom in enumerate(rule.body):
                if atom.pred in static_preds or atom.pred not in delta:
                    continue
                key = (id(rule), i)
                if key not in triggers:
                    triggers[key] = _Trigger.of(rule, i, index, typed)
                trigger = triggers[key]
                if trigger is not None:
                    trigger.fire(delta[atom.pred], reached, new)
                    continue
                plan = rule.plan(i)
                for fact in delta[atom.pred]:
                    b = _unify(atom, fact, rule.variables, typed)
                    if b is None:
                        continue
                    if plan[2][0] and _known(rule, b, reached, new):
                        continue  # the new fact binds the heads, all known already (ferry: 135,981 such facts)
                    for full in _join(index, typed, objects_of_type, rule, plan, b, (reached, new)):
                        _derive(rule, full, reached, new)
    return {f for f in reached if not f[0].startswith(PROJECTED)}


def _join(index: GrowingIndex, typed: dict[str, set[str]], objects_of_type: dict[str, list[str]], rule: _Rule,
          plan: list, binding: dict[str, str], known: tuple[set[Fact], set[Fact]] | None = None,
          ) -> Iterator[dict[str, str]]:
    """The bindings extending `binding` under which the plan's atoms are facts of the index. With `known` (facts
    reached and facts new this round), a branch stops as soon as the rule's head is bound and among them."""
    steps, free, settled = plan[:3]
    types = dict(rule.variables)
    heads = rule.heads if known is not None else ()
    reached, new = known if known is not None else (set(), set())
    tables = _tables(plan, index, typed, types)
    n = len(steps)

    def walk(k: int, b: dict[str, str]) -> Iterator[dict[str, str]]:
        if heads and settled[k] and _known(rule, b, reached, new):
            return
        if k == n:
            if not free:
                yield b
                return
            for values in itertools.product(*(objects_of_type.get(types[v], ()) for v in free)):
                yield {**b, **dict(zip(free, values))}
            return
        table, terms, fresh = tables[k]
        get = b.get
        for args in table.get(tuple(map(get, terms, terms)), ()):
            nb = b.copy()
            for i, x, allowed in fresh:
                value = args[i]
                old = nb.get(x)
                if old is None:
                    if value not in allowed:
                        break
                    nb[x] = value
                elif old != value:
                    break
            else:
                yield from walk(k + 1, nb)

    return walk(0, binding)


class _Trigger:
    """A rule of one or two body atoms compiled for the facts of one of them (the trigger): the checks on a fact's
    arguments (constants, repeated variables, types), the other atom's index table and the key into it, the new
    variables' checks, and each head as argument sources (0: the fact, 1: the other atom's match, 2: a constant).
    Why: after `_split` nearly every rule is such a pair, and the generic join (a binding dict per fact, a generator
    per step) was most of the fixpoint's time (sokoban hard p07: 4.2 -> 2.9 s)."""

    __slots__ = ("checks", "table", "key", "fresh", "heads", "settled")

    @classmethod
    def of(cls, rule: _Rule, i: int, index: GrowingIndex, typed: dict[str, set[str]]) -> _Trigger | None:
        """The compiled trigger, or None where the generic join is needed (more than two atoms, a head variable
        in no atom)."""
        if len(rule.body) > 2:
            return None
        types = dict(rule.variables)
        slot: dict[str, tuple[int, object]] = {}
        self = cls()
        self.checks = []  # (position, kind, value): kind 0 constant, 1 equal to position, 2 allowed objects
        for p, x in enumerate(rule.body[i].args):
            if not x.startswith("?"):
                self.checks.append((p, 0, x))
            elif x in slot:
                self.checks.append((p, 1, slot[x][1]))
            else:
                slot[x] = (0, p)
                self.checks.append((p, 2, typed.get(types.get(x, "object"), ())))
        self.table, self.key, self.fresh = None, (), []
        if len(rule.body) == 2:
            other = rule.body[1 - i]
            positions, key = [], []
            for p, x in enumerate(other.args):
                if not x.startswith("?") or x in slot:
                    positions.append(p)
                    key.append(slot.get(x, (2, x)) if x.startswith("?") else (2, x))
                elif any(x == other.args[q] for q in range(p) if q not in positions):
                    self.fresh.append((p, 1, other.args.index(x)))
                else:
                    self.fresh.append((p, 2, typed.get(types.get(x, "object"), ())))
            for p, x in enumerate(other.args):
                if x.startswith("?") and x not in slot:
                    slot[x] = (1, p)
            self.table, self.key = index.table(other.pred, tuple(positions)), tuple(key)
        heads = []
        for h in rule.heads:
            if any(x.startswith("?") and x not in slot for x in h.args):
                return None  # a head variable ranging over its type: the generic join enumerates it
            heads.append((h.pred, tuple(slot[x] if x.startswith("?") else (2, x) for x in h.args)))
        self.heads = heads
        everything = len(typed.get("object", ()))
        self.checks = [c for c in self.checks if c[1] != 2 or len(c[2]) < everything]  # `object`: no test
        self.fresh = [c for c in self.fresh if c[1] != 2 or len(c[2]) < everything]
        self.settled = all(src != 1 for _, spec in heads for src, _ in spec)  # the fact alone binds the heads
        return self

    def fire(self, facts: list[Fact], reached: set[Fact], new: set[Fact]) -> None:
        """Derive the heads of every match of each of these (new) facts."""
        checks = self.checks
        for fact in facts:
            vals = fact[1:]
            for p, kind, v in checks:
                if kind == 2:
                    if vals[p] not in v:
                        break
                elif vals[p] != (v if kind == 0 else vals[v]):
                    break
            else:
                self._matches(vals, reached, new)

    def _matches(self, vals: tuple[str, ...], reached: set[Fact], new: set[Fact]) -> None:
        """Derive the heads of every match of a fact (its arguments `vals`) that passed the checks."""
        table, heads = self.table, self.heads
        if self.settled:
            facts_of = [(pred, *[vals[q] if src == 0 else q for src, q in spec]) for pred, spec in heads]
            if all(f in reached or f in new for f in facts_of):
                return  # the fact binds the heads, all known already (ferry: 135,981 such facts)
            if table is None:
                new.update(f for f in facts_of if f not in reached)
                return
        fresh = self.fresh  # a rule of one atom is settled: its fact binds every head variable
        for args in table.get(tuple(vals[q] if src == 0 else q for src, q in self.key), ()):
            if fresh and not all(args[p] == args[v] if kind == 1 else args[p] in v for p, kind, v in fresh):
                continue
            for pred, spec in heads:
                f = (pred, *[vals[q] if src == 0 else args[q] if src == 1 else q for src, q in spec])
                if f not in reached:
                    new.add(f)


def _tables(plan: list, index: GrowingIndex, typed: dict[str, set[str]], types: dict[str, str]) -> list[tuple]:
    """Per step of the plan, its index table and its new variables with the objects their types allow, kept on the
    plan for the index it was made for. Why: the fixpoint joins each rule once per new fact (sokoban hard p07:
    330,000 joins), and looking the tables up each time was a third of the join's time."""
    if len(plan) == 4 and plan[3][0] is index:
        return plan[3][1]
    tables = [(index.table(pred, positions), terms,
               tuple((i, x, typed.get(types.get(x, "object"), ())) for i, x in fresh))
              for pred, positions, terms, fresh in plan[0]]
    del plan[3:]
    plan.append((index, tables))
    return tables


def _unify(atom: Atom, fact: Fact, variables: tuple[tuple[str, str], ...], typed: dict[str, set[str]]) -> dict | None:
    types = dict(variables)
    b: dict[str, str] = {}
    for x, value in zip(atom.args, fact[1:]):
        if x.startswith("?"):
            old = b.get(x)
            if old is None:
                if value not in typed.get(types.get(x, "object"), ()):
                    return None
                b[x] = value
            elif old != value:
                return None
        elif x != value:
            return None
    return b


def _known(rule: _Rule, b: dict[str, str], reached: set[Fact], new: set[Fact]) -> bool:
    """Whether every head of the rule under `b` has been derived."""
    for head in rule.heads:
        fact = (head.pred, *(b.get(x, x) for x in head.args))
        if fact not in reached and fact not in new:
            return False
    return True


def _derive(rule: _Rule, b: dict[str, str], reached: set[Fact], new: set[Fact]) -> None:
    for head in rule.heads:
        fact = (head.pred, *(b.get(x, x) for x in head.args))
        if fact not in reached:
            new.add(fact)


class ReachableJoin:
    """Bindings of a schema's (or an effect's) variables whose positive atoms all hold in the static facts or in the
    relaxed-reachable atoms; the reachable atoms are computed on first use."""

    def __init__(self, domain: DomainModel, static_preds: set[str], static_facts: set[Fact], init: set[Fact],
                 objects_of_type: dict[str, list[str]]) -> None:
        self.args = (domain, static_preds, static_facts, init, objects_of_type)
        self.objects_of_type = objects_of_type
        self.typed = {t: set(objs) for t, objs in objects_of_type.items()}
        self.index: GrowingIndex | None = None
        self.rules: dict[tuple, _Rule] = {}
        self.joins = 0  # calls of `join`: which schemas were grounded on static joins alone

    @property
    def used(self) -> bool:
        """Whether any binding came from here (the grounding then depends on the initial state)."""
        return self.index is not None

    def prune(self, actions: list, static: list[tuple[int, int]], atoms: list[Fact]) -> list:
        """`actions` without those in the `static` ranges (schemas grounded on static joins alone, their bindings
        fewer than REACHABILITY_AFTER) that need an atom the relaxation cannot reach, renumbered. Why: once a task
        pays for the fixpoint, every schema keeps only reachable actions (logistics98 prob26: 50,746 actions,
        25,038 pruned so; FD's translator 23,508)."""
        facts = self.index.facts if self.index is not None else set()
        kept, end = [], 0
        for start, stop in static:
            kept += actions[end:start]
            kept += [a for a in actions[start:stop] if all(atoms[i] in facts for i in a.pre_atoms)]
            end = stop
        kept += actions[end:]
        if len(kept) == len(actions):
            return actions
        for i, a in enumerate(kept):
            a.id = i
        return kept

    def join(self, variables: tuple[tuple[str, str], ...], condition: Formula,
             fixed: dict[str, str]) -> Iterator[dict[str, str]]:
        self.joins += 1
        if self.index is None:
            static_facts = self.args[2]
            self.index = GrowingIndex(static_facts | reachable_atoms(*self.args))
        body = tuple(a for a in _positive(condition) if any(x.startswith("?") for x in a.args))
        key = (variables, body, frozenset(fixed))
        rule = self.rules.get(key)
        if rule is None:
            rule = self.rules[key] = _Rule(variables, body, [])
            # compiled (and cached) with the fixed variables bound first, in the order the facts' numbers suggest
            # (the fixpoint is complete here). Rovers hard p01: by arguments known, communicate_image_data joined
            # each (rover, place, image) with every place visible from there before the lander's one place:
            # these joins took 105 s, now 3.1 s (same 867,495 actions, the same loaded machine).
            rule.plan(-1, frozenset(fixed), self.index.fanout)
        holds = all((a.pred, *a.args) in self.index.facts for a in _positive(condition)
                    if not any(x.startswith("?") for x in a.args))
        return _join(self.index, self.typed, self.objects_of_type, rule, rule.plan(-1), fixed) if holds else iter(())
