"""/v1/completions: OpenAI's completions API in the paper's prompt and plan format (what GPT-3 was asked)."""

from __future__ import annotations

import json
import re
import time
import uuid
from collections.abc import AsyncIterator

from fastapi import APIRouter, Depends, Request
from fastapi.responses import StreamingResponse

from ...pddl.plan import ipc_line
from ..deps import GUARDS, HTTPFailure, prepared, read_body, server
from ..registry import MODEL_PREFIX
from ..schemas import CompletionRequest
from ..streaming import actions
from ..tasks import paper_prompt_task

router = APIRouter(dependencies=[Depends(g) for g in GUARDS])

_TOKEN = re.compile(r"[()]|[^\s()]+")


@router.post("/v1/completions")
async def completions(request: Request):
    """The plan for the paper's prompt as a completion, streamed (SSE chunks) or whole, with `usage`."""
    state = server(request)
    req = await read_body(request, CompletionRequest)
    prompts = [req.prompt] if isinstance(req.prompt, str) else req.prompt
    if len(prompts) != 1 or req.n != 1:
        raise HTTPFailure(400, "one prompt and n=1 per request")
    if req.temperature not in (None, 0, 0.0):
        raise HTTPFailure(400, f"temperature {req.temperature}: this model decodes greedily; use 0")
    stops = [req.stop] if isinstance(req.stop, str) else list(req.stop or [])

    def prepare():
        key, domain = state.registry.domain(completion_domain(req.model, prompts[0]))
        task = paper_prompt_task(domain, prompts[0])
        model = None if req.model.startswith(MODEL_PREFIX) else req.model
        return state.registry.planner(key, domain, model, req.mask, req.fallback).plan(task)

    stream = await prepared(state, prepare)
    cid, created = f"cmpl-{uuid.uuid4().hex[:24]}", int(time.time())

    def chunk(text: str, finish: str | None) -> dict:
        return {"id": cid, "object": "text_completion", "created": created, "model": req.model,
                "choices": [{"text": text, "index": 0, "logprobs": None, "finish_reason": finish}]}

    pieces = completion_pieces(actions(stream, state.limits.seconds, state), stops, req.max_tokens)
    if not req.stream:
        text, ends = "", []
        async for piece, finish in pieces:
            text += piece
            ends.append(finish)
        out = chunk(text, ends[-1] or "stop")
        used, asked = count_tokens(text), count_tokens(prompts[0])
        out["usage"] = {"prompt_tokens": asked, "completion_tokens": used, "total_tokens": asked + used}
        return out

    async def events() -> AsyncIterator[str]:
        async for piece, finish in pieces:
            yield "data: " + json.dumps(chunk(piece, finish)) + "\n\n"
        yield "data: [DONE]\n\n"

    return StreamingResponse(events(), media_type="text/event-stream")


def completion_domain(model: str, prompt: str) -> str:
    """The paper's two domains share a model id: the prompt's `--NO-MACRO` tag says which one."""
    if model.startswith(MODEL_PREFIX + "joint_bar"):
        return "joint_bar_no_macro" if prompt.lstrip().startswith("--NO-MACRO") else "joint_bar_macro"
    return model


def count_tokens(text: str) -> int:
    """Tokens as this server counts them for `usage` and `max_tokens`: parentheses and words."""
    return len(_TOKEN.findall(text))


async def completion_pieces(actions: AsyncIterator, stops: list[str],
                            max_tokens: int | None) -> AsyncIterator[tuple[str, str | None]]:
    """The completion text in the paper's format, a piece per action (` 0.00100: (a x)`, then
    `\\n1.00100: ...`, then `\\n END`), cut at the first stop sequence or at `max_tokens`."""
    text, i = "", 0

    def cut(piece: str) -> tuple[str, str | None]:
        nonlocal text
        for s in stops:
            at = (text + piece).find(s)
            if at >= 0:
                return (text + piece)[len(text):at], "stop"
        if max_tokens is not None and count_tokens(text + piece) > max_tokens:
            return "", "length"
        return piece, None

    async for action in actions:
        piece, finish = cut((" " if i == 0 else "\n") + ipc_line(i, action))
        text += piece
        i += 1
        if finish:
            yield piece, finish
            await actions.aclose()
            return
        yield piece, None
    piece, finish = cut("\n END")
    yield piece, finish or "stop"
