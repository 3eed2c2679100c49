"""Hostile input over HTTP against a real `teriyaki serve` on loopback: malformed and oversized requests.

    python benchmarks/serve_fuzz.py [--requests 2400] [--seed 0] [--json reports/serve_fuzz.json]

Kinds (in equal shares): random bytes, JSON of the wrong shape or types, JSON nested 100,000 deep, PDDL
mutated at random (parentheses, tokens, bytes cut or doubled), facts with unknown predicates, wrong
arities, unicode and control characters, problems with 5,000 objects, bodies over the size limit, bodies
that lie about their length, completions with bad parameters, plans for /v1/validate mutated at random,
unknown paths and methods; and, at the same time, slow clients that send a byte every half second.
Counts every status, every 500, every request without an answer within 60 s (a hang), every 4xx whose
error is not the one-line `{"error": {"message"}}`; after it, the server must still plan a problem.
Target (issue 23): 0 responses with status 500 and 0 hangs over >= 2000 hostile requests.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import os
import random
import time
from pathlib import Path

from rawhttp import request
from serve_load import HOST, PROBLEMS, Server, plan_body, plan_ok

from teriyaki.domains import resolve_domain
from teriyaki.domains.blocksworld import problem_pddl

BLOCKS_DOMAIN = resolve_domain("blocksworld").text
PROMPT = "(:init (free gripper1)) (:goal (and (angle_joint angle0 joint1))) ###"
JUNK = "()\"\\ \n\t:?-;\x00\x07é中\u202e\ud7ff\U0001f600"


def mutate(text: str, rng: random.Random) -> str:
    chars = list(text)
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(chars))
        op = rng.randrange(4)
        if op == 0:
            del chars[i]
        elif op == 1:
            chars.insert(i, rng.choice(JUNK))
        elif op == 2:
            chars[i:i] = chars[i:i + rng.randint(1, 40)]
        else:
            chars = chars[:i]
            break
    return "".join(chars) or "("


def junk_text(rng: random.Random, n: int) -> str:
    return "".join(rng.choice(JUNK + "abcdefgh") for _ in range(n))


def hostile(kind: str, rng: random.Random) -> tuple[str, str, bytes | None, dict, bytes | None]:
    """(method, path, body, headers, raw request) of one hostile request of `kind`."""
    problem = rng.choice(PROBLEMS[:50]).read_text()
    if kind == "bytes":
        path = rng.choice(["/v1/plan", "/v1/validate", "/v1/completions"])
        return "POST", path, os.urandom(rng.randint(0, 3000)), {}, None
    if kind == "shape":
        values = [None, 0, -1, 1e308, True, "", "x" * 5000, [], {}, [[[]]], {"a": {"b": []}}, ["(on a b)"] * 3]
        fields = ["domain", "problem", "state", "goal", "model", "mask", "fallback", "max_steps", "stream", "format",
                  "time_limit", "search", "plan", "prompt", "temperature", "stop", "n", "max_tokens"]
        body = {f: rng.choice(values) for f in rng.sample(fields, rng.randint(1, 6))}
        if rng.random() < 0.5:
            body["domain"] = rng.choice(["joint_bar_macro", "blocksworld", "teriyaki-joint_bar_macro"])
        return "POST", rng.choice(["/v1/plan", "/v1/validate", "/v1/completions"]), json.dumps(body).encode(), {}, None
    if kind == "deep":
        depth = rng.choice([1000, 100_000])
        body = ("[" * depth + "]" * depth) if rng.random() < 0.5 else \
            json.dumps({"domain": "joint_bar_macro", "problem": "(" * depth + ")" * depth})
        return "POST", "/v1/plan", body.encode(), {}, None
    if kind == "pddl":
        body = {"domain": rng.choice(["joint_bar_macro", "joint_bar_no_macro"]), "problem": mutate(problem, rng)}
        if rng.random() < 0.3:
            body["domain"] = mutate(BLOCKS_DOMAIN, rng) if rng.random() < 0.5 else "(define"
        path = rng.choice(["/v1/plan", "/v1/validate"])
        if path == "/v1/validate":
            body["plan"] = mutate("0.00100: (rotate joint1)\n", rng)
        return "POST", path, json.dumps(body).encode(), {}, None
    if kind == "facts":
        atoms = [f"({junk_text(rng, rng.randint(0, 12))})", "(angle_joint angle0)", "(angle_joint a b c d)",
                 "(unknown x y)", "((nested))", "(" * 50, "(free gripper1)", "(and (not (x)))", junk_text(rng, 40)]
        body = {"domain": "joint_bar_macro", "state": rng.sample(atoms, 3), "goal": rng.choice([atoms[:2], "(", []])}
        return "POST", "/v1/plan", json.dumps(body).encode(), {}, None
    if kind == "objects":
        blocks = [f"b{i}" for i in range(5000)]
        return "POST", "/v1/plan", json.dumps({"domain": "blocksworld", "problem": problem_pddl(
            [blocks[:2500], blocks[2500:]], [blocks])}).encode(), {}, None
    if kind == "oversized":
        return "POST", "/v1/plan", json.dumps({"domain": "joint_bar_macro", "problem": problem + " " * 2_100_000}
                                               ).encode(), {}, None
    if kind == "lying":
        body = plan_body(PROBLEMS[0])
        claimed = rng.choice([0, 5, len(body) * 2, 10**12, -1])
        head = f"POST /v1/plan HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: application/json\r\n" \
               f"Content-Length: {claimed}\r\n\r\n"
        return "POST", "/v1/plan", None, {}, head.encode() + body
    if kind == "completions":
        body = {"model": rng.choice(["teriyaki-joint_bar_macro", "nope", "", "teriyaki-blocksworld"]),
                "prompt": rng.choice([mutate(PROMPT, rng), ["a", "b"], "", junk_text(rng, 200)]),
                "temperature": rng.choice([0, 0.7, "hot", None]), "max_tokens": rng.choice([-5, 0, 10**9, None]),
                "stop": rng.choice([["END"], 5, None]), "stream": rng.choice([True, False]), "n": rng.choice([1, 3])}
        return "POST", "/v1/completions", json.dumps(body).encode(), {}, None
    if kind == "plans":
        body = {"domain": "joint_bar_macro", "problem": problem,
                "plan": mutate("0.00100: (rotate_clockwise joint1 angle0 angle15 gripper1)\n", rng)}
        return "POST", "/v1/validate", json.dumps(body).encode(), {}, None
    # paths and methods
    return rng.choice([("GET", "/v1/plan"), ("DELETE", "/v1/models"), ("GET", "/" + junk_text(rng, 5).replace(" ", "")),
                       ("POST", "/healthz"), ("PUT", "/v1/completions")]) + (None, {}, None)


KINDS = ["bytes", "shape", "deep", "pddl", "facts", "objects", "oversized", "lying", "completions", "plans", "paths"]


async def slow_client(port: int, stop: asyncio.Event, results: list) -> None:
    """Sends its body a byte every half second; must get a 408 and hold nothing else up."""
    body = plan_body(PROBLEMS[1])
    t0 = time.perf_counter()
    try:
        reader, writer = await asyncio.open_connection(HOST, port)
        writer.write(f"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: "
                     f"{len(body)}\r\n\r\n".encode())
        for b in body:
            if stop.is_set() or reader.at_eof():
                break
            writer.write(bytes([b]))
            await writer.drain()
            try:
                status = await asyncio.wait_for(reader.readline(), 0.5)
                if status:
                    results.append((int(status.split()[1]), time.perf_counter() - t0))
                    break
            except asyncio.TimeoutError:
                pass
        writer.close()
    except OSError as e:
        results.append((type(e).__name__, time.perf_counter() - t0))


def one_line_error(lines: list[str]) -> bool:
    try:
        message = json.loads("".join(lines))["error"]["message"]
    except (json.JSONDecodeError, KeyError, TypeError):
        return False
    return isinstance(message, str) and "\n" not in message and len(message) < 1000


async def fuzz(server: Server, n: int, seed: int, concurrency: int = 8) -> dict:
    rng = random.Random(seed)
    statuses: collections.Counter = collections.Counter()
    by_kind: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    fives, hangs, not_one_line, examples = 0, 0, 0, []
    protocol: collections.Counter = collections.Counter()
    stop = asyncio.Event()
    slow_results: list = []
    slow = [asyncio.ensure_future(slow_client(server.port, stop, slow_results)) for _ in range(10)]
    queue = [(KINDS[i % len(KINDS)], *hostile(KINDS[i % len(KINDS)], rng)) for i in range(n)]
    sem = asyncio.Semaphore(concurrency)

    async def one(kind, method, path, body, headers, raw) -> None:
        nonlocal fives, hangs, not_one_line
        async with sem:
            r = await request(HOST, server.port, method, path, body, headers, timeout=60, raw=raw)
        status = r.status if not r.error or r.status else ("hang" if r.error == "timeout" else "closed")
        statuses[status] += 1
        by_kind[kind][status] += 1
        if status == 500:
            fives += 1
            examples.append((kind, r.lines[:1]))
        if status == "hang":
            hangs += 1
        if isinstance(status, int) and 400 <= status < 500 and not one_line_error(r.lines):
            if r.error and not r.lines:  # answered, then reset: the server closes on a body it will not read
                protocol["4xx, body lost to the reset of an unread upload"] += 1
            elif r.lines == ["Invalid HTTP request received."]:  # uvicorn's own answer, before the app
                protocol["4xx from uvicorn's HTTP parser (one plain-text line)"] += 1
            else:
                not_one_line += 1
                examples.append((kind, status, r.lines[:1]))

    t0 = time.perf_counter()
    await asyncio.gather(*(one(*q) for q in queue))
    stop.set()
    await asyncio.gather(*slow)
    after = await request(HOST, server.port, "POST", "/v1/plan", plan_body(PROBLEMS[2]))
    return {"requests": n, "seconds": time.perf_counter() - t0, "status_500": fives, "hangs": hangs,
            "four_xx_not_one_line": not_one_line, "four_xx_other": dict(protocol),
            "statuses": {str(k): v for k, v in statuses.items()},
            "by_kind": {k: {str(s): c for s, c in v.items()} for k, v in by_kind.items()},
            "slow_clients": [(s, round(t, 1)) for s, t in slow_results], "examples": examples[:8],
            "plans_after": plan_ok(after, PROBLEMS[2])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--requests", type=int, default=2400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json")
    args = ap.parse_args()
    server = Server("--max-objects", "2000", "--body-timeout", "5")
    try:
        out = asyncio.run(fuzz(server, args.requests, args.seed))
    finally:
        server.stop()
    print(f"{out['requests']} hostile requests in {out['seconds']:.0f} s: status 500: {out['status_500']}, hangs: "
          f"{out['hangs']}, 4xx without the one-line error: {out['four_xx_not_one_line']}")
    print(f"  4xx told apart: {out['four_xx_other']}")
    print(f"  statuses {out['statuses']}")
    for kind, counts in out["by_kind"].items():
        print(f"  {kind:<12} {counts}")
    print(f"  slow clients (status, s): {out['slow_clients']}; plans a problem after it: {out['plans_after']}")
    if out["examples"]:
        print(f"  examples: {out['examples']}")
    print("target: 0 responses with status 500, 0 hangs over >= 2000 hostile requests")
    if args.json:
        path = Path(args.json)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"machine": f"{os.cpu_count()} cores, this CPU", **out}, indent=1))
        tmp.replace(path)


if __name__ == "__main__":
    main()
