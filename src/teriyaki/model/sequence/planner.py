"""The neural planner: greedy (temperature 0) decoding that streams one action at a time.

Masked decoding (default): before each token the decoder asks the shared simulator which actions
are applicable in the current state (and do not return to a state already visited), and allows only
tokens that continue one of them, so every emitted action is applicable by construction. Tokens that
are the only possible continuation are not decided by the model; they are fed to it in one batch.
Free decoding (`mask=False`): the model writes any token, and the plan is invalid as soon as a step
is malformed or inapplicable. Both modes are state-fed (the prompt of every step carries the engine's
current state), which is not the paper's open-loop setting (the problem read once, the plan written whole).
Fallback (default): if the model stops short of the goal, loops, or hits the step bound, a symbolic
planner completes the plan from the current state.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...domains import domain_tag, is_joint_bar
from ...pddl import DomainModel, GroundAction, TeriyakiError
from ..base import Planner, PlanStream
from .encoding import StepEncoder
from .tokenizer import Tokenizer


@dataclass
class _Trie:
    children: dict[int, _Trie] = field(default_factory=dict)
    action: GroundAction | None = None


class SequenceStream(PlanStream):
    """The sequence model's loop: one prompt per step with the engine's current state (state-fed)."""

    stop_on_revisit = True  # free state-fed decoding that returns to a state would go round in circles

    _prefix: tuple[list[int], object] = ([], None)  # the last prompt pass: its tokens and key/value cache

    def _prompt_pass(self, tokens: list[int]):
        """The model's step over a new prompt, reusing the keys and values of the part it shares with the
        previous step's prompt (the tag and goal always, the state up to its first changed atom) where the
        model can cut its cache (the numpy model): attention is causal, so those positions are unchanged."""
        model = self.planner.model
        old, cache = self._prefix
        n = 0
        if cache is not None and hasattr(model, "truncate"):
            limit = min(len(old), len(tokens)) - 1  # at least one token must run, for the logits
            while n < limit and old[n] == tokens[n]:
                n += 1
        logits, cache = model.step(tokens[n:], model.truncate(cache, n) if n else None)
        self._prefix = (tokens, cache)
        return logits, cache

    def _step(self, enc: StepEncoder, visited: set[int]) -> tuple[GroundAction | None, str]:
        """The next action (or None and why); the open-loop stream overrides this, not the loop."""
        return (self._masked_step if self.planner.mask else self._free_step)(enc, visited)

    def _run(self) -> Iterator[GroundAction]:
        p, task, s = self.planner, self.task, self.summary
        t0 = time.perf_counter()
        enc = StepEncoder(p.tok, task, p.tag)
        visited = {self.state}
        try:
            while True:
                if self._cancelled:
                    s.stop_reason = "cancelled"
                    return
                if p.mask and task.is_goal(self.state):
                    s.stop_reason = "goal"
                    break
                if s.model_actions >= p.max_steps:
                    s.stop_reason = "max-steps"
                    break
                action, reason = self._step(enc, visited)
                if action is None:
                    s.stop_reason = reason
                    break
                s.model_actions += 1
                yield self._emit(action, t0)
                if self.stop_on_revisit and self.state in visited:
                    s.stop_reason = "loop"  # only possible unmasked: the masked decoder avoids visited states
                    break
                visited.add(self.state)
            s.reached_goal = task.is_goal(self.state)
            if not s.reached_goal and s.valid and p.fallback is not None and not self._cancelled:
                yield from self._fallback(t0, p.fallback_time_limit)
        finally:
            s.total_s = time.perf_counter() - t0

    # -------------------------------------------------------------- one action, masked
    def _action_trie(self, enc: StepEncoder, visited: set[int]) -> _Trie:
        """The token trie of the actions applicable now that do not return to a visited state: the mask."""
        task, state = self.task, self.state
        root = _Trie()
        for a in task.applicable_actions(state):
            if task.apply(state, a) in visited:
                continue
            node = root
            for t in enc.action(a):
                node = node.children.setdefault(t, _Trie())
            node.action = a
        return root

    def _masked_step(self, enc: StepEncoder, visited: set[int]) -> tuple[GroundAction | None, str]:
        root = self._action_trie(enc, visited)
        if not root.children:
            return None, "no-action"
        model = self.planner.model
        pending = enc.prompt(self.state)
        cache = None  # no model step yet: the first one is the prompt's (with the tokens forced after it)
        node = root
        while node.action is None:
            if len(node.children) == 1:
                t = next(iter(node.children))
            else:
                logits, cache = model.step(pending, cache) if cache is not None else self._prompt_pass(pending)
                pending = []
                allowed = list(node.children)
                t = allowed[int(np.argmax(logits[allowed]))]
            pending.append(t)
            node = node.children[t]
        return node.action, ""

    # -------------------------------------------------------------- one action, free
    def _free_step(self, enc: StepEncoder, visited: set[int]) -> tuple[GroundAction | None, str]:
        p, task, tok = self.planner, self.task, self.planner.tok
        logits, cache = self._prompt_pass(enc.prompt(self.state))
        out: list[int] = []
        while True:
            t = int(np.argmax(logits))
            if t == tok.end and not out:
                return None, "end-token"
            out.append(t)
            if t == tok.close or t == tok.end or len(out) > 24:
                break
            logits, cache = p.model.step([t], cache)
        words = tok.decode(out).split()
        action = None
        if len(words) >= 3 and words[0] == "(" and words[-1] == ")":
            action = task.find_action(words[1], tuple(words[2:-1]))
        if action is None and words[1:2] and words[1] in task.domain.actions and words[-1] == ")":
            self.summary.valid = False
            self.summary.error = f"inapplicable action ({' '.join(words[1:-1])})"
            return None, "inapplicable"
        if action is None:
            self.summary.valid = False
            self.summary.error = f"malformed action: {' '.join(words)}"
            return None, "malformed"
        if not task.is_applicable(self.state, action):
            self.summary.valid = False
            self.summary.error = f"inapplicable action {action}"
            return None, "inapplicable"
        return action, ""


class NeuralPlanner(Planner):
    """The state-fed sequence model. `model` is `gpt.GPT` (torch: training, evaluation during training) or
    `gpt_numpy.NumpyGPT` (what `load` gives: no torch import, so a cold `teriyaki plan` starts in a fraction of
    the time)."""

    stream_type = SequenceStream

    def __init__(self, model, tok: Tokenizer, tag: str, mask: bool = True, fallback: str | None = "bfs",
                 max_steps: int = 64, fallback_time_limit: float | None = 60.0) -> None:
        self.model, self.tok, self.tag = model.eval() if hasattr(model, "eval") else model, tok, tag
        self.mask, self.fallback, self.max_steps = mask, fallback, max_steps
        self.fallback_time_limit = fallback_time_limit

    @classmethod
    def load(cls, path: str | Path, tag: str | None = None, backend: str = "numpy", **kw) -> NeuralPlanner:
        """The model saved at `path`; `backend` numpy (inference, no torch) or torch (training)."""
        if backend == "numpy":
            from .gpt_numpy import load_numpy_checkpoint as load  # noqa: PLC0415
        else:
            from .checkpoint import load_checkpoint as load  # noqa: PLC0415
        model, tok, meta = load(path)
        return cls(model, tok, tag or meta.get("tag", "MACRO"), **kw)

    @classmethod
    def from_checkpoint(cls, path: Path, domain: DomainModel, fallback: str | None, **options) -> NeuralPlanner:
        planner = cls.load(path, fallback=fallback, **options)
        if is_joint_bar(domain):  # one model may know both joint_bar variants: the tag says which one
            planner.tag = domain_tag(domain)
        if planner.tag not in planner.tok.index:
            raise TeriyakiError(f"{path}: model has no domain tag {planner.tag}")
        return planner
