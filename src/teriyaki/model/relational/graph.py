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
        # name -> arity, in the order the model was trained with: the i-th predicate's colours are codes 4i..4i+3
        # (rows of the code embedding), so the order is as much a part of the model as its weights
        self.predicates = predicates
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
        # The configs are JSON with sorted keys, which loses a dict's order: `predicate_order` keeps it
        return {"domain_name": self.domain_name, "types": self.types, "predicates": self.predicates,
                "predicate_order": list(self.predicates), "schemas": self.schemas, "closures": self.closures}

    @classmethod
    def from_dict(cls, d: dict) -> Vocabulary:
        """The vocabulary a model was saved with. A file without `predicate_order` is read with its predicates in
        alphabetical order, as every such file was read: right for the models trained before our own PDDL reader
        (2026-12-18, ecedf87: the `pddl` library's front end sorted them; the shipped and IPC 2023 models), wrong
        for those trained from then until the field was added (6858f7e), which learned the domain's declaration
        order: read so, each atom got another predicate's code (docs/byo_domain.md)."""
        order = d.get("predicate_order") or sorted(d["predicates"])
        return cls(d["domain_name"], d["types"], {p: d["predicates"][p] for p in order}, d["schemas"],
                   d["closures"])

    def check_domain(self, domain: DomainModel, where: str) -> None:
        """A one-line error when a domain is not the one this vocabulary was built for."""
        other = Vocabulary.of_domain(domain)
        for what, mine, theirs in (("predicates", self.predicates, other.predicates),
                                   ("actions", self.schemas, other.schemas)):
            if mine != theirs:
                missing = sorted(set(theirs.items()) - set(mine.items()))
                raise TeriyakiError(f"{where}: model was trained on domain {self.domain_name!r}, whose {what} "
                                    f"differ from domain {domain.name!r} (e.g. {missing[:3]})")
        unknown = sorted(t for t in set(other.types) - set(self.types) if not t.startswith("(either"))
        if unknown:
            raise TeriyakiError(f"{where}: model does not know the types {unknown} of domain {domain.name!r}")


def _known(typ: str, vocab: Vocabulary) -> str:
    """An object's type as the model knows it: an `(either a b)` union a problem declares (the reader registers
    it as a type of its own) starts as `object`, like any object whose kind the union does not decide."""
    return "object" if typ.startswith("(either") and typ not in vocab.type_index else typ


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
            self.types = np.array([vocab.type_index[_known(task.objects[o], vocab)] for o in names], dtype=np.int64)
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
        self._atom_tables: _AtomTables | None = None
        self._action_args: dict[int, tuple[int, ...]] = {}
        self._action_schema: np.ndarray | None = None  # for large action sets: schema index per action id
        self._action_rows: np.ndarray | None = None  # and its argument objects

    def _atom(self, i: int) -> tuple[str, tuple[int, ...]]:
        hit = self._atom_args.get(i)
        if hit is None:
            pred, *args = self.task.atoms[i]
            hit = self._atom_args[i] = (pred, tuple(self.obj_index[a] for a in args))
        return hit

    def _tables(self) -> _AtomTables:
        """Per-atom arrays (built on the first encode): a state is then encoded by gathers, not a Python loop
        over its atoms (blocksworld hard p07: 13 ms -> see docs/hard_sizes.md)."""
        if self._atom_tables is None:
            self._atom_tables = _AtomTables(self)
        return self._atom_tables

    def encode(self, state: int) -> Graph:
        t = self._tables()
        bits = np.unpackbits(np.frombuffer(state.to_bytes(t.nbytes, "little"), dtype=np.uint8),
                             bitorder="little")[:t.n]
        ids = np.flatnonzero(bits)
        t.fill(ids)
        if len(ids) and t.arity[ids].min() < 0:
            raise TeriyakiError(f"{self.task.problem.file}: a true atom names an object unknown to the task")
        missing = t.goal_ids[bits[t.goal_ids] == 0]
        parts: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        for k, (codes, args) in t.static.items():
            parts.setdefault(k, []).append((codes, args))
        for k in t.arities:
            true_k, goal_k = ids[t.arity[ids] == k], missing[t.arity[missing] == k]
            parts.setdefault(k, []).append((t.code_true[true_k], t.args[true_k, :k]))
            parts[k].append((t.code_unachieved[goal_k], t.args[goal_k, :k]))
        for p, (pred, codes) in t.closures.items():
            edges = t.args[ids[t.pred[ids] == pred], :2]
            now, goal = _closure_codes(edges, len(self.types)), t.goal_closure[p]
            achieved = _member(now, goal)
            pair = np.concatenate((now, goal[~_member(goal, now)]))
            colour = np.concatenate((np.where(achieved, ACHIEVED, STATE),
                                     np.full(len(pair) - len(now), UNACHIEVED)))
            args = np.stack((pair // len(self.types), pair % len(self.types)), axis=1)
            parts.setdefault(2, []).append((codes[colour], args))
        atoms = {}
        for k in sorted(parts):
            codes = np.concatenate([c for c, _ in parts[k]]).astype(np.int64)
            if not len(codes):
                continue
            atoms[k] = (codes, np.concatenate([a.reshape(-1, k) for _, a in parts[k]]).astype(np.int64))
        nullary = np.concatenate((t.static_nullary, t.code_true[ids[t.arity[ids] == 0]],
                                  t.code_unachieved[missing[t.arity[missing] == 0]])).astype(np.int64)
        return Graph(self.types, atoms, nullary)

    def actions(self, actions: list[GroundAction]) -> ActionSet:
        if len(actions) > 4096:
            return self._many_actions(actions)
        groups: dict[str, tuple[list[int], list[tuple[int, ...]]]] = {}
        cache = self._action_args  # per action id: the same actions come back state after state
        for pos, a in enumerate(actions):
            positions, rows = groups.setdefault(a.name, ([], []))
            positions.append(pos)
            row = cache.get(a.id)
            if row is None:
                row = cache[a.id] = tuple(self.obj_index[o] for o in a.args)
            rows.append(row)
        return ActionSet({name: (np.array(p, dtype=np.int64),
                                 np.array(r, dtype=np.int64).reshape(len(p), -1))
                          for name, (p, r) in groups.items()}, len(actions))

    def _many_actions(self, actions: list[GroundAction]) -> ActionSet:
        """`actions` for large sets (childsnack hard: 207,668 a state) by arrays indexed by action id, filled for
        the ids not seen before: the same groups, positions and rows as the loop above."""
        ids = np.fromiter((a.id for a in actions), dtype=np.int64, count=len(actions))
        if self._action_schema is None or len(self._action_schema) <= ids.max():
            size = max(int(ids.max()) + 1, len(self.task.actions))
            width = max([len(a.args) for a in actions] + list(self.vocab.schemas.values()) + [1])
            self._action_schema = np.full(size, -1, dtype=np.int64)
            self._action_rows = np.zeros((size, width), dtype=np.int64)
        schema, rows = self._action_schema, self._action_rows
        names = list(self.vocab.schemas)
        index = {n: i for i, n in enumerate(names)}
        for j in np.flatnonzero(schema[ids] < 0).tolist():
            a = actions[j]
            schema[a.id] = index[a.name]
            rows[a.id, :len(a.args)] = [self.obj_index[o] for o in a.args]
        of = schema[ids]
        present = np.flatnonzero(np.bincount(of, minlength=len(names)))
        first = sorted(present.tolist(), key=lambda i: int(np.argmax(of == i)))  # as the loop's dict order
        out = {}
        for i in first:
            pos = np.flatnonzero(of == i)
            out[names[i]] = (pos, rows[ids[pos], :self.vocab.schemas[names[i]]])
        return ActionSet(out, len(actions))


class _AtomTables:
    """A task's atoms as arrays indexed by atom id: arity, predicate, the code it has when true (achieved,
    violated or plain state) and when an unachieved goal, its argument objects; the static atoms grouped by
    arity; for each fluent closure, its codes by colour and the goal's closure as pair codes."""

    def __init__(self, g: TaskGraphs) -> None:
        task, code = g.task, g.vocab.code_index
        self.g, self.n = g, len(task.atoms)
        self.nbytes = (self.n + 7) // 8
        self.pred_index = preds = {p: i for i, p in enumerate(g.vocab.predicates)}
        width = max([*g.vocab.predicates.values(), 2])
        # Filled per atom on first sight (`fill`), not for every atom of the task up front: ferry hard p19 has
        # 232,221 atoms (1.6 s in Python), a state a few thousand of them, a step changes a handful.
        self.known = np.zeros(self.n, dtype=bool)
        self.arity = np.full(self.n, -1, dtype=np.int64)
        self.pred = np.full(self.n, -1, dtype=np.int64)
        self.code_true = np.zeros(self.n, dtype=np.int64)
        self.code_unachieved = np.zeros(self.n, dtype=np.int64)
        self.args = np.zeros((self.n, width), dtype=np.int64)
        self.arities = sorted({k for k in g.vocab.predicates.values() if k > 0})
        self.goal_ids = np.array(sorted(g.goal_pos), dtype=np.int64)
        self.fill(self.goal_ids)
        by_arity: dict[int, tuple[list[int], list[tuple[int, ...]]]] = {}
        nullary = []
        for c, args in g.static:
            if not args:
                nullary.append(c)
                continue
            codes, rows = by_arity.setdefault(len(args), ([], []))
            codes.append(c)
            rows.append(args)
        self.static = {k: (np.array(c, dtype=np.int64), np.array(r, dtype=np.int64)) for k, (c, r) in by_arity.items()}
        self.static_nullary = np.array(nullary, dtype=np.int64)
        n_obj = len(g.types)
        self.closures = {p: (preds[p], np.array([code[(p + "+", c)] for c in range(len(COLOURS))], dtype=np.int64))
                         for p in g.fluent_closures}
        self.goal_closure = {p: np.array(sorted(a * n_obj + b for a, b in g._goal_closures[p]), dtype=np.int64)
                             for p in g.fluent_closures}

    def fill(self, ids: np.ndarray) -> None:
        """The rows of the atoms `ids` not seen before."""
        g, code, preds = self.g, self.g.vocab.code_index, self.pred_index
        for i in ids[~self.known[ids]].tolist():
            self.known[i] = True
            pred, *names = g.task.atoms[i]
            if not all(o in g.obj_index for o in names):
                continue  # never true in a state the engine makes; encode() says so if it is
            colour = ACHIEVED if i in g.goal_pos else VIOLATED if i in g.goal_neg else STATE
            self.arity[i], self.pred[i] = len(names), preds[pred]
            self.code_true[i], self.code_unachieved[i] = code[(pred, colour)], code[(pred, UNACHIEVED)]
            self.args[i, :len(names)] = [g.obj_index[o] for o in names]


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


def _closure_codes(edges: np.ndarray, n: int) -> np.ndarray:
    """The transitive closure of the relation `edges` ((E, 2) object indices) as sorted pair codes a * n + b;
    empty if it has a cycle (as `_closure`'s None). Boolean matrix squaring over the objects that occur, a few
    BLAS products instead of a walk per object in Python (blocksworld: towers of a hundred blocks)."""
    if not len(edges):
        return np.zeros(0, dtype=np.int64)
    flat = np.sort(edges.reshape(-1))
    nodes = flat[np.r_[True, flat[1:] != flat[:-1]]]  # np.unique's first call imports numpy.ma: 50 ms of a plan
    local = np.searchsorted(nodes, edges)
    if _functional(local[:, 0]):
        return _chain_closure(local, nodes, n)
    if len(nodes) > 1500:  # a matrix product per doubling would cost more than the walk
        closure = _closure([tuple(e) for e in edges.tolist()])
        return np.array(sorted(a * n + b for a, b in closure or ()), dtype=np.int64)
    m = np.zeros((len(nodes), len(nodes)), dtype=np.float32)
    m[local[:, 0], local[:, 1]] = 1.0
    while True:
        nxt = np.minimum(m + m @ m, 1.0)
        if np.array_equal(nxt, m):
            break
        m = nxt
    if m.diagonal().any():
        return np.zeros(0, dtype=np.int64)
    a, b = np.nonzero(m)
    return nodes[a] * n + nodes[b]


def _functional(sources: np.ndarray) -> bool:
    """Whether no object occurs twice as a source (each has at most one successor: blocksworld's `on`)."""
    ordered = np.sort(sources)
    return not (ordered[1:] == ordered[:-1]).any()


def _chain_closure(local: np.ndarray, nodes: np.ndarray, n: int) -> np.ndarray:
    """`_closure_codes` of a relation where every object has at most one successor, by following all the chains
    a link at a time (as many numpy steps as the longest chain has links: blocksworld hard, towers of up to a
    hundred blocks, ~1 ms instead of ~6 ms of matrix squaring a greedy step). A cycle: empty, as a walk finds."""
    succ = np.full(len(nodes), -1, dtype=np.int64)
    succ[local[:, 0]] = local[:, 1]
    starts, reached = local[:, 0], local[:, 1]
    found = []
    while len(starts):
        if (starts == reached).any():  # back where it began: every chain into a cycle reaches it in time
            return np.zeros(0, dtype=np.int64)
        found.append(nodes[starts] * n + nodes[reached])
        reached = succ[reached]
        keep = reached >= 0
        starts, reached = starts[keep], reached[keep]
    return np.sort(np.concatenate(found))


def _member(values: np.ndarray, sorted_set: np.ndarray) -> np.ndarray:
    """Which of `values` occur in the sorted array `sorted_set` (np.isin without its numpy.ma import)."""
    if not len(sorted_set):
        return np.zeros(len(values), dtype=bool)
    at = np.minimum(np.searchsorted(sorted_set, values), len(sorted_set) - 1)
    return sorted_set[at] == values
