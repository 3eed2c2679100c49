"""Load, cancel, soak and fault figures of `teriyaki serve`, on loopback only, bounded in count and time.

    python benchmarks/serve_load.py burst  [--clients 50,200] [--workers 1,2] [--json F]
    python benchmarks/serve_load.py cancel [--repeats 5] [--json F]
    python benchmarks/serve_load.py soak   [--seconds 600] [--rate 10] [--workers 2] [--json F]
    python benchmarks/serve_load.py kill   [--streams 8] [--json F]

burst: N clients at once (one connection each, started together) stream MACRO test problems; first action
at the client (p50/p99), errors, invalid plans (checked after the timing), plans/s; for each worker count.
cancel: a client disconnects during (a) the model's decoding, (b) a fallback search, (c) the relational
model's value search; the server's own counter says how long from the cancel to the plan's work stopping.
soak: a fixed request rate mixing valid plans, bad inputs and disconnects for `--seconds`; errors on valid
requests, the server's resident memory, threads and open descriptors before and after, leaked sessions.
kill: streams in flight on two workers, one worker SIGKILLed mid-stream: what its clients see, whether
every other stream completes exactly once, and whether the next request succeeds.
Prints each figure beside its target (issue 23). Nothing here is asserted in tests.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

from rawhttp import Reply, pct, request

from teriyaki.domains import resolve_domain
from teriyaki.domains.blocksworld import problem_pddl
from teriyaki.pddl import Task
from teriyaki.pddl.plan import parse_plan
from teriyaki.pddl.validate import validate

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(os.environ.get("TERIYAKI_REFERENCE", ROOT.parent / "shared" / "reference"))
PROBLEMS = sorted((REFERENCE / "test" / "problems").glob("*.pddl"))
HOST = "127.0.0.1"


class Server:
    """`teriyaki serve` in a child process on a free loopback port."""

    def __init__(self, *extra: str) -> None:
        with socket.socket() as s:
            s.bind((HOST, 0))
            self.port = s.getsockname()[1]
        log = os.environ.get("SERVE_LOG")  # the server's own errors, for a figure that needs explaining
        self.proc = subprocess.Popen([sys.executable, "-m", "teriyaki.cli", "serve", "--port", str(self.port),
                                      *extra], stdout=subprocess.DEVNULL,
                                     stderr=open(log, "w") if log else subprocess.DEVNULL)
        deadline = time.time() + 180
        while not asyncio.run(self.health()):
            if self.proc.poll() is not None or time.time() > deadline:
                raise SystemExit("the server did not start")
            time.sleep(0.2)

    async def health(self) -> dict | None:
        r = await request(HOST, self.port, "GET", "/healthz", timeout=5)
        return json.loads(r.lines[0]) if r.status == 200 and r.lines else None

    def pids(self) -> list[int]:
        """The server process and its workers."""
        children = Path(f"/proc/{self.proc.pid}/task/{self.proc.pid}/children")
        kids = [int(x) for x in children.read_text().split()] if children.exists() else []
        return [self.proc.pid, *kids]

    def usage(self) -> dict:
        """Resident memory (kB), threads and open descriptors, summed over the server's processes."""
        out = {"rss_kb": 0, "threads": 0, "fds": 0, "processes": 0}
        for pid in self.pids():
            try:
                status = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines())
                out["rss_kb"] += int(status["VmRSS"].split()[0])
                out["threads"] += int(status["Threads"])
                out["fds"] += len(os.listdir(f"/proc/{pid}/fd"))
                out["processes"] += 1
            except (FileNotFoundError, KeyError, ProcessLookupError):
                pass
        return out

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(30)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def plan_body(problem: Path, **extra) -> bytes:
    return json.dumps({"domain": "joint_bar_macro", "problem": problem.read_text(), **extra}).encode()


def plan_ok(reply: Reply, problem: Path, domain: str = "joint_bar_macro") -> bool:
    """The reply is a whole stream whose plan is valid and reaches the goal."""
    events = reply.events()
    if reply.error or reply.status != 200 or not events or events[-1].get("type") != "summary":
        return False
    plan = parse_plan("\n".join(e["line"] for e in events[:-1]))
    return events[-1]["reached_goal"] and validate(Task.from_files(resolve_domain(domain), problem), plan).valid


def first_action_s(reply: Reply) -> float | None:
    for line, t in zip(reply.lines, reply.times):
        if '"type": "action"' in line:
            return t
    return None


# ------------------------------------------------------------------------------------------------- burst
async def burst_once(server: Server, clients: int, offset: int) -> dict:
    problems = [PROBLEMS[(offset + i) % len(PROBLEMS)] for i in range(clients)]
    t0 = time.perf_counter()
    replies = await asyncio.gather(*(request(HOST, server.port, "POST", "/v1/plan", plan_body(p))
                                     for p in problems))
    wall = time.perf_counter() - t0
    firsts = [f for f in map(first_action_s, replies) if f is not None]
    errors = [r.error or f"HTTP {r.status}" for r in replies if r.error or r.status != 200]
    invalid = sum(not plan_ok(r, p) for r, p in zip(replies, problems) if not (r.error or r.status != 200))
    workers = collections.Counter(r.headers.get("x-teriyaki-worker") for r in replies if r.headers)
    return {"clients": clients, "errors": len(errors), "error_examples": errors[:3], "invalid": invalid,
            "first_ms_median": 1000 * statistics.median(firsts), "first_ms_p99": 1000 * pct(firsts, 99),
            "wall_s": wall, "plans_per_s": clients / wall, "workers_used": len(workers),
            "streams_per_worker": sorted(workers.values(), reverse=True)}


def burst(args: argparse.Namespace) -> dict:
    out = {}
    for workers in args.workers:
        server = Server("--workers", str(workers))
        try:
            asyncio.run(burst_once(server, 20, 900))  # connections, caches and every worker warm
            rows = [asyncio.run(burst_once(server, n, 10 * i)) for i, n in enumerate(args.clients)]
        finally:
            server.stop()
        out[f"workers_{workers}"] = rows
        for row in rows:
            print(f"workers {workers}  {row['clients']:>3} clients: first action median "
                  f"{row['first_ms_median']:7.1f} ms  p99 {row['first_ms_p99']:7.1f} ms   errors {row['errors']}  "
                  f"invalid {row['invalid']}  "
                  f"{row['plans_per_s']:5.1f} plans/s  (streams per worker {row['streams_per_worker']})")
    print("targets: 50 clients p99 <= 100 ms, median <= 30 ms; 200 clients 0 errors, p99 <= 500 ms")
    return out


# ------------------------------------------------------------------------------------------------ cancel
def long_blocksworld(n: int) -> str:
    blocks = [f"b{i}" for i in range(1, n + 1)]
    return problem_pddl([blocks], [list(reversed(blocks))])


CANCEL_CASES = {  # what the server is doing when the client goes: (the request that puts it there, when to go)
    "model decoding (relational policy, 40 blocks: 80 actions in ~0.8 s)": (
        {"domain": "blocksworld", "problem": long_blocksworld(40)}, 0.3),
    "fallback search (bfs from 30 blocks, after 1 policy action)": (
        {"domain": "blocksworld", "problem": long_blocksworld(30), "max_steps": 1, "search": False,
         "fallback": "bfs"}, 0.6),
    "value search (80 blocks, after 1 policy action; ~18 s uncancelled)": (
        {"domain": "blocksworld", "problem": long_blocksworld(80), "max_steps": 1, "fallback": None}, 0.6),
}


async def _disconnect_then_watch(server: Server, body: dict, wait_s: float) -> dict:
    before = await server.health()
    t0 = time.perf_counter()
    task = asyncio.ensure_future(request(HOST, server.port, "POST", "/v1/plan", json.dumps(body).encode()))
    await asyncio.sleep(wait_s)  # past the first action: in the phase the case is for
    task.cancel()  # the client goes away: its connection is closed
    gone = time.perf_counter()
    while True:
        h = await server.health()
        if h["cancel_stops"] > before["cancel_stops"] and h["active_streams"] == 0:
            return {"server_ms": h["cancel_ms_last"], "seen_by_client_ms": 1000 * (time.perf_counter() - gone),
                    "client_s_before_leaving": gone - t0}
        if time.perf_counter() - gone > 60:
            return {"server_ms": None, "seen_by_client_ms": None}
        await asyncio.sleep(0.002)


def cancel(args: argparse.Namespace) -> dict:
    server = Server()
    out = {}
    try:
        for name, (body, wait_s) in CANCEL_CASES.items():
            rows = [asyncio.run(_disconnect_then_watch(server, body, wait_s)) for _ in range(args.repeats)]
            server_ms = [r["server_ms"] for r in rows if r["server_ms"] is not None]
            seen = [round(r["seen_by_client_ms"], 1) for r in rows if r["seen_by_client_ms"] is not None]
            out[name] = {"runs": rows, "server_ms_max": max(server_ms) if server_ms else None,
                         "seen_ms_max": max(seen) if seen else None, "stopped": len(server_ms)}
            print(f"{name:<70} stopped {len(server_ms)}/{len(rows)}; cancel -> work stopped (server) max "
                  f"{out[name]['server_ms_max']} ms; disconnect -> /healthz shows it max "
                  f"{out[name]['seen_ms_max']} ms")
    finally:
        server.stop()
    print("target: <= 100 ms from disconnect to the plan's work stopping, in the model, the fallback and the "
          "value search")
    return out


# -------------------------------------------------------------------------------------------------- soak
BAD_BODIES = [b"{not json", b'{"domain": "joint_bar_macro"}', b'{"domain": "nowhere", "problem": "(x)"}',
              json.dumps({"domain": "joint_bar_macro", "state": ["(angle_joint nothing here)"], "goal": []}).encode()]


async def soak_run(server: Server, seconds: float, rate: float) -> dict:
    rng = random.Random(0)
    counts = {"valid": 0, "valid_failed": 0, "bad": 0, "bad_not_4xx": 0, "disconnect": 0}
    failures: list[str] = []
    pending: set[asyncio.Task] = set()

    async def one(kind: str, problem: Path) -> None:
        if kind == "valid":
            r = await request(HOST, server.port, "POST", "/v1/plan", plan_body(problem))
            if not plan_ok(r, problem):
                counts["valid_failed"] += 1
                failures.append(r.error or f"HTTP {r.status} {r.lines[-1:]}")
        elif kind == "bad":
            r = await request(HOST, server.port, "POST", "/v1/plan", rng.choice(BAD_BODIES))
            counts["bad_not_4xx"] += not 400 <= r.status < 500
        else:
            await request(HOST, server.port, "POST", "/v1/plan", plan_body(problem), stop_after_lines=2)
        counts[kind] += 1

    t0 = time.perf_counter()
    i = 0
    while time.perf_counter() - t0 < seconds:
        kind = rng.choices(["valid", "bad", "disconnect"], [8, 1, 1])[0]
        t = asyncio.ensure_future(one(kind, PROBLEMS[i % len(PROBLEMS)]))
        pending.add(t)
        t.add_done_callback(pending.discard)
        i += 1
        await asyncio.sleep(max(0.0, t0 + i / rate - time.perf_counter()))
    await asyncio.gather(*pending)
    return {**counts, "failure_examples": failures[:3], "sent": i, "seconds": time.perf_counter() - t0}


def soak(args: argparse.Namespace) -> dict:
    server = Server("--workers", str(args.workers))
    try:
        asyncio.run(soak_run(server, 10, args.rate))  # warm: models, caches, thread pools at their size
        before = server.usage()
        result = asyncio.run(soak_run(server, args.seconds, args.rate))
        time.sleep(2)
        after = server.usage()
        health = asyncio.run(server.health())
    finally:
        server.stop()
    growth = 100 * (after["rss_kb"] - before["rss_kb"]) / before["rss_kb"]
    out = {**result, "before": before, "after": after, "rss_growth_pct": growth,
           "active_streams_after": health["active_streams"], "live_sessions_after": health["live_sessions"]}
    print(f"soak {result['seconds']:.0f} s at {args.rate:g} requests/s ({result['sent']} sent): valid "
          f"{result['valid']} ({result['valid_failed']} failed), bad {result['bad']} ({result['bad_not_4xx']} not "
          f"4xx), "
          f"disconnects {result['disconnect']}")
    print(f"  resident memory {before['rss_kb'] / 1024:.0f} -> {after['rss_kb'] / 1024:.0f} MB ({growth:+.1f} %), "
          f"threads "
          f"{before['threads']} -> {after['threads']}, descriptors {before['fds']} -> {after['fds']}, active streams "
          f"after {health['active_streams']} (one worker's counters)")
    print("targets: 0 errors on valid requests, memory growth <= 10 %, no leaked sessions, threads or descriptors")
    return out


# -------------------------------------------------------------------------------------------------- kill
async def kill_run(server: Server, streams: int) -> dict:
    problems = [PROBLEMS[500 + i] for i in range(streams)]
    # long enough to be mid-stream at the kill: every action waits on a slow reader, 0.1 s per line
    replies: list[Reply | None] = [None] * streams
    started = asyncio.Event()
    seen_workers: dict[int, str] = {}

    async def slow(i: int) -> None:
        body = plan_body(problems[i])
        reader, writer = await asyncio.open_connection(HOST, server.port)
        writer.write((f"POST /v1/plan HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: application/json\r\n"
                      f"Content-Length: {len(body)}\r\n\r\n").encode() + body)
        await writer.drain()
        data = b""
        try:
            while chunk := await reader.read(256):
                data += chunk
                if b"x-teriyaki-worker" in data.lower() and i not in seen_workers:
                    head = data.split(b"\r\n\r\n")[0].decode().lower()
                    seen_workers[i] = head.split("x-teriyaki-worker:")[1].split("\r\n")[0].strip()
                    if len(seen_workers) == streams:
                        started.set()
                await asyncio.sleep(0.1)
            error = None
        except OSError as e:
            error = f"{type(e).__name__}"
        writer.close()
        r = Reply(status=200, error=error)
        body_text = data.split(b"\r\n\r\n", 1)[1] if b"\r\n\r\n" in data else b""
        r.lines = [x for x in _dechunk(body_text).decode(errors="replace").split("\n") if x]
        replies[i] = r

    tasks = [asyncio.ensure_future(slow(i)) for i in range(streams)]
    await asyncio.wait_for(started.wait(), 60)
    counts = collections.Counter(seen_workers.values())
    victim = int(min(counts, key=counts.get))  # the worker with fewer streams: others must survive it
    os.kill(victim, signal.SIGKILL)
    await asyncio.gather(*tasks)
    on_victim = [i for i in range(streams) if int(seen_workers[i]) == victim]
    complete = [i for i in range(streams) if replies[i].events() and replies[i].events()[-1].get("type") == "summary"]
    valid = [i for i in complete if plan_ok(replies[i], problems[i])]
    duplicated = [i for i in complete if sum(e.get("type") == "summary" for e in replies[i].events()) != 1]
    others_lost = [i for i in range(streams) if i not in on_victim and i not in valid]
    # the next request: a new connection after the kill (uvicorn's supervisor starts a new worker)
    nexts = [await request(HOST, server.port, "POST", "/v1/plan", plan_body(PROBLEMS[i])) for i in range(6)]
    t_kill = time.perf_counter()
    while len([p for p in server.pids()[1:] if p != victim and _is_worker(p)]) < 2 and \
            time.perf_counter() - t_kill < 60:  # uvicorn's supervisor replaces it
        await asyncio.sleep(0.2)
    replaced = [p for p in server.pids()[1:] if p != victim and _is_worker(p)]
    return {"streams": streams, "victim_pid": victim, "streams_on_victim": len(on_victim),
            "victim_streams_complete": len([i for i in on_victim if i in complete]),
            "others": streams - len(on_victim), "others_valid": len([i for i in valid if i not in on_victim]),
            "others_lost": len(others_lost), "duplicated": len(duplicated),
            "next_requests_ok": sum(plan_ok(r, PROBLEMS[i]) for i, r in enumerate(nexts)),
            "workers_after": len(replaced),
            "victim_client_saw": [replies[i].error or "stream ended without its summary line" for i in on_victim
                                  if i not in complete][:2]}


def _is_worker(pid: int) -> bool:
    """A uvicorn worker, not multiprocessing's resource tracker (also a child of the server)."""
    try:
        return b"resource_tracker" not in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def _dechunk(data: bytes) -> bytes:
    out = b""
    while data:
        size_line, _, rest = data.partition(b"\r\n")
        try:
            size = int(size_line, 16)
        except ValueError:
            break
        if size == 0:
            break
        out += rest[:size]
        data = rest[size + 2:]
    return out


def kill(args: argparse.Namespace) -> dict:
    server = Server("--workers", "2")
    try:
        asyncio.run(burst_once(server, 20, 900))
        out = asyncio.run(kill_run(server, args.streams))
    finally:
        server.stop()
    print(f"SIGKILL of worker {out['victim_pid']} with {out['streams_on_victim']} of {out['streams']} streams on it: "
          f"the other {out['others']} streams: {out['others_valid']} complete and valid, {out['others_lost']} lost, "
          f"{out['duplicated']} duplicated; its clients saw: {out['victim_client_saw']}; next 6 requests ok: "
          f"{out['next_requests_ok']}; workers running after it: {out['workers_after']}")
    print("target: 0 lost or duplicated responses other than the killed worker's streams; the next request succeeds")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("phase", choices=["burst", "cancel", "soak", "kill"])
    ap.add_argument("--clients", default="50,200")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=600)
    ap.add_argument("--rate", type=float, default=10)
    ap.add_argument("--streams", type=int, default=8)
    ap.add_argument("--json", help="write the figures here (merged into the file's other phases)")
    args = ap.parse_args()
    args.clients = [int(x) for x in args.clients.split(",")]
    args.workers = [int(x) for x in str(args.workers).split(",")]
    if args.phase == "soak":
        args.workers = args.workers[-1]
    out = {"burst": burst, "cancel": cancel, "soak": soak, "kill": kill}[args.phase](args)
    if args.json:
        path = Path(args.json)
        data = json.loads(path.read_text()) if path.exists() else {}
        data[args.phase] = {"machine": f"{os.cpu_count()} cores, this CPU", "figures": out}
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(data, indent=1))
        tmp.replace(path)


if __name__ == "__main__":
    main()
