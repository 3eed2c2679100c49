"""The FF heuristic (Hoffmann & Nebel 2001) over the delete relaxation, vectorised with numpy.

Why numpy: the IPC tasks ground to thousands of actions (childsnack medium p01: 6756 applicable in the
initial state alone), so a per-action Python loop per state would dominate the search. Here one state
costs a few array passes per relaxed layer.

Relaxed operators: every ground action gives one (positive preconditions -> add effects); every
conditional effect gives one more (action preconditions + effect condition -> its adds). Negative
preconditions and non-conjunctive conditions are dropped (a relaxation: h stays a valid estimate and
infinity still proves a dead end, because the relaxed problem is easier than the real one).
Costs follow h_add; the relaxed plan takes each atom's cheapest achiever (FD's `ff()` does the same). An
operator costs 1 (lama-first's cost_type=one) or its action's cost + 1 (`plusone`); axiom rules cost 0; h is
the summed cost of the relaxed plan's operators.
"""

from __future__ import annotations

import numpy as np

from ..pddl import Task, atom_ids

INF = float("inf")
AXIOM = -1  # the owner of a relaxed operator that stands for an axiom rule, not an action


def relaxed_operators(task: Task) -> tuple[list[list[int]], list[list[int]], list[int]]:
    """The unary relaxed operators: (precondition atoms, add atoms, owning action id) per operator: one per ground
    action and disjunct of its precondition, one more per conditional effect and disjunct of its condition (action
    preconditions included), then one per ground axiom rule (owner -1: no action to prefer). A precondition's
    disjunctions are split (up to MAX_DISJUNCTS; beyond, only its top-level atoms count), so that an ADL action's
    relaxation still needs what some disjunct needs; negative literals are dropped."""
    pre_lists, adds, owner = [], [], []
    for a in task.actions:
        bases = [list(a.pre_atoms)] if a.plain else [sorted(d) for d in _disjunct_atoms(a.pre_formula)]
        for base in bases:
            pre_lists.append(base)
            adds.append(list(a.add_atoms))
            owner.append(a.id)
            for ce in a.cond_effects:
                for cond in _condition_atoms(ce.cond):
                    pre_lists.append(sorted(set(base) | cond))
                    adds.append(atom_ids(ce.add))
                    owner.append(a.id)
    for head, cond in task.axioms.rules() if task.axioms is not None else ():
        for atoms in _condition_atoms(cond):
            pre_lists.append(sorted(atoms))
            adds.append([head])
            owner.append(AXIOM)
    return pre_lists, adds, owner


MAX_DISJUNCTS = 8  # relaxed operators per action (or effect) from splitting its condition's disjunctions


def _condition_atoms(c: object) -> list[set[int]]:
    """The positive atoms of a ground Condition per disjunct (its masks, and its general part split)."""
    pos = set(atom_ids(c.pos))
    if c.rest is None:
        return [pos]
    return [pos | d for d in _disjunct_atoms(c.rest)]


def _disjunct_atoms(g: tuple) -> list[set[int]]:
    """The positive atoms of each disjunct of a ground formula (negation normal form: `not` only on atoms, which
    the relaxation drops); one disjunct of the top-level atoms where there would be more than MAX_DISJUNCTS."""
    out = _dnf(g)
    if out is None:
        parts = g[1] if g[0] == "and" else (g,)
        return [{x[1] for x in parts if x[0] == "atom"}]
    return out or [set()]  # unsatisfiable: kept with no precondition (the grounder already dropped what it could)


def _dnf(g: tuple) -> list[set[int]] | None:
    kind = g[0]
    if kind == "atom":
        return [{g[1]}]
    if kind in ("not", "true"):
        return [set()]
    if kind == "false":
        return []
    if kind == "or":
        out: list[set[int]] = []
        for x in g[1]:
            d = _dnf(x)
            if d is None or len(out) + len(d) > MAX_DISJUNCTS:
                return None
            out.extend(d)
        return out
    acc: list[set[int]] = [set()]  # "and"
    for x in g[1]:
        d = _dnf(x)
        if d is None or len(acc) * len(d) > MAX_DISJUNCTS:
            return None
        acc = [a | b for a in acc for b in d]
    return acc


COST_TYPES = ("one", "plusone")


def operator_weights(task: Task, owner: list[int], cost_type: str = "one") -> list[int]:
    """Each relaxed operator's cost in h_add and in the relaxed plan, 0 for an axiom rule. `one` (lama-first's
    cost_type=one, the default): 1 per action whatever its cost; `plusone`: its cost + 1 where the task has a
    metric (LAMA's later iterations). Measured on data-network p01 (costs 0-100): `plusone` no plan in 40 s
    (118,240 expansions), `one` a plan in 4.8 s (cost 767; lama-first's 732)."""
    if cost_type not in COST_TYPES:
        raise ValueError(f"cost_type {cost_type!r}: expected one of {COST_TYPES}")
    if task.metric and cost_type == "plusone":
        costs = [round(a.cost) + 1 for a in task.actions]
        return [0 if o == AXIOM else costs[o] for o in owner]
    return [0 if o == AXIOM else 1 for o in owner]


class FF:
    """`h(state)` = length of a relaxed plan (inf = dead end); `evaluate` also returns the preferred
    (helpful) actions: applicable actions that the relaxed plan starts with."""

    kernel = "numpy"

    def __init__(self, task: Task, cost_type: str = "one") -> None:
        self.n = n = len(task.atoms)
        pre_lists, adds, owner = relaxed_operators(task)
        # Every operator also needs the always-true atom n, so no precondition list is empty (reduceat).
        self.pre_atoms = np.array([i for p in pre_lists for i in (*p, n)], dtype=np.int32)
        self.pre_starts = np.cumsum([0] + [len(p) + 1 for p in pre_lists[:-1]], dtype=np.int32)
        self.owner = np.array(owner, dtype=np.int32)
        self.weight = np.array(operator_weights(task, owner, cost_type), dtype=np.float64)
        self.op_pre = pre_lists
        edges = sorted((atom, op) for op, add in enumerate(adds) for atom in add)
        self.edge_atom = np.array([e[0] for e in edges], dtype=np.int32)
        self.edge_op = np.array([e[1] for e in edges], dtype=np.int32)
        starts = np.flatnonzero(np.r_[True, self.edge_atom[1:] != self.edge_atom[:-1]]) if edges else np.array([], int)
        self.group_starts = starts
        self.achieved = self.edge_atom[starts]  # atoms with at least one achiever, ascending
        self.achieved_list = self.achieved.tolist()
        self.group_sizes = np.diff(np.r_[starts, len(edges)])
        self.edge_index = np.arange(len(edges))
        self.goal = atom_ids(task.goal.pos)
        self.goal_neg = task.goal.neg
        self.nbytes = (n + 7) // 8

    def _costs(self, state: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h_add cost per atom, per operator, and each achieved atom's cheapest achiever (op index)."""
        bits = np.unpackbits(np.frombuffer(state.to_bytes(self.nbytes, "little"), np.uint8), bitorder="little")
        cost = np.append(np.where(bits[: self.n] == 1, 0.0, INF), 0.0)
        if not len(self.edge_op):
            return cost, self.weight.copy(), np.zeros(0, dtype=np.int32)
        while True:
            op_cost = np.add.reduceat(cost[self.pre_atoms], self.pre_starts) + self.weight
            edge_cost = op_cost[self.edge_op]
            best = np.minimum.reduceat(edge_cost, self.group_starts)
            old = cost[self.achieved]
            new = np.minimum(old, best)
            if np.array_equal(new, old):
                break
            cost[self.achieved] = new
        # First edge of each atom's group whose cost is the group's minimum.
        position = np.where(edge_cost == np.repeat(best, self.group_sizes), self.edge_index, len(edge_cost))
        first = np.minimum.reduceat(position, self.group_starts)
        return cost, op_cost, self.edge_op[first]

    def __call__(self, state: int) -> float:
        return self.evaluate(state)[0]

    def evaluate(self, state: int) -> tuple[float, set[int]]:
        """(relaxed plan length or inf, ids of ground actions in the relaxed plan applicable in `state`)."""
        cost_array, op_cost, best_op = self._costs(state)
        cost = cost_array.tolist()
        if any(cost[g] == INF for g in self.goal):
            return INF, set()
        supporter = dict(zip(self.achieved_list, best_op.tolist()))
        marked: set[int] = set()
        stack = [g for g in self.goal if cost[g] > 0]
        done: set[int] = set()
        while stack:
            g = stack.pop()
            if g in done:
                continue
            done.add(g)
            op = supporter[g]
            if op not in marked:
                marked.add(op)
                stack.extend(p for p in self.op_pre[op] if cost[p] > 0)
        helpful = {int(self.owner[op]) for op in marked if op_cost[op] == self.weight[op]} - {AXIOM}
        # A negative goal atom that holds needs at least one more action; the relaxation cannot see which.
        return float(sum(self.weight[op] for op in marked) + bool(state & self.goal_neg)), helpful

