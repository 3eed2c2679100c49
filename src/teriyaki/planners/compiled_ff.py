"""The FF heuristic on the compiled kernel (`_ffcore.c`), with the numpy version as the fallback.

Same operators, costs, tie-breaking and results as `relaxed.FF` (tests/test_compiled_ff.py compares them
state by state on all ten IPC domains); per state it runs a generalised Dijkstra that stops once every
goal atom's cost is final, instead of numpy passes over every operator per relaxed layer: 9.3 ms -> see
docs/hard_sizes.md for the measured rates. `make_ff(task)` picks the kernel: the compiled one when the
extension was built at install time (a C compiler was there), else numpy; TERIYAKI_FF=c|numpy forces one.
"""

from __future__ import annotations

import os
import weakref
from array import array

from ..pddl import Task, TeriyakiError
from .relaxation import AXIOM, relaxed_task
from .relaxed import FF, INF, operator_weights

try:
    from ._ffcore import FFCore
except ImportError:  # built without a C compiler: the numpy kernel serves
    FFCore = None


def compiled_available() -> bool:
    """Whether the C kernel (`_ffcore`, built by `pip install -e .`) is importable."""
    return FFCore is not None


class CompiledFF:
    """`evaluate(state)` -> (relaxed plan length or inf, ids of the helpful actions), as `relaxed.FF`."""

    kernel = "c"

    def __init__(self, task: Task, cost_type: str = "one") -> None:
        if FFCore is None:
            raise TeriyakiError("the compiled FF kernel (teriyaki.planners._ffcore) is not built: reinstall with a "
                                "C compiler present (pip install -e .), or set TERIYAKI_FF=numpy")
        rt = self.relaxed = relaxed_task(task)
        pre_lists, adds, owner = rt.pre_lists, rt.adds, rt.owner
        self.n = rt.size
        self.nbytes = (self.n + 7) // 8
        pre_starts, pre_atoms = _csr(pre_lists)
        add_starts, add_atoms = _csr(adds)
        goal = array("i", dict.fromkeys(rt.goal))  # distinct, in order
        weights = operator_weights(task, owner, cost_type)
        self._core = FFCore(self.n, pre_starts, pre_atoms, add_starts, add_atoms, array("i", owner), goal,
                            array("i", weights) if any(w != 1 for w in weights) else None)
        self.goal_neg = rt.goal_neg_unseen
        self.n_ops = len(owner)

    def __call__(self, state: int) -> float:
        return self.evaluate(state)[0]

    def reachable_operators(self, state: int) -> bytearray:
        """One byte per relaxed operator (`relaxation.RelaxedTask`'s order): 1 where the delete relaxation reaches its
        preconditions from `state`."""
        out = bytearray(self.n_ops)
        self._core.reachable(self.relaxed.extend(state).to_bytes(self.nbytes, "little"), out)
        return out

    def evaluate(self, state: int) -> tuple[float, set[int]]:
        """FF's heuristic value of `state` (INF if the goal is relaxed-unreachable) and its helpful actions' ids."""
        h, helpful = self._core.evaluate(self.relaxed.extend(state).to_bytes(self.nbytes, "little"))
        if h < 0:
            return INF, set()
        # A negative goal atom that holds needs at least one more action (as relaxed.FF).
        return float(h + bool(state & self.goal_neg)), set(helpful) - {AXIOM}


# Kernels per task, built once: building one costs ~1 s per 100,000 ground actions (transport hard p07: 5 s), and
# plan-task asks for one to judge the policy's pace and again for the fallback search. Both kernels keep no state
# between evaluations (the C one's scratch is used under the GIL), so one serves every search of its task.
_KERNELS: weakref.WeakKeyDictionary[Task, dict[str, CompiledFF | FF]] = weakref.WeakKeyDictionary()


def make_ff(task: Task, cost_type: str = "one") -> CompiledFF | FF:
    """The FF kernel TERIYAKI_FF asks for: `auto` (default: compiled where built, else numpy), `c` (compiled,
    an error where it was not built) or `numpy`; built once per task and cost type (relaxed.operator_weights)."""
    choice = os.environ.get("TERIYAKI_FF", "auto")
    if choice not in ("auto", "c", "numpy"):
        raise TeriyakiError(f"TERIYAKI_FF={choice!r}: expected auto, c or numpy")
    kind = "c" if choice == "c" or (choice == "auto" and FFCore is not None) else "numpy"
    kernels = _KERNELS.setdefault(task, {})
    key = kind if cost_type == "one" else f"{kind}-{cost_type}"
    if key not in kernels:
        kernels[key] = CompiledFF(task, cost_type) if kind == "c" else FF(task, cost_type)
    return kernels[key]


def _csr(lists: list[list[int]]) -> tuple[array, array]:
    starts, flat = array("i", [0]), array("i")
    for items in lists:
        flat.extend(items)
        starts.append(len(flat))
    return starts, flat
