"""`teriyaki serve`: the planner as a long-running HTTP service (FastAPI + uvicorn).

Models are loaded once and grounded tasks are shared between requests with the same domain, objects
and static facts, so a request pays only for decoding: `POST /v1/plan` streams each action as it is
decoded (NDJSON or SSE), `POST /v1/completions` speaks the OpenAI completions protocol in the paper's
prompt format, `POST /v1/validate` checks a plan. Layout: `tasks.py` turns request fields into tasks,
`registry.py` holds the loaded domains and planners, `app.py` builds the app from `routers/` (one per
area), `deps.py` has the shared state and the key, rate and size checks, `schemas.py` the request bodies,
`scheduler.py` the planning threads (first actions first), `streaming.py` the plan as an async stream,
`config.py` the limits and options, `launch.py` one process or several (`workers.py`), `worker_app.py`
the app each process builds from its settings, `ray_serve.py` the Ray Serve deployment, `live.py` the live
page's sessions.
"""
