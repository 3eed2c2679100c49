"""Logits processors for planning with a Hugging Face model: the action mask and the paper's penalties.

The mask works on the model's own tokens: every candidate continuation (the next IPC line of each
applicable action, or the end of the plan) is tokenized on its own, the candidates form a trie of token
ids, and at each step only the children of the node reached so far keep their scores. Because the
planner only ever feeds tokens from this trie, its text is exactly one of the candidates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from transformers import LogitsProcessor

from ...pddl import GroundAction, Task, TeriyakiError
from ...pddl.plan import ipc_line

END = "END"


@dataclass
class Node:
    children: dict[int, Node] = field(default_factory=dict)
    value: GroundAction | str | None = None  # the action (or END) whose tokens end here


def continuation(index: int, action: GroundAction | None) -> str:
    """The text of step `index` as the paper's completion writes it (None: the end of the plan)."""
    if action is None:
        return " END" if index == 0 else "\n END"
    return (" " if index == 0 else "\n") + ipc_line(index, action)


def candidate_trie(tokenizer, task: Task, state: int, index: int, visited: set[int], goal_reached: bool) -> Node:
    """The trie of the next step's token sequences: every applicable action not returning to a visited
    state, or only the end once the goal holds (the paper's plans stop there)."""
    root = Node()
    options: list[GroundAction | None] = [None] if goal_reached else [
        a for a in task.applicable_actions(state) if task.apply(state, a) not in visited]
    for action in options:
        ids = tokenizer(continuation(index, action), add_special_tokens=False)["input_ids"]
        node = root
        for t in ids:
            node = node.children.setdefault(t, Node())
        node.value = END if action is None else action
    return root


class ActionMask(LogitsProcessor):
    """Only tokens that continue an applicable action (or, once the goal holds, the end of the plan).

    It follows the tokens itself: `advance(token)` moves down the trie and, when a candidate is complete,
    applies its action to its own copy of the state and builds the next trie. Called as a processor it
    first advances over the tokens it has not seen, so it also works inside `model.generate`; there it
    allows only the end-of-text token once the plan is over."""

    def __init__(self, tokenizer, task: Task, state: int, prompt_length: int) -> None:
        self.tokenizer, self.task, self.state, self.prompt_length = tokenizer, task, state, prompt_length
        self.visited, self.completed, self.consumed, self.done = {state}, [], 0, False
        self.node = self._trie()

    def _trie(self) -> Node:
        return candidate_trie(self.tokenizer, self.task, self.state, len(self.completed), self.visited,
                              self.task.is_goal(self.state))

    def advance(self, token: int) -> GroundAction | str | None:
        """The action (or END) this token completes, else None."""
        self.consumed += 1
        if self.done:
            return None
        if token not in self.node.children:
            raise TeriyakiError(f"token {token} continues no applicable action")
        self.node = self.node.children[token]
        value = self.node.value
        if value is None:
            return None
        if value == END:
            self.done = True
            return END
        self.state = self.task.apply(self.state, value)
        self.visited.add(self.state)
        self.completed.append(value)
        self.node = self._trie()
        self.done = not self.node.children  # no applicable action left: nothing more can be written
        return value

    def __call__(self, input_ids: torch.LongTensor, scores: torch.FloatTensor) -> torch.FloatTensor:
        for t in input_ids[0, self.prompt_length + self.consumed:].tolist():
            self.advance(t)
        allowed = [self.tokenizer.eos_token_id] if self.done else list(self.node.children)
        masked = torch.full_like(scores, float("-inf"))
        masked[..., allowed] = scores[..., allowed]
        return masked


class Penalties(LogitsProcessor):
    """OpenAI's presence and frequency penalties over the completion so far (the paper set both to 0)."""

    def __init__(self, prompt_length: int, presence: float = 0.0, frequency: float = 0.0) -> None:
        self.prompt_length, self.presence, self.frequency = prompt_length, presence, frequency

    def __call__(self, input_ids: torch.LongTensor, scores: torch.FloatTensor) -> torch.FloatTensor:
        if not (self.presence or self.frequency) or input_ids.shape[-1] <= self.prompt_length:
            return scores
        counts = torch.bincount(input_ids[0, self.prompt_length:], minlength=scores.shape[-1])[: scores.shape[-1]]
        return scores - self.frequency * counts - self.presence * (counts > 0).to(scores.dtype)


def check_encodable(tokenizer, text: str, where: str) -> list[int]:
    """The token ids of `text`, or a one-line error when the tokenizer cannot represent it exactly."""
    ids = tokenizer(text, add_special_tokens=False)["input_ids"]
    unk = getattr(tokenizer, "unk_token_id", None)
    if (unk is not None and unk in ids) or tokenizer.decode(ids).strip() != text.strip():
        raise TeriyakiError(f"{where}: the model's tokenizer cannot encode this text exactly (unknown symbols?)")
    return ids
