"""The FF heuristic (Hoffmann & Nebel 2001) over the delete relaxation, vectorised with numpy.

Why numpy: the IPC tasks ground to thousands of actions (childsnack medium p01: 6756 applicable in the
initial state alone), so a per-action Python loop per state would dominate the search. Here one state
costs a few array passes per relaxed layer.

The relaxed facts and operators come from `relaxation.py` (negative conditions as "not p" facts, disjunctions
split, axioms as rules).
Costs follow h_add; the relaxed plan takes each atom's cheapest achiever (FD's `ff()` does the same). An
operator costs 1 (lama-first's cost_type=one) or its action's cost + 1 (`plusone`); axiom rules cost 0; h is
the summed cost of the relaxed plan's operators.
"""

from __future__ import annotations

import numpy as np

from ..pddl import Task
from .relaxation import AXIOM, relaxed_task

INF = float("inf")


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
        rt = self.relaxed = relaxed_task(task)
        self.n = n = rt.size
        pre_lists, adds, owner = rt.pre_lists, rt.adds, rt.owner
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
        self.goal = list(dict.fromkeys(rt.goal))
        self.goal_neg = rt.goal_neg_unseen
        self.nbytes = (n + 7) // 8

    def _costs(self, state: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h_add cost per atom, per operator, and each achieved atom's cheapest achiever (op index)."""
        facts = self.relaxed.extend(state)
        bits = np.unpackbits(np.frombuffer(facts.to_bytes(self.nbytes, "little"), np.uint8), bitorder="little")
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
        # Each action counts once, however many of its operators (conditional effects) the plan uses (as FD).
        counted = {int(self.owner[op]): self.weight[op] for op in marked}
        h = sum(w for o, w in counted.items() if o != AXIOM)
        return float(h + bool(state & self.goal_neg)), helpful

