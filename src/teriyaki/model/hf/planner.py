"""Planning with a fine-tuned Hugging Face model, open-loop: the prompt is the problem (the paper's
format), the model writes the whole plan, one IPC line per action, then END.

Masked (default): `ActionMask` allows only tokens that continue an applicable action; the engine tracks
the state only to know which actions those are, the model never sees it. Free: the paper's setting; each
line is parsed and checked when it is complete, and the plan is invalid at the first bad one. Both
stream each action as soon as its line is complete; the fallback completes a plan that stops short.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import torch
import transformers
from transformers import AutoModelForCausalLM, AutoTokenizer, LogitsProcessorList

from ...data.formats import paper_prompt, paper_tag
from ...pddl import GroundAction, TeriyakiError
from ..base import Planner, PlanStream
from .decoding import END, ActionMask, Penalties, check_encodable

CACHE_KW = "cache" if int(transformers.__version__.split(".")[0]) >= 5 else "past_key_values"


def load_hf(path: str | Path):
    from transformers.utils import logging as hf_logging  # noqa: PLC0415

    hf_logging.set_verbosity_error()  # no progress bars or notices on stderr: it carries our one-line errors
    hf_logging.disable_progress_bar()
    path = Path(path)
    if not (path / "config.json").exists():
        raise TeriyakiError(f"{path}: not a Hugging Face model folder (no config.json)")
    try:
        tokenizer = AutoTokenizer.from_pretrained(path, local_files_only=True)
        model = AutoModelForCausalLM.from_pretrained(path, local_files_only=True)
    except (OSError, ValueError) as e:
        raise TeriyakiError(f"{path}: cannot load the model ({str(e).splitlines()[0]})") from None
    return model.eval(), tokenizer


class HFStream(PlanStream):
    def _run(self) -> Iterator[GroundAction]:
        p, task, s = self.planner, self.task, self.summary
        t0 = time.perf_counter()
        prompt = check_encodable(p.tokenizer, paper_prompt(task, paper_tag(task)), "prompt")
        try:
            steps = self._masked(prompt, t0) if p.mask else self._free(prompt, t0)
            yield from steps
            s.reached_goal = task.is_goal(self.state)
            if not s.reached_goal and s.valid and p.fallback is not None and not self._cancelled:
                yield from self._fallback(t0, p.fallback_time_limit)
        finally:
            s.total_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ token by token
    @torch.no_grad()
    def _tokens(self, prompt: list[int], processors: LogitsProcessorList) -> Iterator[int]:
        """The model's next tokens (greedy at temperature 0, else sampled), with a key/value cache."""
        p = self.planner
        ids = torch.tensor([prompt])
        cache, fresh = None, ids
        for _ in range(p.max_tokens):
            out = p.model(fresh, use_cache=True, **({CACHE_KW: cache} if cache is not None else {}))
            cache = getattr(out, "cache", None) or out.past_key_values
            scores = processors(ids, out.logits[:, -1, :].float())
            if p.temperature > 0:
                probs = torch.softmax(scores / p.temperature, dim=-1)
                t = int(torch.multinomial(probs[0], 1, generator=p.generator))
            else:
                t = int(torch.argmax(scores[0]))
            yield t
            ids = torch.cat([ids, torch.tensor([[t]])], dim=1)
            fresh = torch.tensor([[t]])

    def _processors(self, prompt: list[int], mask: ActionMask | None) -> LogitsProcessorList:
        p = self.planner
        out = LogitsProcessorList([Penalties(len(prompt), p.presence_penalty, p.frequency_penalty)])
        if mask is not None:
            out.append(mask)
        return out

    def _masked(self, prompt: list[int], t0: float) -> Iterator[GroundAction]:
        p, task, s = self.planner, self.task, self.summary
        mask = ActionMask(p.tokenizer, task, self.state, len(prompt))
        if mask.done:
            s.stop_reason = "no-action"
            return
        for t in self._tokens(prompt, self._processors(prompt, mask)):
            if self._cancelled:
                s.stop_reason = "cancelled"
                return
            value = mask.advance(t)
            if value == END:
                s.stop_reason = "goal" if task.is_goal(self.state) else "end-token"
                return
            if value is not None:
                s.model_actions += 1
                yield self._emit(value, t0)
                if mask.done:
                    s.stop_reason = "no-action"
                    return
        s.stop_reason = "max-tokens"

    def _free(self, prompt: list[int], t0: float) -> Iterator[GroundAction]:
        """The paper's setting: any token; a line is read when complete; stop at END or end of text."""
        p, task, s = self.planner, self.task, self.summary
        text, line_start, eos = "", 0, p.tokenizer.eos_token_id
        generated: list[int] = []
        for t in self._tokens(prompt, self._processors(prompt, None)):
            if self._cancelled:
                s.stop_reason = "cancelled"
                return
            if t == eos:
                break
            generated.append(t)
            text = p.tokenizer.decode(generated)
            while "\n" in text[line_start:] or p.stop in text[line_start:]:
                cut = text.find("\n", line_start)
                line = text[line_start:cut if cut >= 0 else len(text)]
                if p.stop in line:
                    line = line[: line.find(p.stop)]
                    action = self._read(line) if line.strip() else None
                    if line.strip() and action is None:
                        return
                    if action is not None:
                        s.model_actions += 1
                        yield self._emit(action, t0)
                    s.stop_reason = "goal" if task.is_goal(self.state) else "end-token"
                    return
                line_start = cut + 1
                if not line.strip():
                    continue
                action = self._read(line)
                if action is None:
                    return
                s.model_actions += 1
                yield self._emit(action, t0)
        tail = text[line_start:].strip()
        if tail:
            action = self._read(tail)
            if action is None:
                return
            s.model_actions += 1
            yield self._emit(action, t0)
        s.stop_reason = "goal" if task.is_goal(self.state) else "end-token"

    def _read(self, line: str) -> GroundAction | None:
        """The action of a complete line if it is well formed and applicable; else the plan is invalid."""
        words = line.replace("(", " ( ").replace(")", " ) ").split()
        if ":" in (words[0] if words else ""):
            words = words[1:]
        action = None
        if len(words) >= 3 and words[0] == "(" and words[-1] == ")":
            action = self.task.find_action(words[1].lower(), tuple(w.lower() for w in words[2:-1]))
        s = self.summary
        if action is None:
            s.valid, s.stop_reason, s.error = False, "malformed", f"malformed action: {line.strip()}"
            return None
        if not self.task.is_applicable(self.state, action):
            s.valid, s.stop_reason, s.error = False, "inapplicable", f"inapplicable action {action}"
            return None
        return action


class HFPlanner(Planner):
    """A local Hugging Face causal LM in the paper's prompt format (open-loop), masked by the engine unless
    `mask=False`."""

    stream_type = HFStream

    def __init__(self, model, tokenizer, mask: bool = True, fallback: str | None = "bfs", max_tokens: int = 1024,
                 temperature: float = 0.0, presence_penalty: float = 0.0, frequency_penalty: float = 0.0,
                 stop: str = END, fallback_time_limit: float | None = 60.0, seed: int = 0) -> None:
        self.model, self.tokenizer = model, tokenizer
        self.mask, self.fallback, self.max_tokens, self.temperature = mask, fallback, max_tokens, temperature
        self.presence_penalty, self.frequency_penalty, self.stop = presence_penalty, frequency_penalty, stop
        self.fallback_time_limit = fallback_time_limit
        self.generator = torch.Generator().manual_seed(seed)

    @classmethod
    def load(cls, path: str | Path, **kw) -> HFPlanner:
        """The model folder written by `teriyaki train --backend hf`."""
        return cls(*load_hf(path), **kw)
