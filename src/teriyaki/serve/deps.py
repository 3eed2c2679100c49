"""What every route shares: the app's state, the error a route raises, and the dependencies that check the
API key and the request's size before a route reads the body."""

from __future__ import annotations

import json
import secrets
from dataclasses import dataclass, field

import anyio
from fastapi import Request, WebSocket
from pydantic import BaseModel, ValidationError

from ..pddl import TeriyakiError
from .config import Limits
from .registry import Registry


class HTTPFailure(Exception):
    """A request the server refuses: answered `{"error": {"message", "type"}}` with `status`."""

    def __init__(self, status: int, message: str, kind: str = "invalid_request_error") -> None:
        super().__init__(message)
        self.status, self.message, self.kind = status, message, kind


@dataclass
class ServerState:
    """Shared by the routes (on `app.state.server`): models, limits, the API key and the /healthz counters."""

    registry: Registry
    api_key: str | None = None
    counters: dict[str, int] = field(default_factory=lambda: {
        "active_streams": 0, "streams": 0, "cancelled": 0, "requests": 0, "live_sessions": 0})

    @property
    def limits(self) -> Limits:
        """The per-request limits (the registry's)."""
        return self.registry.limits


def server(request: Request) -> ServerState:
    """The server's shared state (a dependency)."""
    return request.app.state.server


def _key_matches(given: str, key: str) -> bool:
    return bool(given) and secrets.compare_digest(given.encode(), key.encode())


async def require_api_key(request: Request) -> None:
    """401 unless the request carries the API key (when the server has one)."""
    key = server(request).api_key
    if key is None:
        return
    given = request.headers.get("x-api-key") or request.headers.get("authorization", "").removeprefix("Bearer ").strip()
    if not _key_matches(given, key):
        raise HTTPFailure(401, "missing or wrong API key (Authorization: Bearer KEY or X-API-Key)",
                          "authentication_error")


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
    key = ws.app.state.server.api_key
    return key is None or _key_matches(ws.query_params.get("key") or ws.headers.get("x-api-key") or "", key)


async def read_body(request: Request, kind: type[BaseModel]) -> BaseModel:
    """The JSON body as `kind`, read in chunks so that a body without a length is still cut at the limit."""
    limit = server(request).limits.request_bytes
    data = bytearray()
    async for chunk in request.stream():
        data += chunk
        if len(data) > limit:
            raise HTTPFailure(413, f"request body over {limit} bytes")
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
