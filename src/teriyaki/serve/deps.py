"""What every route shares: the app's state, the error a route raises, and the dependencies that check the
API key and the request's size before a route reads the body."""

from __future__ import annotations

import asyncio
import json
import secrets
import time
from dataclasses import dataclass, field

from fastapi import Request, WebSocket
from pydantic import BaseModel, ValidationError
from starlette.requests import ClientDisconnect

from ..pddl import TeriyakiError
from .config import Limits, ServerOptions
from .registry import Registry
from .scheduler import StepScheduler


class HTTPFailure(Exception):
    """A request the server refuses: answered `{"error": {"message", "type"}}` with `status`."""

    def __init__(self, status: int, message: str, kind: str = "invalid_request_error",
                 headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        self.status, self.message, self.kind, self.headers = status, message, kind, headers


@dataclass
class ServerState:
    """Shared by the routes (on `app.state.server`): models, options, the planning threads, the rate buckets
    and the /healthz counters."""

    registry: Registry
    options: ServerOptions = field(default_factory=ServerOptions)
    counters: dict[str, int | float] = field(default_factory=lambda: {
        "active_streams": 0, "streams": 0, "cancelled": 0, "requests": 0, "live_sessions": 0, "rate_limited": 0,
        "cancel_stops": 0, "cancel_ms_last": 0.0, "cancel_ms_max": 0.0})
    buckets: dict[str, tuple[float, float]] = field(default_factory=dict)  # who -> (tokens, when)
    scheduler: StepScheduler = field(init=False)

    def __post_init__(self) -> None:
        self.scheduler = StepScheduler(self.options.threads)

    @property
    def limits(self) -> Limits:
        """The per-request limits (the registry's)."""
        return self.registry.limits

    def stream_stopped(self, seconds: float) -> None:
        """A cancelled plan's work has stopped, `seconds` after its cancel (called from a planning thread)."""
        ms = round(seconds * 1000, 2)
        self.counters["cancel_stops"] += 1
        self.counters["cancel_ms_last"] = ms
        self.counters["cancel_ms_max"] = max(self.counters["cancel_ms_max"], ms)

    def admit(self, who: str) -> float | None:
        """Take one request from `who`'s token bucket; None if allowed, else the seconds until it would be."""
        rate = self.options.rate
        if rate is None:
            return None
        now = time.monotonic()
        tokens, then = self.buckets.get(who, (float(self.options.burst), now))
        tokens = min(float(self.options.burst), tokens + (now - then) * rate)
        if tokens < 1:
            self.buckets[who] = (tokens, now)
            return (1 - tokens) / rate
        if len(self.buckets) > 10_000:  # many addresses: forget the full buckets (they would refill anyway)
            self.buckets = {k: v for k, v in self.buckets.items() if v[0] < self.options.burst}
        self.buckets[who] = (tokens - 1, now)
        return None


def server(request: Request) -> ServerState:
    """The server's shared state (a dependency)."""
    return request.app.state.server


def _key_matches(given: str, keys: tuple[str, ...]) -> str | None:
    """The key `given` is (compared in constant time against each), or None."""
    found = None
    for key in keys:
        if given and secrets.compare_digest(given.encode(), key.encode()):
            found = key
    return found


async def require_api_key(request: Request) -> None:
    """401 unless the request carries an API key (when the server has any); 429 over the key's rate."""
    state = server(request)
    who = request.client.host if request.client else "?"
    if state.options.api_keys:
        given = request.headers.get("x-api-key") or request.headers.get("authorization", "").removeprefix("Bearer ")
        key = _key_matches(given.strip(), state.options.api_keys)
        if key is None:
            raise HTTPFailure(401, "missing or wrong API key (Authorization: Bearer KEY or X-API-Key)",
                              "authentication_error")
        who = "key:" + key
    wait = state.admit(who)
    if wait is not None:
        state.counters["rate_limited"] += 1
        raise HTTPFailure(429, f"rate limit: {state.options.rate:g} requests/s per key; retry in {wait:.2f} s",
                          "rate_limit_error", {"Retry-After": str(max(1, round(wait)))})


async def within_limits(request: Request) -> None:
    """413 for a declared body over the limit (before it is read); counts the request."""
    state = server(request)
    size = request.headers.get("content-length")
    if size is not None and size.isdigit() and int(size) > state.limits.request_bytes:
        raise HTTPFailure(413, "request body too large")
    state.counters["requests"] += 1


GUARDS = (require_api_key, within_limits)  # in this order: a request without the key learns nothing else


def websocket_key_ok(ws: WebSocket) -> bool:
    """The live page's socket carries the key as `?key=` (browsers cannot set headers on a WebSocket)."""
    keys = ws.app.state.server.options.api_keys
    return not keys or _key_matches(ws.query_params.get("key") or ws.headers.get("x-api-key") or "", keys) is not None


async def read_body(request: Request, kind: type[BaseModel]) -> BaseModel:
    """The JSON body as `kind`, read in chunks so that a body without a length is still cut at the limit."""
    limits = server(request).limits
    data = bytearray()
    try:
        async with asyncio.timeout(limits.body_seconds):
            async for chunk in request.stream():
                data += chunk
                if len(data) > limits.request_bytes:
                    raise HTTPFailure(413, f"request body over {limits.request_bytes} bytes")
    except TimeoutError:
        raise HTTPFailure(408, f"request body not received within {limits.body_seconds:g} s") from None
    except ClientDisconnect:
        raise HTTPFailure(400, "the client closed the connection before sending its whole body") from None
    try:
        return kind.model_validate(json.loads(data or b"null"))
    except json.JSONDecodeError as e:
        raise HTTPFailure(400, f"request body, line {e.lineno}: not JSON ({e.msg})") from None
    except RecursionError:
        raise HTTPFailure(400, "request body: JSON nested too deeply") from None
    except UnicodeDecodeError as e:
        raise HTTPFailure(400, f"request body, byte {e.start}: not UTF-8 text") from None
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or "request body"
        raise HTTPFailure(422, f"{where}: {err['msg']}") from None


async def prepared(state: ServerState, fn, *args):
    """Parse and ground on a planning thread (as urgent as a first action); a bad input is a 400 with the CLI's
    one-line message."""
    try:
        return await state.scheduler.run(0, fn, *args)
    except TeriyakiError as e:
        raise HTTPFailure(400, str(e)) from None
    except RecursionError:  # the library's parser on PDDL nested thousands deep
        raise HTTPFailure(400, "PDDL nested too deeply") from None
