"""/healthz, /v1/models, /v1/plan (streamed as NDJSON or SSE) and /v1/validate."""

from __future__ import annotations

import json
import os
from collections.abc import AsyncIterator

from fastapi import APIRouter, Depends, Request
from fastapi.responses import StreamingResponse

from ...pddl.plan import ipc_line, parse_plan
from ...pddl.validate import validate
from ..deps import GUARDS, prepared, read_body, server, within_limits
from ..schemas import PlanRequest, ValidateRequest
from ..streaming import actions, numbered, sse
from ..tasks import build_task

router = APIRouter()
guarded = APIRouter(dependencies=[Depends(g) for g in GUARDS])


@router.get("/healthz", dependencies=[Depends(within_limits)])
async def healthz(request: Request) -> dict:
    """Liveness and the server's counters (no API key needed)."""
    state = server(request)
    return {"status": "ok", "pid": os.getpid(), "queued_steps": state.scheduler.queued(), **state.counters}


@guarded.get("/v1/models")
async def models(request: Request) -> dict:
    """The models this server plans with, in OpenAI's list format."""
    return {"object": "list", "data": server(request).registry.listed()}


@guarded.post("/v1/plan")
async def plan(request: Request):
    """A plan for the request's problem: streamed action by action (default) or whole (`stream: false`)."""
    state = server(request)
    req = await read_body(request, PlanRequest)
    seconds = min(req.time_limit or state.limits.seconds, state.limits.seconds)

    def prepare():
        key, domain = state.registry.domain(req.domain)
        task = build_task(domain, req.problem, req.state, req.goal, state.limits.objects)
        planner = state.registry.planner(key, domain, req.model, req.mask, req.fallback, req.max_steps,
                                         req.search)
        return planner.plan(task)

    stream = await prepared(state, prepare)
    if not req.stream:
        steps = [ipc_line(i, a) async for i, a in numbered(actions(stream, seconds, state))]
        return {"plan": steps, "summary": stream.summary.to_dict()}
    as_sse = req.format == "sse" or (req.format is None and "text/event-stream" in request.headers.get("accept", ""))

    async def events() -> AsyncIterator[str]:
        async for i, a in numbered(actions(stream, seconds, state)):
            record = {"type": "action", "index": i, "action": str(a), "line": ipc_line(i, a),
                      "t": stream.summary.first_action_s if i == 0 else None}
            yield sse("action", record) if as_sse else json.dumps(record) + "\n"
        summary = {"type": "summary", **stream.summary.to_dict()}
        yield sse("summary", summary) if as_sse else json.dumps(summary) + "\n"

    return StreamingResponse(events(), media_type="text/event-stream" if as_sse else "application/x-ndjson",
                             headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no",
                                      "X-Teriyaki-Worker": str(os.getpid())})


@guarded.post("/v1/validate")
async def validate_plan(request: Request) -> dict:
    """The validator's verdict on the request's plan."""
    state = server(request)
    req = await read_body(request, ValidateRequest)

    def check():
        _, domain = state.registry.domain(req.domain)
        task = build_task(domain, req.problem, req.state, req.goal, state.limits.objects, lazy=True)
        return validate(task, parse_plan(req.plan, "plan")).to_dict()

    return await prepared(state, check)


router.include_router(guarded)
