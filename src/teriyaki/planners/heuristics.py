"""Domain-independent heuristics as small classes (pyperplan style): `h(state) -> int`."""

from __future__ import annotations

from ..pddl import Task


class GoalCount:
    """Number of goal literals not yet satisfied (cheap: two popcounts)."""

    def __init__(self, task: Task) -> None:
        self.pos, self.neg = task.goal.pos, task.goal.neg

    def __call__(self, state: int) -> int:
        return (self.pos & ~state).bit_count() + (self.neg & state).bit_count()


HEURISTICS = {"goalcount": GoalCount}
