"""`plan --backend openai`: the paper's client side, for any OpenAI-compatible completions server.

The prompt is the paper's (fluent `:init` + `:goal`, `--NO-MACRO` tag where it applies) and the call the
paper's (temperature 0, stop at `END`). Each streamed line is read as an action the moment it is
complete and checked by the engine in the current state; on the first malformed or inapplicable
action the stream is closed and the fallback planner completes the plan from the state reached, so
every action this stream yields is applicable and the plan reaches the goal whenever the fallback can.
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator

from ..data.formats import paper_prompt, paper_tag
from ..model.base import Planner, PlanStream
from ..pddl import GroundAction, TeriyakiError

_LINE = re.compile(r"^\s*(?:\d+(?:\.\d+)?\s*:\s*)?\(\s*([^\s()]+)((?:\s+[^\s()]+)*)\s*\)\s*(?:\[[\d.]+\])?\s*$")


class RemoteStream(PlanStream):
    """The actions of the server's completion, checked one by one; the fallback after the first bad one."""

    def _run(self) -> Iterator[GroundAction]:
        p, task, s = self.planner, self.task, self.summary
        t0 = time.perf_counter()
        try:
            response = p.client.completions.create(model=p.model, prompt=paper_prompt(task, paper_tag(task)),
                                                   stream=True, temperature=p.temperature, max_tokens=p.max_tokens,
                                                   stop=p.stop, extra_body=p.extra_body)
        except p.errors as e:
            s.error, s.stop_reason = f"{p.client.base_url}: {_first_line(e)}", "server-error"
            response = None
        if response is not None:
            try:
                yield from self._read(response, t0)
            finally:
                response.close()  # cancels the server's stream if we stopped reading early
        if not task.is_goal(self.state) and p.fallback is not None and not self._cancelled:
            yield from self._fallback(t0, p.fallback_time_limit)
        s.reached_goal = task.is_goal(self.state)
        s.total_s = time.perf_counter() - t0

    def _read(self, response, t0: float) -> Iterator[GroundAction]:
        s, buffer = self.summary, ""
        try:
            for chunk in response:
                if self._cancelled:
                    s.stop_reason = "cancelled"
                    return
                buffer += chunk.choices[0].text if chunk.choices else ""
                *lines, buffer = buffer.split("\n")
                for line in lines:
                    if not line.strip() or line.strip() == "END":
                        continue
                    action = self._check(line)
                    if action is None:
                        return
                    s.model_actions += 1
                    yield self._emit(action, t0)
        except self.planner.errors as e:
            s.error, s.stop_reason = _first_line(e), "server-error"
            return
        if buffer.strip() and buffer.strip() != "END":
            action = self._check(buffer)
            if action is None:
                return
            s.model_actions += 1
            yield self._emit(action, t0)
        s.stop_reason = "goal" if self.task.is_goal(self.state) else "end-token"

    def _check(self, line: str) -> GroundAction | None:
        """The action on `line` if it is well formed and applicable now; else None, and the summary says why."""
        m = _LINE.match(line)
        action = self.task.find_action(m.group(1).lower(), tuple(m.group(2).lower().split())) if m else None
        if action is None:
            self.summary.stop_reason, self.summary.error = "malformed", f"not an action of this task: {line.strip()}"
            return None
        if not self.task.is_applicable(self.state, action):
            self.summary.stop_reason, self.summary.error = "inapplicable", f"step {len(self.plan) + 1}: {action}"
            return None
        return action


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


class OpenAIPlanner(Planner):
    """A model behind an OpenAI-compatible completions server, prompted in the paper's format; each streamed
    action is checked by the engine as it arrives."""

    stream_type = RemoteStream

    def __init__(self, base_url: str, model: str, api_key: str | None = None, fallback: str | None = "bfs",
                 max_tokens: int = 2048, timeout: float = 60.0, fallback_time_limit: float | None = 60.0,
                 temperature: float = 0.0, stop: tuple[str, ...] = ("END",), extra_body: dict | None = None) -> None:
        try:
            import openai  # noqa: PLC0415 (optional: the serve extra)
        except ImportError:
            raise TeriyakiError("--backend openai needs the openai package: pip install -e '.[serve]'") from None
        self.client = openai.OpenAI(base_url=base_url, api_key=api_key or "none", timeout=timeout, max_retries=0)
        self.errors = openai.OpenAIError
        self.model, self.fallback, self.max_tokens = model, fallback, max_tokens
        self.temperature, self.stop, self.extra_body = temperature, list(stop), extra_body
        self.fallback_time_limit = fallback_time_limit
