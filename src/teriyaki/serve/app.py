"""The HTTP server: the app, its shared state and its routers (`routers/`: planning and validation, OpenAI-style
completions, the live page); the API key and the size limit are dependencies of the routes (`deps.py`)."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from .config import ServerOptions
from .deps import HTTPFailure, ServerState
from .registry import Registry
from .routers import completions, live_page, planning


def create_app(registry: Registry, options: ServerOptions | None = None) -> FastAPI:
    """The server for `registry`'s models; every route but /healthz and the page's files needs one of the
    options' API keys if it has any."""
    app = FastAPI(title="teriyaki", summary="A learned, streaming PDDL planner")
    app.state.server = ServerState(registry, options or ServerOptions())

    @app.exception_handler(HTTPFailure)
    async def _failure(_: Request, e: HTTPFailure) -> JSONResponse:
        return JSONResponse({"error": {"message": e.message, "type": e.kind}}, status_code=e.status,
                            headers=e.headers)

    @app.exception_handler(StarletteHTTPException)
    async def _routing(request: Request, e: StarletteHTTPException) -> JSONResponse:  # unknown path, wrong method
        return JSONResponse({"error": {"message": f"{request.method} {request.url.path}: {e.detail}",
                                       "type": "invalid_request_error"}}, status_code=e.status_code, headers=e.headers)

    for area in (planning, completions, live_page):
        app.include_router(area.router)
    live_page.mount_static(app)
    return app
