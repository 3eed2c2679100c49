"""A small asyncio HTTP/1.1 client for the serving benchmarks: one connection per request, chunked bodies
read line by line with the arrival time of each line. Hundreds of concurrent clients then cost the client
process little of this 2-core machine (threads with httpx cost more than the server they measure)."""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass, field


@dataclass
class Reply:
    """What one request got: status, headers, body lines with their times (s from the request's start)."""

    status: int = 0
    headers: dict[str, str] = field(default_factory=dict)
    lines: list[str] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    error: str | None = None  # a transport error: refused, reset, the stream cut before its end

    def events(self) -> list[dict]:
        """The NDJSON lines as objects (lines that are not JSON are skipped)."""
        out = []
        for line in self.lines:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                pass
        return out


async def request(host: str, port: int, method: str, path: str, body: bytes | None = None,
                  headers: dict[str, str] | None = None, stop_after_lines: int | None = None,
                  timeout: float = 120.0, raw: bytes | None = None) -> Reply:
    """Send one request (or the bytes `raw` as they are) and read the reply; `stop_after_lines`: close the
    connection after that many body lines (a client that goes away)."""
    reply = Reply()
    t0 = time.perf_counter()
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection(host, port), timeout)
    except (OSError, asyncio.TimeoutError) as e:
        reply.error = f"connect: {type(e).__name__}"
        return reply
    try:
        if raw is None:
            head = [f"{method} {path} HTTP/1.1", f"Host: {host}:{port}", "Connection: close"]
            head += [f"{k}: {v}" for k, v in (headers or {}).items()]
            if body is not None:
                head += ["Content-Type: application/json", f"Content-Length: {len(body)}"]
            raw = ("\r\n".join(head) + "\r\n\r\n").encode() + (body or b"")
        writer.write(raw)
        await writer.drain()
        await asyncio.wait_for(_read(reader, reply, t0, stop_after_lines), timeout)
    except asyncio.TimeoutError:
        reply.error = "timeout"
    except (OSError, asyncio.IncompleteReadError, ValueError) as e:
        reply.error = f"{type(e).__name__}: {e}"
    finally:
        writer.close()
    return reply


async def _read(reader: asyncio.StreamReader, reply: Reply, t0: float, stop_after: int | None) -> None:
    status = await reader.readline()
    if not status:
        raise ValueError("connection closed before a status line")
    reply.status = int(status.split()[1])
    while (line := await reader.readline()) not in (b"\r\n", b""):
        k, _, v = line.decode("latin-1").partition(":")
        reply.headers[k.strip().lower()] = v.strip()
    chunked = reply.headers.get("transfer-encoding") == "chunked"
    pending = b""
    while True:
        if chunked:
            size_line = await reader.readline()
            if not size_line:
                raise ValueError("the stream was cut before its end")
            size = int(size_line.strip(), 16)
            if size == 0:
                break
            data = await reader.readexactly(size + 2)
            pending += data[:-2]
        else:
            data = await reader.read(65536)
            if not data:
                break
            pending += data
        *complete, pending = pending.split(b"\n")
        for line in complete:
            reply.lines.append(line.decode())
            reply.times.append(time.perf_counter() - t0)
            if stop_after is not None and len(reply.lines) >= stop_after:
                return
    if pending:
        reply.lines.append(pending.decode())
        reply.times.append(time.perf_counter() - t0)


def pct(xs: list[float], q: float) -> float:
    """The q-th percentile (nearest rank) of xs."""
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]
