"""A state and its goal as a relational graph over objects: what the relational model sees.

Objects carry no identity of their own: an object starts as the embedding of its type, and learns
everything else from the atoms it occurs in. Each atom is a hyperedge with a *code*: its predicate
and its colour (WL-GOOSE's three colours):

    state   true now, not a goal                 achieved    true now and a goal
    unachieved   a goal, false now               violated    true now, the goal says it must not be

Static atoms (`connected`, `angle-before`, ...) are coloured `state`. For every binary predicate whose
two arguments have the same type, the transitive closure (`on` -> "above") is added as a derived
predicate `p+` with the same colours, unless it is cyclic in the task (`angle-before` is a ring): a
message then travels a whole tower in one hop, which is what blocksworld's "is everything under me
in place" needs (Stahlberg, Bonet & Geffner add such closures for the same reason).

Everything here is plain numpy int64 arrays (no torch: planning with the numpy forward pass never imports
it); `collate` concatenates graphs into one batch with index offsets; the torch network converts a batch
without copying (`torch.from_numpy`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...pddl import DomainModel, GroundAction, Task, TeriyakiError, atom_ids

COLOURS = ("state", "achieved", "unachieved", "violated")
STATE, ACHIEVED, UNACHIEVED, VIOLATED = range(4)


class Vocabulary:
    """The domain-level symbols of a model: types, atom codes and action schemas (never object names)."""

    def __init__(self, domain_name: str, types: list[str], predicates: dict[str, int],
                 schemas: dict[str, int], closures: list[str]) -> None:
        self.domain_name = domain_name
        self.types = types
        self.predicates = predicates  # name -> arity
        self.schemas = schemas  # action name -> arity
        self.closures = closures  # binary predicates whose transitive closure is a derived predicate
        self.type_index = {t: i for i, t in enumerate(types)}
        names = [*predicates, *(c + "+" for c in closures)]
        self.code_index = {(p, c): i * len(COLOURS) + c for i, p in enumerate(names) for c in range(len(COLOURS))}
        self.n_codes = len(names) * len(COLOURS)

    @classmethod
    def of_domain(cls, domain: DomainModel) -> Vocabulary:
        types = sorted({*domain.types, "object"})
        preds = {p: len(args) for p, args in domain.predicates.items()}
        closures = [p for p, args in domain.predicates.items() if len(args) == 2 and args[0] == args[1]]
        return cls(domain.name, types, preds, {a.name: len(a.parameters) for a in domain.actions.values()},
                   closures)

    def to_dict(self) -> dict:
        return {"domain_name": self.domain_name, "types": self.types, "predicates": self.predicates,
                "schemas": self.schemas, "closures": self.closures}

    @classmethod
    def from_dict(cls, d: dict) -> Vocabulary:
        return cls(d["domain_name"], d["types"], d["predicates"], d["schemas"], d["closures"])

    def check_domain(self, domain: DomainModel, where: str) -> None:
        """A one-line error when a domain is not the one this vocabulary was built for."""
        other = Vocabulary.of_domain(domain)
        for what, mine, theirs in (("predicates", self.predicates, other.predicates),
                                   ("actions", self.schemas, other.schemas)):
            if mine != theirs:
                missing = sorted(set(theirs.items()) - set(mine.items()))
                raise TeriyakiError(f"{where}: model was trained on domain {self.domain_name!r}, whose {what} "
                                    f"differ from domain {domain.name!r} (e.g. {missing[:3]})")
        unknown = sorted(set(other.types) - set(self.types))
        if unknown:
            raise TeriyakiError(f"{where}: model does not know the types {unknown} of domain {domain.name!r}")


@dataclass
class Graph:
    """One state: objects (type ids), atoms grouped by arity (codes + argument object indices)."""

    types: np.ndarray  # (n_objects,)
    atoms: dict[int, tuple[np.ndarray, np.ndarray]]  # arity >= 1 -> (codes (N,), args (N, arity))
    nullary: np.ndarray  # codes of the true nullary atoms (and nullary goals)


@dataclass
class ActionSet:
    """The applicable actions of one state, grouped by schema: positions in the list + argument objects."""

    by_schema: dict[str, tuple[np.ndarray, np.ndarray]]
    count: int


class TaskGraphs:
    """Per-task cache: object indices, static atoms (with closures) and goal atoms, so that encoding a
    state only walks the state's own fluents."""

    def __init__(self, vocab: Vocabulary, task: Task) -> None:
        self.vocab, self.task = vocab, task
        names = list(task.objects)
        self.obj_index = {o: i for i, o in enumerate(names)}
        try:
            self.types = np.array([vocab.type_index[task.objects[o]] for o in names], dtype=np.int64)
        except KeyError as e:
            raise TeriyakiError(f"{task.problem.file}: object type {e.args[0]} unknown to the model") from None
        self._atom_args: dict[int, tuple[str, tuple[int, ...]]] = {}
        self.goal_pos = {i: self._atom(i) for i in atom_ids(task.goal.pos)}
        self.goal_neg = set(atom_ids(task.goal.neg))
        static = [(f[0], tuple(self.obj_index[a] for a in f[1:])) for f in sorted(task.static_facts)
                  if all(a in self.obj_index for a in f[1:])]
        self.static = [(vocab.code_index[(p, STATE)], args) for p, args in static]
        for p in vocab.closures:
            if p in task.static_predicates:
                edges = [args for q, args in static if q == p]
                closure = _closure(edges)
                if closure is not None:  # a ring (angle-before) has no useful closure
                    self.static += [(vocab.code_index[(p + "+", STATE)], e) for e in sorted(closure)]
        self.fluent_closures = [p for p in vocab.closures if p not in task.static_predicates]
        self._goal_closures = {p: _closure([a for q, a in self.goal_pos.values() if q == p]) or set()
                               for p in self.fluent_closures}

    def _atom(self, i: int) -> tuple[str, tuple[int, ...]]:
        hit = self._atom_args.get(i)
        if hit is None:
            pred, *args = self.task.atoms[i]
            hit = self._atom_args[i] = (pred, tuple(self.obj_index[a] for a in args))
        return hit

    def encode(self, state: int) -> Graph:
        code = self.vocab.code_index
        atoms: list[tuple[int, tuple[int, ...]]] = list(self.static)
        true_closure: dict[str, list[tuple[int, ...]]] = {p: [] for p in self.fluent_closures}
        for i in atom_ids(state):
            pred, args = self._atom(i)
            colour = ACHIEVED if i in self.goal_pos else VIOLATED if i in self.goal_neg else STATE
            atoms.append((code[(pred, colour)], args))
            if pred in true_closure:
                true_closure[pred].append(args)
        for i, (pred, args) in self.goal_pos.items():
            if not state >> i & 1:
                atoms.append((code[(pred, UNACHIEVED)], args))
        for p, edges in true_closure.items():
            now = _closure(edges) or set()
            goal = self._goal_closures[p]
            atoms += [(code[(p + "+", ACHIEVED if e in goal else STATE)], e) for e in now]
            atoms += [(code[(p + "+", UNACHIEVED)], e) for e in goal - now]
        by_arity: dict[int, tuple[list[int], list[tuple[int, ...]]]] = {}
        nullary = []
        for c, args in atoms:
            if not args:
                nullary.append(c)
                continue
            codes, arg_rows = by_arity.setdefault(len(args), ([], []))
            codes.append(c)
            arg_rows.append(args)
        return Graph(self.types, {k: (np.array(c, dtype=np.int64), np.array(a, dtype=np.int64))
                                  for k, (c, a) in sorted(by_arity.items())},
                     np.array(nullary, dtype=np.int64))

    def actions(self, actions: list[GroundAction]) -> ActionSet:
        groups: dict[str, tuple[list[int], list[tuple[int, ...]]]] = {}
        for pos, a in enumerate(actions):
            positions, rows = groups.setdefault(a.name, ([], []))
            positions.append(pos)
            rows.append(tuple(self.obj_index[o] for o in a.args))
        return ActionSet({name: (np.array(p, dtype=np.int64),
                                 np.array(r, dtype=np.int64).reshape(len(p), -1))
                          for name, (p, r) in groups.items()}, len(actions))


@dataclass
class Batch:
    """Several graphs (and optionally their action sets) as one disjoint graph."""

    types: np.ndarray
    graph_of_object: np.ndarray
    atoms: dict[int, tuple[np.ndarray, np.ndarray]]
    nullary: np.ndarray
    graph_of_nullary: np.ndarray
    n_graphs: int
    actions: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]  # schema -> (positions, args, graph)
    n_actions: int
    action_offsets: list[int]


def collate(graphs: list[Graph], action_sets: list[ActionSet] | None = None) -> Batch:
    types, owner, nullary, nullary_owner = [], [], [], []
    atoms: dict[int, tuple[list[np.ndarray], list[np.ndarray]]] = {}
    actions: dict[str, tuple[list, list, list]] = {}
    offset = a_offset = 0
    a_offsets = []
    for gi, g in enumerate(graphs):
        n = len(g.types)
        types.append(g.types)
        owner.append(np.full((n,), gi, dtype=np.int64))
        for k, (codes, args) in g.atoms.items():
            c, a = atoms.setdefault(k, ([], []))
            c.append(codes)
            a.append(args + offset)
        nullary.append(g.nullary)
        nullary_owner.append(np.full((len(g.nullary),), gi, dtype=np.int64))
        if action_sets is not None:
            aset = action_sets[gi]
            a_offsets.append(a_offset)
            for name, (pos, args) in aset.by_schema.items():
                p, a, o = actions.setdefault(name, ([], [], []))
                p.append(pos + a_offset)
                a.append(args + offset)
                o.append(np.full((len(pos),), gi, dtype=np.int64))
            a_offset += aset.count
        offset += n
    cat = np.concatenate
    return Batch(cat(types), cat(owner), {k: (cat(c), cat(a)) for k, (c, a) in atoms.items()},
                 cat(nullary), cat(nullary_owner), len(graphs),
                 {name: (cat(p), cat(a), cat(o)) for name, (p, a, o) in actions.items()},
                 a_offset, a_offsets)


def _closure(edges: list[tuple[int, ...]]) -> set[tuple[int, int]] | None:
    """Transitive closure of a binary relation, or None if it has a cycle."""
    succ: dict[int, list[int]] = {}
    for a, b in edges:
        succ.setdefault(a, []).append(b)
    out: set[tuple[int, int]] = set()
    for start in succ:
        stack, seen = list(succ[start]), set()
        while stack:
            x = stack.pop()
            if x == start:
                return None
            if x in seen:
                continue
            seen.add(x)
            out.add((start, x))
            stack.extend(succ.get(x, ()))
    return out

