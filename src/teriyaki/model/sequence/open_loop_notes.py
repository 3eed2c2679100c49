"""Open-loop with the model's own notes: after each action the model writes the state it expects to follow
(`:state` and the fluent atoms, in the state-fed prompt's canonical format), then the next action.

Still open-loop: the model reads the problem once and the engine never writes a token; the notes are the
model's own belief, chain-of-thought style, so that the next action is decided from an explicit state
rather than from the whole plan so far (state tracking is what the plain open-loop model gets wrong). The
notes are not plan output: the stream yields actions only. Free decoding consults the engine only to
judge each finished action, as `open_loop.py` does; masked decoding masks action tokens only (a note is
the model's own, never corrected by the engine). Label results "open-loop + notes".
"""

from __future__ import annotations

import numpy as np

from ...pddl import GroundAction
from .encoding import StepEncoder
from .open_loop import OpenLoopPlanner, OpenLoopStream
from .tokenizer import END, Tokenizer

SETTING = "open-loop-notes"
MAX_NOTE_TOKENS = 256  # a note longer than this is runaway output: the next step starts anyway


def encode_open_loop_notes(pairs: list, tok: Tokenizer, tag: str) -> list[tuple[list[int], list[int]]]:
    """One sample per pair: (the problem's prompt, each action followed by the state after it, then END)."""
    out = []
    end = tok.index[END]
    for p in pairs:
        enc = StepEncoder(tok, p.task, tag)
        state, target = p.task.init, []
        for a in p.plan:
            state = p.task.apply(state, a)
            target += enc.action(a) + enc.state(state)
        out.append((enc.prompt(p.task.init), target + [end]))
    return out


class OpenLoopNotesStream(OpenLoopStream):
    """The open-loop loop, with the model's note written (by the model, greedily) after every action."""

    _saved: np.ndarray | None = None  # the note's last logits: the model's prediction of the next step's first token

    def _step(self, enc: StepEncoder, visited: set[int]) -> tuple[GroundAction | None, str]:
        action, reason = super()._step(enc, visited)
        if action is not None:
            try:
                self._write_note(enc, self._block_size())
            except ValueError:  # the block is full: the next step stops at max-steps
                pass
        return action, reason

    def _write_note(self, enc: StepEncoder, block: int) -> None:
        tok = self.planner.tok
        ends = {tok.index["("], tok.end}
        self._pending.append(enc.state_marker)  # the format's only continuation after an action's `)`
        for _ in range(MAX_NOTE_TOKENS):
            logits = self._logits(block)
            t = int(np.argmax(logits))
            if t in ends:  # the next action (or END) starts: its token is decided by the next step
                self._saved = logits
                return
            self._pending.append(t)

    def _logits(self, block: int) -> np.ndarray:
        if not self._pending and self._saved is not None:
            out, self._saved = self._saved, None
            return out
        self._saved = None
        return super()._logits(block)


class OpenLoopNotesPlanner(OpenLoopPlanner):
    """Same model files and options as `NeuralPlanner`; plans open-loop, writing its own state notes."""

    stream_type = OpenLoopNotesStream
