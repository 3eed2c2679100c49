"""The HTTP routes. Decoding runs in worker threads, one action at a time, so a slow or vanished client
holds only its own stream; a client that disconnects cancels its plan at the next action."""

from __future__ import annotations

import asyncio
import json
import re
import secrets
import time
import uuid
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Literal

import anyio
from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import JSONResponse, RedirectResponse, StreamingResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, ValidationError

from ..pddl import TeriyakiError
from ..pddl.plan import ipc_line, parse_plan
from ..pddl.validate import validate
from .live import LiveSession
from .registry import MODEL_PREFIX, Registry
from .tasks import build_task, paper_prompt_task

STATIC = Path(__file__).parent / "static"  # the web page: plain HTML, CSS and JavaScript, no build step

_TOKEN = re.compile(r"[()]|[^\s()]+")


class HTTPFailure(Exception):
    def __init__(self, status: int, message: str, kind: str = "invalid_request_error") -> None:
        super().__init__(message)
        self.status, self.message, self.kind = status, message, kind


class PlanRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    domain: str  # a built-in name or PDDL text
    problem: str | None = None  # PDDL text; optional for a built-in with a standard instance
    state: list[str] | str | None = None  # facts that replace the problem's initial state
    goal: list[str] | str | None = None  # facts that replace its goal
    model: str | None = None
    mask: bool = True
    fallback: str | None = "auto"
    max_steps: int | None = None
    stream: bool = True
    format: Literal["ndjson", "sse"] | None = None  # default: SSE if the client accepts text/event-stream
    time_limit: float | None = None


class ValidateRequest(BaseModel):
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


def create_app(registry: Registry, api_key: str | None = None) -> FastAPI:
    app = FastAPI(title="teriyaki", summary="A learned, streaming PDDL planner")
    counters = {"active_streams": 0, "streams": 0, "cancelled": 0, "requests": 0, "live_sessions": 0}
    limits = registry.limits

    @app.exception_handler(HTTPFailure)
    async def _failure(_: Request, e: HTTPFailure) -> JSONResponse:
        return JSONResponse({"error": {"message": e.message, "type": e.kind}}, status_code=e.status)

    @app.middleware("http")
    async def _guard(request: Request, call_next):
        """API key and request size, before any route reads the body."""
        if api_key is not None and request.url.path != "/healthz" and not request.url.path.startswith("/ui"):
            given = request.headers.get("x-api-key") or request.headers.get("authorization", "").removeprefix(
                "Bearer ").strip()
            if not given or not secrets.compare_digest(given.encode(), api_key.encode()):
                return JSONResponse({"error": {"message": "missing or wrong API key (Authorization: Bearer KEY "
                                               "or X-API-Key)", "type": "authentication_error"}}, status_code=401)
        size = request.headers.get("content-length")
        if size is not None and size.isdigit() and int(size) > limits.request_bytes:
            return _too_large()
        counters["requests"] += 1
        return await call_next(request)

    async def body(request: Request, kind: type[BaseModel]):
        data = bytearray()
        async for chunk in request.stream():
            data += chunk
            if len(data) > limits.request_bytes:
                raise HTTPFailure(413, f"request body over {limits.request_bytes} bytes")
        try:
            return kind.model_validate(json.loads(data or b"null"))
        except json.JSONDecodeError as e:
            raise HTTPFailure(400, f"request body, line {e.lineno}: not JSON ({e.msg})") from None
        except ValidationError as e:
            err = e.errors()[0]
            where = ".".join(str(x) for x in err["loc"]) or "request body"
            raise HTTPFailure(422, f"{where}: {err['msg']}") from None

    async def prepared(fn, *args):
        """Parse and ground in a worker thread; a bad input is a 400 with the CLI's one-line message."""
        try:
            return await anyio.to_thread.run_sync(fn, *args)
        except TeriyakiError as e:
            raise HTTPFailure(400, str(e)) from None

    async def actions(stream, seconds: float) -> AsyncIterator:
        """The plan's actions as they are decoded; cancels the plan when the client goes or time is up."""
        counters["active_streams"] += 1
        counters["streams"] += 1
        deadline = time.perf_counter() + seconds
        finished = False
        try:
            while True:
                action = await anyio.to_thread.run_sync(next, stream, None)
                if action is None:
                    finished = True
                    return
                yield action
                if time.perf_counter() > deadline:
                    stream.cancel()
                    stream.summary.stop_reason, stream.summary.error = "time-limit", f"over {seconds} s"
                    finished = True
                    return
        finally:
            counters["active_streams"] -= 1
            if not finished:  # the client went away (or the server is stopping)
                stream.cancel()
                counters["cancelled"] += 1

    @app.get("/healthz")
    async def healthz() -> dict:
        return {"status": "ok", **counters}

    @app.get("/v1/models")
    async def models() -> dict:
        return {"object": "list", "data": registry.listed()}

    @app.post("/v1/plan")
    async def plan(request: Request):
        req = await body(request, PlanRequest)
        seconds = min(req.time_limit or limits.seconds, limits.seconds)

        def prepare():
            key, domain = registry.domain(req.domain)
            task = build_task(domain, req.problem, req.state, req.goal, limits.objects)
            planner = registry.planner(key, domain, req.model, req.mask, req.fallback, req.max_steps)
            return task, planner.plan(task)

        task, stream = await prepared(prepare)
        if not req.stream:
            steps = [ipc_line(i, a) async for i, a in _numbered(actions(stream, seconds))]
            return {"plan": steps, "summary": stream.summary.to_dict()}
        sse = req.format == "sse" or (req.format is None and "text/event-stream" in request.headers.get("accept", ""))

        async def events() -> AsyncIterator[str]:
            async for i, a in _numbered(actions(stream, seconds)):
                record = {"type": "action", "index": i, "action": str(a), "line": ipc_line(i, a),
                          "t": stream.summary.first_action_s if i == 0 else None}
                yield _sse("action", record) if sse else json.dumps(record) + "\n"
            summary = {"type": "summary", **stream.summary.to_dict()}
            yield _sse("summary", summary) if sse else json.dumps(summary) + "\n"

        return StreamingResponse(events(), media_type="text/event-stream" if sse else "application/x-ndjson",
                                 headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"})

    @app.post("/v1/validate")
    async def validate_plan(request: Request) -> dict:
        req = await body(request, ValidateRequest)

        def check():
            _, domain = registry.domain(req.domain)
            task = build_task(domain, req.problem, req.state, req.goal, limits.objects)
            return validate(task, parse_plan(req.plan, "plan")).to_dict()

        return await prepared(check)

    @app.post("/v1/completions")
    async def completions(request: Request):
        req = await body(request, CompletionRequest)
        prompts = [req.prompt] if isinstance(req.prompt, str) else req.prompt
        if len(prompts) != 1 or req.n != 1:
            raise HTTPFailure(400, "one prompt and n=1 per request")
        if req.temperature not in (None, 0, 0.0):
            raise HTTPFailure(400, f"temperature {req.temperature}: this model decodes greedily; use 0")
        stops = [req.stop] if isinstance(req.stop, str) else list(req.stop or [])

        def prepare():
            key, domain = registry.domain(_completion_domain(req.model, prompts[0]))
            task = paper_prompt_task(domain, prompts[0])
            model = None if req.model.startswith(MODEL_PREFIX) else req.model
            return registry.planner(key, domain, model, req.mask, req.fallback).plan(task)

        stream = await prepared(prepare)
        cid, created = f"cmpl-{uuid.uuid4().hex[:24]}", int(time.time())

        def chunk(text: str, finish: str | None) -> dict:
            return {"id": cid, "object": "text_completion", "created": created, "model": req.model,
                    "choices": [{"text": text, "index": 0, "logprobs": None, "finish_reason": finish}]}

        pieces = _completion_pieces(actions(stream, limits.seconds), stops, req.max_tokens)
        if not req.stream:
            text, ends = "", []
            async for piece, finish in pieces:
                text += piece
                ends.append(finish)
            out = chunk(text, ends[-1] or "stop")
            used = _count_tokens(text)
            out["usage"] = {"prompt_tokens": _count_tokens(prompts[0]), "completion_tokens": used,
                            "total_tokens": _count_tokens(prompts[0]) + used}
            return out

        async def events() -> AsyncIterator[str]:
            async for piece, finish in pieces:
                yield "data: " + json.dumps(chunk(piece, finish)) + "\n\n"
            yield "data: [DONE]\n\n"

        return StreamingResponse(events(), media_type="text/event-stream")

    @app.get("/")
    async def root() -> RedirectResponse:
        return RedirectResponse("/ui/")

    app.mount("/ui", StaticFiles(directory=STATIC, html=True), name="ui")

    @app.websocket("/v1/live")
    async def live(ws: WebSocket) -> None:
        """One page, one session: events out as JSON messages, commands in (see `live.py`)."""
        if api_key is not None:
            given = ws.query_params.get("key") or ws.headers.get("x-api-key") or ""
            if not secrets.compare_digest(given.encode(), api_key.encode()):
                await ws.close(code=1008, reason="missing or wrong API key (?key=KEY)")
                return
        await ws.accept()
        loop = asyncio.get_running_loop()
        outbox: asyncio.Queue = asyncio.Queue()

        def send(event: dict) -> None:  # called from the monitor's threads
            loop.call_soon_threadsafe(outbox.put_nowait, event)

        q = ws.query_params
        try:
            session = LiveSession(registry, send, domain=q.get("domain", "joint_bar_macro"),
                                  planner=q.get("planner", "model"), mode=q.get("mode", "spem"),
                                  speed=float(q.get("speed", 1.0)), seed=int(q["seed"]) if "seed" in q else None,
                                  links=int(q.get("links", 4)))
            await anyio.to_thread.run_sync(session.start)
        except (TeriyakiError, ValueError) as e:
            await ws.send_json({"type": "error", "message": str(e)})
            await ws.close(code=1008)
            return
        counters["live_sessions"] += 1

        async def pump() -> None:
            while True:
                await ws.send_json(await outbox.get())

        pumping = asyncio.create_task(pump())
        try:
            while True:
                message = await ws.receive_json()
                try:
                    await anyio.to_thread.run_sync(session.command, message)
                except (TeriyakiError, KeyError, ValueError, TypeError) as e:
                    send({"type": "error", "message": f"{message.get('cmd', '?')}: {e}"})
        except (WebSocketDisconnect, RuntimeError):
            pass  # the page closed (or the connection broke): end its session
        finally:
            pumping.cancel()
            await anyio.to_thread.run_sync(session.close)
            counters["live_sessions"] -= 1

    return app


async def _numbered(it: AsyncIterator) -> AsyncIterator[tuple[int, object]]:
    i = 0
    async for x in it:
        yield i, x
        i += 1


def _sse(event: str, data: dict) -> str:
    return f"event: {event}\ndata: {json.dumps(data)}\n\n"


def _too_large() -> JSONResponse:
    return JSONResponse({"error": {"message": "request body too large", "type": "invalid_request_error"}},
                        status_code=413)


def _completion_domain(model: str, prompt: str) -> str:
    """The paper's two domains share a model id: the prompt's `--NO-MACRO` tag says which one."""
    if model.startswith(MODEL_PREFIX + "joint_bar"):
        return "joint_bar_no_macro" if prompt.lstrip().startswith("--NO-MACRO") else "joint_bar_macro"
    return model


def _count_tokens(text: str) -> int:
    """Tokens as this server counts them for `usage` and `max_tokens`: parentheses and words."""
    return len(_TOKEN.findall(text))


async def _completion_pieces(actions: AsyncIterator, stops: list[str],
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
        if max_tokens is not None and _count_tokens(text + piece) > max_tokens:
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


