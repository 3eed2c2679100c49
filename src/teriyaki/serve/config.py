"""The server's settings and their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Limits:
    """What one request may ask for; over a limit: a 4xx with a one-line message (seconds: the plan stops)."""

    request_bytes: int = 2_000_000
    objects: int = 2_000
    plan_steps: int = 1_000
    seconds: float = 60.0  # per request: decoding stops after this, the summary says "time-limit"
    body_seconds: float = 10.0  # a client slower than this to send its body gets a 408 (slow clients hold nothing)


@dataclass
class ServerOptions:
    """How one server process is run: who may call it, how fast, and on how many planning threads."""

    api_keys: tuple[str, ...] = ()  # none: no key needed (allowed only on loopback, or with --insecure)
    rate: float | None = None  # requests per second per key (per client address without keys); None: unlimited
    burst: int = 20  # requests a key may make at once before the rate applies
    threads: int = 4  # planning threads (serve/scheduler.py)
