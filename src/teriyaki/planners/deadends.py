"""Dead ends that the delete relaxation cannot see: the state equation over the actions still reachable.

FF's relaxed plan lets one consumed resource serve every use (spanner: one spanner tightens every nut, though
`usable` is deleted by the first and added by nothing), so a state where the man has walked past the spanners
he needs looks solvable to FF. The state equation counts instead: for every atom p, in any plan from state s,

    sum over actions a of  change(a, p) * Y_a  >=  [p in goal] - [p in s]

where Y_a >= 0 is how often a is used and change(a, p) is the most a can raise p: +1 if it adds p without
requiring it, -1 if it requires and deletes p, 0 otherwise. Only actions whose preconditions are reachable in
the delete relaxation from s take part (a spanner behind the man cannot be picked up). No solution, not even a
fractional one: no plan exists, a dead end (sound: every real plan is a solution). The LP is given to HiGHS
(`highspy`, its own binding: 25 ms to import where scipy's linprog costs 0.8 s, most of a 1 s first plan) once
per task; a state changes only the bounds (columns of unreachable actions fixed at 0, the rows' right-hand
sides), so each test re-solves from the last basis. Callers use it where it pays: `RelationalPlanner.choose`
on the successor it is about to take, in tasks that have resources to run out of.

Only for STRIPS tasks with no conditional effects (`applies_to`); negative preconditions are ignored (a
relaxation, still sound).
"""

from __future__ import annotations

import numpy as np

from ..pddl import Task, TeriyakiError, atom_ids
from .compiled_ff import CompiledFF, make_ff

FIRST_LP_S = 1.0  # seconds for the first solve of a task's LP (sokoban medium p15: 0.5 s, 3,146 iterations)
LP_S = 0.1  # for each later one, which starts from the last basis (spanner hard p10: 5-13 ms)


class StateEquation:
    """`dead_end(state)`: whether the state equation proves that no plan from `state` exists."""

    def __init__(self, task: Task) -> None:
        try:
            import highspy  # noqa: PLC0415 (only where the test is used)
        except ImportError:
            raise TeriyakiError("the dead-end test needs highspy (pip install highspy)") from None
        self.n = n = len(task.atoms)
        self.nbytes = (n + 7) // 8
        actions = task.actions
        self.goal = np.zeros(n, dtype=np.float64)
        self.goal[atom_ids(task.goal.pos)] = 1.0
        pre_counts = [len(a.pre_atoms) for a in actions]
        self.pre_atoms = np.fromiter((p for a in actions for p in a.pre_atoms), dtype=np.int64,
                                     count=sum(pre_counts))
        self.pre_owner = np.repeat(np.arange(len(actions)), pre_counts)
        starts, index, value, add_atom, add_owner = [0], [], [], [], []
        for a in actions:  # one column per action: its change(a, p) for every atom it can change
            pre, adds = set(a.pre_atoms), set(a.add_atoms)
            column = {p: 1.0 for p in a.add_atoms if p not in pre}
            column.update((p, -1.0) for p in a.del_atoms if p in pre and p not in adds)
            index += sorted(column)
            value += [column[p] for p in sorted(column)]
            starts.append(len(index))
            add_atom += a.add_atoms
            add_owner += [a.id] * len(a.add_atoms)
        self.add_atom = np.array(add_atom, dtype=np.int64)
        self.add_owner = np.array(add_owner, dtype=np.int64)
        self.m = m = len(actions)
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = m, n
        lp.col_cost_ = np.zeros(m)
        lp.col_lower_, lp.col_upper_ = np.zeros(m), np.full(m, highspy.kHighsInf)
        lp.row_lower_, lp.row_upper_ = np.zeros(n), np.full(n, highspy.kHighsInf)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.array(starts, dtype=np.int32)
        lp.a_matrix_.index_ = np.array(index, dtype=np.int32)
        lp.a_matrix_.value_ = np.array(value, dtype=np.float64)
        self._highs = h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("presolve", "off")  # re-solves start from the last basis; presolve would drop it
        h.passModel(lp)
        self._infeasible = (highspy.HighsModelStatus.kInfeasible, highspy.HighsModelStatus.kUnboundedOrInfeasible)
        self._inf = highspy.kHighsInf
        self._rows = np.arange(n, dtype=np.int32)
        self._usable = np.ones(m, dtype=bool)  # the columns' bounds as HiGHS has them: only changes are sent
        ff = make_ff(task)  # the FF kernel the planner's searches share: its C reachability where built
        self._kernel = ff if isinstance(ff, CompiledFF) and ff.n_ops == m else None
        self.calls = self.found = 0  # tests made, dead ends found

    @staticmethod
    def applies_to(task: Task) -> bool:
        """STRIPS without conditional effects, and some atom that an action deletes and none adds (a resource
        that can run out): elsewhere the test finds nothing the relaxation does not, at an LP per call."""
        if task.axioms is not None or any(a.cond_effects for a in task.actions):
            return False
        added = {p for a in task.actions for p in a.add_atoms}
        return any(p not in added for a in task.actions for p in a.del_atoms)

    def reachable_actions(self, state: int) -> np.ndarray:
        """The actions whose preconditions the delete relaxation reaches from `state` (a boolean mask)."""
        if self._kernel is not None:
            return np.frombuffer(self._kernel.reachable_operators(state), dtype=np.uint8).astype(bool)
        reached = self._bits(state).astype(bool)
        while True:
            missing = np.bincount(self.pre_owner[~reached[self.pre_atoms]], minlength=self.m)
            usable = missing == 0
            new = reached.copy()
            new[self.add_atom[usable[self.add_owner]]] = True
            if (new == reached).all():
                return usable
            reached = new

    def dead_end(self, state: int) -> bool:
        self.calls += 1
        usable = self.reachable_actions(state)
        need = self.goal - self._bits(state)  # [p in goal] - [p in s]
        h = self._highs
        changed = np.flatnonzero(usable != self._usable).astype(np.int32)
        if len(changed):
            h.changeColsBounds(len(changed), changed, np.zeros(len(changed)),
                               np.where(usable[changed], self._inf, 0.0))
            self._usable = usable
        h.changeRowsBounds(self.n, self._rows, need, np.full(self.n, self._inf))
        # HiGHS's time limit is on its clock over all runs: each run gets its own share from now on. The first
        # solve (no basis yet) may take longer; an LP cut short proves nothing, so the state counts as open.
        h.setOptionValue("time_limit", h.getRunTime() + (FIRST_LP_S if self.calls == 1 else LP_S))
        h.run()
        dead = h.getModelStatus() in self._infeasible
        self.found += dead
        return bool(dead)

    def _bits(self, state: int) -> np.ndarray:
        bits = np.unpackbits(np.frombuffer(state.to_bytes(self.nbytes, "little"), np.uint8), bitorder="little")
        return bits[: self.n].astype(np.float64)
