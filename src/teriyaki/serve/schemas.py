"""The JSON bodies the server accepts (pydantic models; unknown fields are refused except in the OpenAI one)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict


class PlanRequest(BaseModel):
    """POST /v1/plan: a problem (or a built-in's standard instance, with facts replacing its state or goal)."""

    model_config = ConfigDict(extra="forbid")
    domain: str  # a built-in name or PDDL text
    problem: str | None = None  # PDDL text; optional for a built-in with a standard instance
    state: list[str] | str | None = None  # facts that replace the problem's initial state
    goal: list[str] | str | None = None  # facts that replace its goal
    model: str | None = None
    mask: bool = True
    fallback: str | None = "auto"
    max_steps: int | None = None
    search: bool = True  # the relational model's value search after its policy stops (no effect on the others)
    stream: bool = True
    format: Literal["ndjson", "sse"] | None = None  # default: SSE if the client accepts text/event-stream
    time_limit: float | None = None


class ValidateRequest(BaseModel):
    """POST /v1/validate: a plan in IPC format for a problem given as in `PlanRequest`."""

    model_config = ConfigDict(extra="forbid")
    domain: str
    problem: str | None = None
    state: list[str] | str | None = None
    goal: list[str] | str | None = None
    plan: str


class CompletionRequest(BaseModel):
    """OpenAI's completions request; the paper's parameters are read, the rest are accepted and unused."""

    model_config = ConfigDict(extra="allow")
    model: str
    prompt: str | list[str]
    max_tokens: int | None = None
    temperature: float | None = None
    stop: str | list[str] | None = None
    stream: bool = False
    n: int = 1
    mask: bool = True  # teriyaki's own options (extra_body in the openai client)
    fallback: str | None = "auto"
