"""The server's per-request limits and their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Limits:
    """What one request may ask for; over a limit: a 4xx with a one-line message (seconds: the plan stops)."""

    request_bytes: int = 2_000_000
    objects: int = 2_000
    plan_steps: int = 1_000
    seconds: float = 60.0  # per request: decoding stops after this, the summary says "time-limit"
