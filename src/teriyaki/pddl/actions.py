"""Ground actions, their grounding and the successor generator: what `Task` is built from.

A state is a Python int used as a bit set over fluent atoms. An action keeps its atoms as index tuples
(`pre_atoms`, `add_atoms`, `del_atoms`) and builds the bit masks the simulator uses (`pre`, `add`,
`delete`) on first use. Why lazily: a mask costs as many bytes as the task has atoms / 8, whatever the
action, so eager masks cost actions x atoms / 8 bytes: 33 GB for sokoban hard p01 (576,000 actions over
151,000 atoms), where the index tuples cost ~100 bytes per action. Masks of atoms beyond MASK_CACHE_BITS
are rebuilt on each use instead of kept, for the same reason.

The successor generator is a trie over positive precondition atoms keyed by atom index; on large tasks it
reads the state's bits from one `to_bytes` copy per call, since a test `s >> i & 1` on a 151,000-bit int
copies the int.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from .grounding import GFALSE, GTRUE, Grounder, conjuncts, evaluate
from .lifted import TRUE, ActionSchema, Atom, Effect, Eq, Formula, Not, Quantified

MASK_CACHE_BITS = 1 << 14  # masks of atoms below this index are kept on the action (<= 2 KiB each)
_SMALL_TASK_ATOMS = 4096  # up to here the trie tests bits with `s & bit` (fastest on small ints)


class Condition:
    """A ground condition: positive/negative literal masks plus, only when needed, a general formula."""

    __slots__ = ("pos", "neg", "rest")

    def __init__(self, g: tuple) -> None:
        self.pos = self.neg = 0
        rest = []
        for c in (g[1] if g[0] == "and" else (g,)) if g != GTRUE else ():
            if c[0] == "atom":
                self.pos |= 1 << c[1]
            elif c[0] == "not" and c[1][0] == "atom":
                self.neg |= 1 << c[1][1]
            else:
                rest.append(c)
        self.rest: tuple | None = ("and", tuple(rest)) if rest else None

    def holds(self, s: int) -> bool:
        """Whether the condition is true in state `s`."""
        return (s & self.pos) == self.pos and not s & self.neg and (self.rest is None or evaluate(self.rest, s))


class CondEffect:
    """A conditional effect of a ground action: if `cond` holds before the action, add and delete these atoms (bit
    masks)."""

    __slots__ = ("cond", "add", "delete")

    def __init__(self, cond: Condition, add: int, delete: int) -> None:
        self.cond, self.add, self.delete = cond, add, delete


class GroundAction:
    """One applicable-in-principle instance of an action schema."""

    __slots__ = ("id", "name", "args", "pre_formula", "pre_atoms", "plain", "add_atoms", "del_atoms",
                 "cond_effects", "cost", "pre", "add", "delete", "_trigger_mask", "_triggered", "_always")

    def __init__(self, id: int, name: str, args: tuple[str, ...], pre_formula: tuple, add_atoms: tuple[int, ...],
                 del_atoms: tuple[int, ...], cond_effects: list[CondEffect], cost: float = 1) -> None:
        self.id, self.name, self.args, self.cost = id, name, args, cost
        self.add_atoms, self.del_atoms, self.cond_effects = add_atoms, del_atoms, cond_effects
        if pre_formula is not None:  # None: a `LiftedPreAction`, grounded when read
            self._set_precondition(pre_formula)
        # Index conditional effects by one positive atom of their condition, so that `apply` only
        # looks at the few whose trigger is true (joint_bar: 48 effects, 2 triggers true per state).
        self._trigger_mask = 0
        self._triggered: dict[int, list[CondEffect]] = {}
        self._always: list[CondEffect] = []
        for ce in cond_effects:
            if ce.cond.pos:
                bit = ce.cond.pos & -ce.cond.pos
                self._trigger_mask |= bit
                self._triggered.setdefault(bit, []).append(ce)
            else:
                self._always.append(ce)

    def _set_precondition(self, pre_formula: tuple) -> None:
        self.pre_formula = pre_formula
        parts = (pre_formula[1] if pre_formula[0] == "and" else (pre_formula,)) if pre_formula != GTRUE else ()
        self.pre_atoms = tuple(c[1] for c in parts if c[0] == "atom")
        self.plain = len(self.pre_atoms) == len(parts)  # only positive atoms: the trie alone decides

    @classmethod
    def strips(cls, id: int, name: str, args: tuple[str, ...], parts: list[tuple], add_atoms: tuple[int, ...],
               del_atoms: tuple[int, ...], cost: float) -> GroundAction:
        """An action without conditional effects from its precondition's ground literals `parts` (("atom", i) or
        ("not", ("atom", i))): what `__init__` sets, without building the conjunction and walking it again (the
        STRIPS grounding path makes ~900,000 of these on a hard task: rovers hard p01)."""
        if len(parts) > 1:  # the conjunction as `grounding._and` builds it
            parts = list(dict.fromkeys(parts))
            pre: tuple = ("and", tuple(parts))
        else:
            pre = parts[0] if parts else GTRUE
        a = cls.__new__(cls)
        a.id, a.name, a.args, a.pre_formula, a.cost = id, name, args, pre, cost
        a.add_atoms, a.del_atoms, a.cond_effects = add_atoms, del_atoms, []
        a.pre_atoms = tuple(c[1] for c in parts if c[0] == "atom")
        a.plain = len(a.pre_atoms) == len(parts)
        a._trigger_mask, a._triggered, a._always = 0, {}, []
        return a

    def __getattr__(self, name: str) -> object:
        """Called only for a mask slot not yet set: build it, and keep it if it is small."""
        if name == "pre":
            value: object = Condition(self.pre_formula)
            top = max(self.pre_atoms, default=-1) if self.plain else -1  # negative preconditions: keep
        elif name == "add":
            value, top = _mask(self.add_atoms), max(self.add_atoms, default=-1)
        elif name == "delete":
            value, top = _mask(self.del_atoms), max(self.del_atoms, default=-1)
        else:
            raise AttributeError(name)
        if top < MASK_CACHE_BITS:
            object.__setattr__(self, name, value)
        return value

    def __getstate__(self) -> dict:  # pickling keeps the index tuples only; masks are rebuilt on use
        return {k: getattr(self, k) for k in ("id", "name", "args", "pre_formula", "add_atoms", "del_atoms",
                                              "cond_effects", "cost")}

    def __setstate__(self, state: dict) -> None:
        GroundAction.__init__(self, **state)

    def __str__(self) -> str:
        return "(" + " ".join((self.name, *self.args)) + ")"

    def __repr__(self) -> str:
        return f"GroundAction{self}"


class LiftedPreAction(GroundAction):
    """A ground action made by a lazy task (`lazy.LazyTask`), its precondition grounded only when something reads it
    (`pre`, `pre_formula`): the lazy task tests it in the state at hand with `Grounder.holds`, which is ground-and-
    evaluate in one pass that stops at the first deciding part. Why: miconic-fulladl's `stop` nests five quantifiers
    over the passengers, and grounding them was most of a plan's check (0.2 s for 127 steps; VAL 0.08 s)."""

    __slots__ = ("schema", "binding", "_grounder")

    def __getattr__(self, name: str) -> object:
        if name in ("pre_formula", "pre_atoms", "plain"):
            self._set_precondition(self._grounder.ground(self.schema.precondition, self.binding))
            return object.__getattribute__(self, name)
        return super().__getattr__(name)


def _mask(ids: tuple[int, ...]) -> int:
    m = 0
    for i in ids:
        m |= 1 << i
    return m


CostOf = Callable[[ActionSchema, dict[str, str]], float | None]  # None: the cost is undefined, no action


class ActionGrounder:
    """Grounds schemas into `GroundAction`s over an atom table; STRIPS-like schemas take a fast path. `cost_of`
    gives a ground action's cost from its schema and binding (default: 1 for every action)."""

    def __init__(self, grounder: Grounder, atom_id: Callable[[tuple[str, ...]], int],
                 cost_of: CostOf | None = None) -> None:
        self.g, self.atom_id = grounder, atom_id
        self.cost_of = cost_of or (lambda schema, binding: 1)

    def ground(self, schema: ActionSchema, actions: list[GroundAction]) -> None:
        """Append the ground actions of `schema` (those whose static preconditions hold) to `actions`."""
        compiled = _compile_strips(schema, self.g.static_preds)
        if compiled is not None:
            self._ground_strips(schema, compiled, actions)
        else:
            self._ground_general(schema, actions)

    def _ground_strips(self, schema: ActionSchema, compiled: tuple, actions: list[GroundAction]) -> None:
        """Preconditions a conjunction of literals, effects plain atoms: no formula walk per binding. Atoms
        are interned in the order the general path interns them (same atom table, same action ids). Written for
        speed (rovers hard p01: 867,495 actions): atoms built by `map(b.get, args, args)`, the actions made by
        `GroundAction.strips` from the precondition's literals."""
        literals, adds, dels = compiled
        static, atom_id, cost_of, name = self.g.static.facts, self.atom_id, self.cost_of, schema.name
        params = tuple(p for p, _ in schema.parameters)
        strips = GroundAction.strips
        for b in self.g.bindings(schema.parameters, schema.precondition, {}):
            get = b.get
            parts = []
            for kind, negated, pred, args in literals:
                if kind == "eq":
                    holds = get(args[0], args[0]) == get(args[1], args[1])
                else:
                    atom = (pred, *map(get, args, args))
                    if kind == "atom":
                        i = atom_id(atom)
                        parts.append(("not", ("atom", i)) if negated else ("atom", i))
                        continue
                    holds = atom in static
                if holds == negated:
                    break
            else:
                cost = cost_of(schema, b)
                if cost is None:
                    continue
                add = tuple(sorted({atom_id((p, *map(get, args, args))) for p, args in adds}))
                delete = tuple(sorted({atom_id((p, *map(get, args, args))) for p, args in dels}))
                actions.append(strips(len(actions), name, tuple(map(b.__getitem__, params)), parts, add, delete,
                                      cost))

    def _ground_general(self, schema: ActionSchema, actions: list[GroundAction]) -> None:
        caches = self._effect_plans(schema)
        for b in self.g.bindings(schema.parameters, schema.precondition, {}):
            action = self.instantiate(schema, b, len(actions), caches)
            if action is not None:
                actions.append(action)

    def instantiate(self, schema: ActionSchema, b: dict[str, str], id: int,
                    caches: list[tuple[Effect, list[str], dict]] | None = None,
                    lifted_pre: bool = False) -> GroundAction | None:
        """The ground action of `schema` under binding `b` (every parameter bound, types already checked), or None
        where its precondition is false by the static facts alone or its cost is undefined: exactly what grounding
        the whole schema makes of this binding (the lazy task instantiates one action so, `lazy.LazyTask`).
        `caches`: each effect's grounding by the parameters it mentions, shared across bindings (joint_bar MACRO:
        3 forall groundings per schema instead of 288). `lifted_pre`: a `LiftedPreAction`, its precondition left
        lifted (so not tested for static falsity here: it is never applicable then)."""
        g = self.g
        pre = None if lifted_pre else g.ground(schema.precondition, b)
        cost = self.cost_of(schema, b)
        if pre == GFALSE or cost is None:
            return None
        add: set[int] = set()
        delete: set[int] = set()
        conditional: dict[tuple, list[int]] = {}
        conditions: dict[int, tuple] = {}  # a `when`'s condition, grounded once for all the atoms it guards
        for e, outer, cache in caches if caches is not None else self._effect_plans(schema):
            key = tuple(b[v] for v in outer)
            ground = cache.get(key)
            if ground is None:
                ground = cache[key] = self._ground_effect(e, b, conditions)
            for cond, i in ground:
                if cond == GTRUE:
                    (add if e.is_add else delete).add(i)
                else:
                    slot = conditional.setdefault(cond, [0, 0])
                    slot[0 if e.is_add else 1] |= 1 << i
        effects = [CondEffect(Condition(c), a, d) for c, (a, d) in conditional.items()]
        args = tuple(b[p] for p, _ in schema.parameters)
        if pre is None:
            lifted = LiftedPreAction(id, schema.name, args, None, tuple(sorted(add)), tuple(sorted(delete)), effects,
                                     cost)
            lifted.schema, lifted.binding, lifted._grounder = schema, b, g
            return lifted
        return GroundAction(id, schema.name, args, pre, tuple(sorted(add)), tuple(sorted(delete)), effects, cost)

    @staticmethod
    def _effect_plans(schema: ActionSchema) -> list[tuple[Effect, list[str], dict]]:
        """Per effect: the parameters its grounding depends on, and an empty cache of its groundings by them."""
        params = [p for p, _ in schema.parameters]
        return [(e, [p for p in params if p in _variables(e)], {}) for e in schema.effects]

    def _ground_effect(self, e: Effect, b: dict[str, str], conditions: dict[int, tuple]) -> list[tuple[tuple, int]]:
        """(ground condition, atom) of each binding of the effect's own variables; `conditions`: the conditions of this
        binding's effects without variables of their own, by formula (the reader gives every atom of one `when` the
        same formula object: assembly's `(when (and (not (exists ...)) ...) (and (complete ?w) (available ?w)))`)."""
        out = []
        if not e.variables:
            cond = conditions.get(id(e.condition))
            if cond is None:
                cond = conditions[id(e.condition)] = self.g.ground(e.condition, b)
            return [(cond, self.atom_id((e.atom.pred, *(b.get(x, x) for x in e.atom.args))))] if cond != GFALSE else []
        for b2 in self.g.bindings(e.variables, e.condition, b):
            cond = self.g.ground(e.condition, b2)
            if cond != GFALSE:
                out.append((cond, self.atom_id((e.atom.pred, *(b2.get(x, x) for x in e.atom.args)))))
        return out


def _compile_strips(schema: ActionSchema, static_preds: set[str]) -> tuple | None:
    """(literals, add atoms, delete atoms) of a schema whose precondition is a conjunction of literals and
    whose effects are unconditional atoms; None otherwise (the general path handles it)."""
    literals = []
    for c in conjuncts(schema.precondition):
        negated = isinstance(c, Not)
        inner = c.arg if negated else c
        if isinstance(inner, Eq):
            literals.append(("eq", negated, "", (inner.left, inner.right)))
        elif isinstance(inner, Atom):
            literals.append(("static" if inner.pred in static_preds else "atom", negated, inner.pred, inner.args))
        else:
            return None
    adds, dels = [], []
    for e in schema.effects:
        if e.variables or e.condition != TRUE:
            return None
        (adds if e.is_add else dels).append((e.atom.pred, e.atom.args))
    return literals, adds, dels


def _variables(e: Effect) -> set[str]:
    """Variables an effect mentions (its own quantified ones included)."""
    found = set(e.atom.args)
    stack: list[Formula] = [e.condition]
    while stack:
        f = stack.pop()
        if isinstance(f, Atom):
            found.update(f.args)
        elif isinstance(f, Eq):
            found.update((f.left, f.right))
        elif isinstance(f, Not):
            stack.append(f.arg)
        elif isinstance(f, Quantified):
            stack.append(f.body)
        else:
            stack.extend(f.args)
    return {v for v in found if v.startswith("?")}


class SuccessorGenerator:
    """A trie over positive precondition atoms (cf. Fast Downward's successor generator).

    Atoms required by many actions sit near the root, so one membership test discards a whole
    subtree; on joint_bar MACRO a state visits a few dozen nodes instead of testing ~1200 actions.
    Nodes are keyed by `1 << atom` on small tasks (one `&` per test) and by the atom index on large ones.
    """

    __slots__ = ("root", "small", "nbytes")

    def __init__(self, actions: list[GroundAction], n_atoms: int) -> None:
        counts: Counter[int] = Counter()
        for a in actions:
            counts.update(a.pre_atoms)
        rank = {i: (-n, i) for i, n in counts.items()}
        self.small = n_atoms <= _SMALL_TASK_ATOMS
        self.nbytes = (n_atoms + 7) // 8
        items = [(sorted(a.pre_atoms, key=rank.__getitem__), a) for a in actions]
        self.root = self._build(items, 0)

    def _build(self, items: list[tuple[list[int], GroundAction]], depth: int) -> tuple:
        sure, check, groups = [], [], {}
        for atoms, a in items:
            if len(atoms) == depth:
                (sure if a.plain else check).append(a)
            else:
                groups.setdefault(atoms[depth], []).append((atoms, a))
        children = tuple((1 << i if self.small else i, self._build(g, depth + 1)) for i, g in groups.items())
        return (tuple(sure), tuple(check), children)

    def applicable(self, s: int) -> list[GroundAction]:
        """The ground actions applicable in state `s`, read off the precondition trie."""
        out: list[GroundAction] = []
        stack = [self.root]
        if self.small:
            while stack:
                sure, check, children = stack.pop()
                out.extend(sure)
                if check:  # most nodes have none: no generator for them
                    out.extend(a for a in check if a.pre.holds(s))
                for bit, child in children:
                    if s & bit:
                        stack.append(child)
        else:
            bits = s.to_bytes(max(self.nbytes, (s.bit_length() + 7) // 8), "little")
            while stack:
                sure, check, children = stack.pop()
                out.extend(sure)
                if check:  # most nodes have none: no generator for them
                    out.extend(a for a in check if a.pre.holds(s))
                for i, child in children:
                    if bits[i >> 3] >> (i & 7) & 1:
                        stack.append(child)
        out.sort(key=_action_id)
        return out


def _action_id(a: GroundAction) -> int:
    return a.id
