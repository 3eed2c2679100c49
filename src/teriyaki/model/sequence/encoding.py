"""How a planning step is shown to the model.

The model is a policy over the symbolic state the engine already computes. Each decision sees

    <bos> TAG :goal goal-literals :state fluents-true-now :plan  ->  ( action arg ... )  or  END

Atoms in the prompt are written without their parentheses (`angle_joint angle300 joint1`): every
predicate has a fixed arity, so they carry no information, and they would make the prompt 40% longer
(training time on a CPU is proportional to it). Actions keep them: they are PDDL output.

At the first step `:state` is exactly the fluent part of `:init`, so the first prompt carries what the
paper's prompt carries; after each action the engine (the shared simulator) writes the new state.
The teacher's plans are canonical optimal plans, i.e. a function of (state, goal), which this input
makes learnable. Fluents appear in a canonical order (predicate, then arguments from last to first:
`angle_joint ?a joint1` always sits before `angle_joint ?a joint2`), so positions carry meaning.
"""

from __future__ import annotations

import re

from ...pddl import GroundAction, Task
from .tokenizer import BOS, END, Tokenizer

TAGS = {True: "MACRO", False: "NO-MACRO"}


def _natural(s: str) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s))


class StepEncoder:
    """Per-task cache of the token ids of every atom and action, and the canonical atom order."""

    def __init__(self, tok: Tokenizer, task: Task, tag: str) -> None:
        self.tok, self.task = tok, task
        self.head = [tok.index[BOS], tok.index[tag], tok.index[":goal"]]
        self._atom_tokens: dict[int, list[int]] = {}
        self._rank: dict[int, tuple] = {}
        self.goal = self._literals(task.goal.pos, task.goal.neg)
        self.plan_marker = tok.index[":plan"]
        self.state_marker = tok.index[":state"]
        self._actions: dict[int, list[int]] = {}

    def atom(self, i: int) -> list[int]:
        ids = self._atom_tokens.get(i)
        if ids is None:
            pred, *args = self.task.atoms[i]
            ids = self._atom_tokens[i] = self.tok.encode([pred, *args])
            self._rank[i] = (pred, *(_natural(a) for a in reversed(args)))
        return ids

    def _bits(self, mask: int) -> list[int]:
        out = []
        while mask:
            low = mask & -mask
            out.append(low.bit_length() - 1)
            mask ^= low
        for i in out:
            self.atom(i)
        return sorted(out, key=self._rank.__getitem__)

    def _literals(self, pos: int, neg: int) -> list[int]:
        ids = [t for i in self._bits(pos) for t in self.atom(i)]
        for i in self._bits(neg):
            ids += [self.tok.index["not"], *self.atom(i)]
        return ids

    def prompt(self, state: int) -> list[int]:
        """The step's prompt: tag, goal, `state`, then `:plan`."""
        return [*self.head, *self.goal, *self.state(state), self.plan_marker]

    def state(self, state: int) -> list[int]:
        """`:state` and the fluent atoms true in `state`, in canonical order."""
        return [self.state_marker, *(t for i in self._bits(state) for t in self.atom(i))]

    def action(self, a: GroundAction) -> list[int]:
        ids = self._actions.get(a.id)
        if ids is None:
            ids = self._actions[a.id] = self.tok.encode(["(", a.name, *a.args, ")"])
        return ids


def vocabulary(domain_actions: list[str], predicates: list[str], objects: set[str]) -> list[str]:
    return [*TAGS.values(), "not", END, *domain_actions, *predicates, *objects]
