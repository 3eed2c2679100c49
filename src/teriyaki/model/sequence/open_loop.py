"""The paper's own setting: open-loop plan generation with the sequence model.

The model reads the problem once (the same prompt as the state-fed model's first step: the goal and the
fluent part of `:init`) and writes the whole plan, `( action args ) ( action args ) ... END`, tracking the
state itself; nothing is fed back between actions (one key/value cache runs through the whole plan).

Decoding modes, both streaming:
* free (the paper's setting): any token; an action is read when its `)` is written; the engine only
  judges (a malformed or inapplicable action makes the plan invalid and ends it); END ends the plan,
  which is valid if the goal then holds;
* masked: the engine tracks the state only to allow the tokens of applicable actions that do not return
  to a visited state; the model still never sees the state. The plan ends when the goal holds.
Fallback as for the state-fed model: a symbolic planner completes a plan that stops short (never on top
of an invalid prefix).
"""

from __future__ import annotations

import numpy as np

from ...pddl import GroundAction
from .encoding import StepEncoder
from .planner import NeuralPlanner, SequenceStream
from .tokenizer import END, Tokenizer

SETTING = "open-loop"


def encode_open_loop(pairs: list, tok: Tokenizer, tag: str) -> list[tuple[list[int], list[int]]]:
    """One sample per pair: (the problem's prompt, the whole plan then END)."""
    out = []
    end = tok.index[END]
    for p in pairs:
        enc = StepEncoder(tok, p.task, tag)
        out.append((enc.prompt(p.task.init), [t for a in p.plan for t in enc.action(a)] + [end]))
    return out


class OpenLoopStream(SequenceStream):
    """The sequence loop with open-loop steps: the prompt is fed once, then one cache runs through the
    plan; a revisited state does not end the plan (the model writes on, as the paper's did)."""

    stop_on_revisit = False

    def _step(self, enc: StepEncoder, visited: set[int]) -> tuple[GroundAction | None, str]:
        if not hasattr(self, "_pending"):
            self._pending = enc.prompt(self.state)  # the problem: the only tokens the engine ever writes
            self._cache, self._fed = None, 0
        try:
            return (self._masked_step if self.planner.mask else self._free_step)(enc, visited, self._block_size())
        except ValueError:  # the sequence outgrew the model's block size
            return None, "max-steps"

    def _block_size(self) -> int:
        """How many tokens the model's context holds (numpy and torch models name it differently)."""
        model = self.planner.model
        return getattr(model, "block_size", None) or model.config.block_size

    def _logits(self, block: int) -> np.ndarray:
        if self._fed + len(self._pending) > block:
            raise ValueError("block size")
        logits, self._cache = self.planner.model.step(self._pending, self._cache)
        self._fed += len(self._pending)
        self._pending = []
        return logits

    def _masked_step(self, enc: StepEncoder, visited: set[int], block: int) -> tuple[GroundAction | None, str]:
        root = self._action_trie(enc, visited)
        if not root.children:
            return None, "no-action"
        node = root
        while node.action is None:
            if len(node.children) == 1:  # the only continuation: fed to the model later, in one batch
                t = next(iter(node.children))
            else:
                logits = self._logits(block)
                allowed = list(node.children)
                t = allowed[int(np.argmax(logits[allowed]))]
            self._pending.append(t)
            node = node.children[t]
        return node.action, ""

    def _free_step(self, enc: StepEncoder, visited: set[int], block: int) -> tuple[GroundAction | None, str]:
        task, tok = self.task, self.planner.tok
        out: list[int] = []
        while True:
            t = int(np.argmax(self._logits(block)))
            self._pending.append(t)
            if t == tok.end and not out:
                return None, "goal" if task.is_goal(self.state) else "end-token"
            out.append(t)
            if t == tok.close or t == tok.end or len(out) > 24:
                break
        words = tok.decode(out).split()
        action = None
        if len(words) >= 3 and words[0] == "(" and words[-1] == ")":
            action = task.find_action(words[1], tuple(words[2:-1]))
        s = self.summary
        if action is None:
            s.valid, s.error = False, f"malformed action: {' '.join(words)}"
            return None, "malformed"
        if not task.is_applicable(self.state, action):
            s.valid, s.error = False, f"inapplicable action {action}"
            return None, "inapplicable"
        return action, ""


class OpenLoopPlanner(NeuralPlanner):
    """Same model files and options as `NeuralPlanner`; plans open-loop."""

    stream_type = OpenLoopStream
