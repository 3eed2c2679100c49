"""The FF heuristic (Hoffmann & Nebel 2001) over the delete relaxation, vectorised with numpy.

Why numpy: the IPC tasks ground to thousands of actions (childsnack medium p01: 6756 applicable in the
initial state alone), so a per-action Python loop per state would dominate the search. Here one state
costs a few array passes per relaxed layer.

Relaxed operators: every ground action gives one (positive preconditions -> add effects); every
conditional effect gives one more (action preconditions + effect condition -> its adds). Negative
preconditions and non-conjunctive conditions are dropped (a relaxation: h stays a valid estimate and
infinity still proves a dead end, because the relaxed problem is easier than the real one).
Costs follow h_add; the relaxed plan takes each atom's cheapest achiever (FD's `ff()` does the same). An
operator costs its action's cost + 1 where the task has a metric (as lama-first), else 1; axiom rules cost 0;
h is the summed cost of the relaxed plan's operators.
"""

from __future__ import annotations

import numpy as np

from ..pddl import Task, atom_ids

INF = float("inf")
AXIOM = -1  # the owner of a relaxed operator that stands for an axiom rule, not an action


def relaxed_operators(task: Task) -> tuple[list[list[int]], list[list[int]], list[int]]:
    """The unary relaxed operators: (precondition atoms, add atoms, owning action id) per operator, one per
    ground action and one more per conditional effect (action preconditions + effect condition), then one per
    ground axiom rule (its condition's positive atoms -> the derived atom; owner -1: no action to prefer)."""
    pre_lists, adds, owner = [], [], []
    for a in task.actions:
        base = list(a.pre_atoms)
        pre_lists.append(base)
        adds.append(list(a.add_atoms))
        owner.append(a.id)
        for ce in a.cond_effects:
            pre_lists.append(sorted(set(base) | set(atom_ids(ce.cond.pos))))
            adds.append(atom_ids(ce.add))
            owner.append(a.id)
    for head, cond in task.axioms.rules() if task.axioms is not None else ():
        pre_lists.append(atom_ids(cond.pos))
        adds.append([head])
        owner.append(AXIOM)
    return pre_lists, adds, owner


def operator_weights(task: Task, owner: list[int]) -> list[int]:
    """Each relaxed operator's cost in h_add and in the relaxed plan: 1 for an action where the task counts steps;
    its cost + 1 where the task has a metric (lama's `plusone`: zero-cost actions still count); 0 for an axiom."""
    if task.metric:
        costs = [round(a.cost) + 1 for a in task.actions]
        return [0 if o == AXIOM else costs[o] for o in owner]
    return [0 if o == AXIOM else 1 for o in owner]


class FF:
    """`h(state)` = length of a relaxed plan (inf = dead end); `evaluate` also returns the preferred
    (helpful) actions: applicable actions that the relaxed plan starts with."""

    kernel = "numpy"

    def __init__(self, task: Task) -> None:
        self.n = n = len(task.atoms)
        pre_lists, adds, owner = relaxed_operators(task)
        # Every operator also needs the always-true atom n, so no precondition list is empty (reduceat).
        self.pre_atoms = np.array([i for p in pre_lists for i in (*p, n)], dtype=np.int32)
        self.pre_starts = np.cumsum([0] + [len(p) + 1 for p in pre_lists[:-1]], dtype=np.int32)
        self.owner = np.array(owner, dtype=np.int32)
        self.weight = np.array(operator_weights(task, owner), dtype=np.float64)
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

