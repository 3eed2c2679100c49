"""`teriyaki serve` beyond one process and one client: workers, the planning scheduler, cancel inside the
searches, exposure without a key, per-key rate limits, Ray Serve, and the inputs the fuzz benchmark found."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import PROBLEMS, free_port, start_server

from teriyaki.domains import resolve_domain
from teriyaki.domains.blocksworld import problem_pddl
from teriyaki.model.shipped import load_planner
from teriyaki.pddl import Task, TeriyakiError, load_problem_text
from teriyaki.pddl.plan import parse_plan
from teriyaki.pddl.validate import validate

httpx = pytest.importorskip("httpx")
pytest.importorskip("fastapi")

MACRO_PROBLEMS = sorted(PROBLEMS.glob("*.pddl"))


def tower(n: int) -> str:
    blocks = [f"b{i}" for i in range(1, n + 1)]
    return problem_pddl([blocks], [list(reversed(blocks))])


def stop(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGTERM)  # the server and the workers or Ray processes it started
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def stream_plan(url: str, problem: Path, headers: dict | None = None) -> tuple[str, list[dict]]:
    body = {"domain": "joint_bar_macro", "problem": problem.read_text()}
    with httpx.stream("POST", url + "/v1/plan", json=body, headers=headers or {}, timeout=120) as r:
        assert r.status_code == 200, r.read()
        return r.headers["x-teriyaki-worker"], [json.loads(line) for line in r.iter_lines() if line]


def assert_valid(problem: Path, events: list[dict]) -> None:
    *actions, summary = events
    assert summary["type"] == "summary" and summary["reached_goal"]
    task = Task.from_files(resolve_domain("joint_bar_macro"), problem)
    assert validate(task, parse_plan("\n".join(e["line"] for e in actions))).valid


# ------------------------------------------------------------------------------------------ workers
def concurrent_plans(url: str, problems: list[Path]) -> list[tuple[str, list[dict]]]:
    """Every problem's (worker, events), all requests in flight together (one thread each)."""
    results: dict[int, tuple[str, list[dict]]] = {}
    errors: list[BaseException] = []

    def one(i: int) -> None:
        try:
            results[i] = stream_plan(url, problems[i])
        except BaseException as e:  # noqa: BLE001 (reported below)
            errors.append(e)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(len(problems))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not errors and len(results) == len(problems), errors[:1]
    return [results[i] for i in range(len(problems))]


def test_two_workers_answer_concurrent_streams_with_valid_plans() -> None:
    proc, url = start_server("--workers", "2")
    try:
        children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
        deadline = time.time() + 120
        while len(children.read_text().split()) < 2:
            assert time.time() < deadline
            time.sleep(0.5)
        workers: set[str] = set()
        for attempt in range(5):  # the kernel hands connections to whichever worker accepts first
            problems = MACRO_PROBLEMS[200 + 20 * attempt:220 + 20 * attempt]
            for problem, (worker, events) in zip(problems, concurrent_plans(url, problems)):
                assert_valid(problem, events)
                workers.add(worker)
            if len(workers) == 2:
                break
        assert len(workers) == 2, "every stream came from one worker"
        assert workers <= {str(p) for p in map(int, children.read_text().split())}
    finally:
        stop(proc)


def test_the_scheduler_runs_first_actions_first_and_grows_past_a_long_step() -> None:
    from teriyaki.serve.scheduler import StepScheduler

    async def main() -> tuple[list[str], bool]:
        scheduler = StepScheduler(threads=2, patience=0.02)
        order: list[str] = []
        release = threading.Event()
        long = asyncio.ensure_future(scheduler.run(5, release.wait, 60))  # a step that holds its thread
        await asyncio.sleep(0.05)
        # queued behind it: a later action (priority 3) and two first actions (priority 0); one thread more
        # starts because the first has been busy longer than its patience, and takes them most urgent first
        steps = [scheduler.run(p, order.append, name) for p, name in ((3, "late"), (0, "first-a"), (0, "first-b"))]
        await asyncio.wait_for(asyncio.gather(*steps), 30)
        release.set()
        return order, await long

    order, released = asyncio.run(main())
    assert order == ["first-a", "first-b", "late"] and released


# ------------------------------------------------------------------------------------------- cancel
def _cancel_mid_plan(planner, task: Task, settle_s: float):
    stream = planner.plan(task)
    latencies: list[float] = []
    stream.on_stopped = latencies.append
    assert next(stream) is not None
    worker = threading.Thread(target=lambda: list(stream))
    worker.start()
    time.sleep(settle_s)  # now inside the search that follows the model's first action
    stream.cancel()
    worker.join(120)
    return stream, latencies, worker


def test_cancel_stops_a_fallback_search() -> None:
    domain = resolve_domain("blocksworld")
    task = Task(domain, load_problem_text(tower(30), domain))  # bfs from 30 blocks: hours
    planner = load_planner("blocksworld", domain, fallback="bfs", max_steps=1, search=False)
    stream, latencies, worker = _cancel_mid_plan(planner, task, 0.5)
    assert not worker.is_alive() and len(latencies) == 1
    assert stream.summary.stop_reason == "cancelled" and not stream.summary.reached_goal


@pytest.mark.parametrize("name", ["bfs", "gbfs", "ff"])
def test_every_search_reads_the_cancel_token(name: str) -> None:
    from teriyaki.planners import PLANNERS, PlannerCancelled, cancel_scope

    domain = resolve_domain("blocksworld")
    task = Task(domain, load_problem_text(tower(80), domain))  # more expansions than any check interval
    token = threading.Event()
    token.set()  # cancelled before it starts: the search must stop at its first check
    with cancel_scope(token), pytest.raises(PlannerCancelled):
        PLANNERS[name](task)
    assert PLANNERS[name](Task(domain, load_problem_text(tower(3), domain))).plan  # outside the scope: plans


def test_cancel_stops_the_relational_value_search() -> None:
    domain = resolve_domain("blocksworld")
    task = Task(domain, load_problem_text(tower(80), domain))  # its value search alone takes ~18 s here
    planner = load_planner("blocksworld", domain, fallback=None, max_steps=1)
    stream, latencies, worker = _cancel_mid_plan(planner, task, 0.5)
    assert not worker.is_alive() and len(latencies) == 1
    assert stream.summary.stop_reason == "cancelled" and stream.summary.steps < 80


def test_a_disconnect_stops_the_fallback_search_on_the_server() -> None:
    proc, url = start_server("--time-limit", "600")
    try:
        body = {"domain": "blocksworld", "problem": tower(30), "max_steps": 1, "search": False, "fallback": "bfs"}
        with httpx.stream("POST", url + "/v1/plan", json=body, timeout=60) as r:
            assert json.loads(next(r.iter_lines()))["type"] == "action"
            time.sleep(0.5)  # the bfs from 30 blocks has started; uncancelled it would run for the time limit
        deadline = time.time() + 60
        while True:
            health = httpx.get(url + "/healthz", timeout=5).json()
            if health["cancel_stops"] >= 1 and health["active_streams"] == 0:
                break  # the server's counter: the stream's work has returned after its cancel
            assert time.time() < deadline, health
            time.sleep(0.1)
        assert health["cancelled"] >= 1
    finally:
        stop(proc)


# --------------------------------------------------------------------------------- keys and limits
def test_a_non_loopback_bind_without_an_api_key_refuses_to_start() -> None:
    cmd = [sys.executable, "-m", "teriyaki.cli", "serve", "--host", "0.0.0.0", "--port", str(free_port())]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and "needs an API key" in r.stderr

    from teriyaki.serve.config import ServerOptions
    from teriyaki.serve.launch import check_exposure

    check_exposure("0.0.0.0", ServerOptions(), insecure=True)  # said --insecure: allowed
    check_exposure("0.0.0.0", ServerOptions(api_keys=("k",)), insecure=False)
    for host in ("127.0.0.1", "::1", "localhost", "127.0.0.5"):
        check_exposure(host, ServerOptions(), insecure=False)
    with pytest.raises(TeriyakiError):
        check_exposure("robots.example", ServerOptions(), insecure=False)


def test_each_api_key_has_its_own_rate_limit() -> None:
    proc, url = start_server("--api-key", "key-a", "--api-key", "key-b", "--rate-limit", "0.5", "--rate-burst", "3")
    try:
        def status(key: str) -> httpx.Response:
            return httpx.get(url + "/v1/models", headers={"X-API-Key": key}, timeout=10)

        assert [status("key-a").status_code for _ in range(3)] == [200, 200, 200]
        over = status("key-a")
        assert over.status_code == 429 and int(over.headers["retry-after"]) >= 1
        assert "rate limit" in over.json()["error"]["message"] and "\n" not in over.json()["error"]["message"]
        assert status("key-b").status_code == 200  # the other key is not held back
        assert status("wrong").status_code == 401
        assert httpx.get(url + "/healthz", timeout=10).json()["rate_limited"] == 1
    finally:
        stop(proc)


def test_inputs_the_fuzz_benchmark_found_are_4xx_with_one_line() -> None:
    proc, url = start_server("--body-timeout", "1")
    try:
        domain_text = resolve_domain("blocksworld").text.replace(":precondition (holding ?ob)",
                                                                  ":precondition (holding ob)")
        cases = [
            (b"{\"domain\": \"\xff\"}", 400, "UTF-8"),
            (("[" * 100_000 + "]" * 100_000).encode(), 400, "nested"),
            (json.dumps({"domain": domain_text, "problem": tower(3)}).encode(), 400, "ob"),
            (json.dumps({"domain": "joint_bar_macro", "problem": "(" * 50_000 + ")" * 50_000}).encode(), 400, ""),
        ]
        for body, code, needle in cases:
            r = httpx.post(url + "/v1/plan", content=body, headers={"Content-Type": "application/json"}, timeout=60)
            message = r.json()["error"]["message"]
            assert r.status_code == code and needle in message and "\n" not in message, (r.status_code, message)
        r = httpx.delete(url + "/v1/models", timeout=10)
        assert r.status_code == 405 and r.json()["error"]["message"] == "DELETE /v1/models: Method Not Allowed"
        assert httpx.get(url + "/nowhere", timeout=10).json()["error"]["message"] == "GET /nowhere: Not Found"
    finally:
        stop(proc)


def test_a_slow_body_gets_408_and_holds_nothing_up() -> None:
    import socket

    proc, url = start_server("--body-timeout", "1")
    try:
        port = int(url.rsplit(":", 1)[1])
        with socket.create_connection(("127.0.0.1", port), timeout=30) as slow:
            slow.sendall(b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         b"Content-Length: 1000\r\n\r\n{")
            _, events = stream_plan(url, MACRO_PROBLEMS[0])  # served while the slow client holds its connection
            assert_valid(MACRO_PROBLEMS[0], events)
            reply = b""
            while b"\r\n\r\n" not in reply or len(reply.split(b"\r\n\r\n", 1)[1]) < _length(reply):
                chunk = slow.recv(4096)  # the headers and the body may come in separate segments
                if not chunk:
                    break
                reply += chunk
        assert reply.startswith(b"HTTP/1.1 408") and b"not received within 1 s" in reply, reply
    finally:
        stop(proc)


def _length(reply: bytes) -> int:
    head = reply.split(b"\r\n\r\n", 1)[0].decode().lower()
    return next((int(line.split(":", 1)[1]) for line in head.split("\r\n") if line.startswith("content-length:")), 0)


# ----------------------------------------------------------------------------------------- Ray Serve
def test_ray_serve_deployment_plans_one_problem_end_to_end(tmp_path: Path) -> None:
    pytest.importorskip("ray.serve", reason="Ray Serve is not installed (pip install 'ray[serve]')")
    port = free_port()
    log = open(tmp_path / "serve.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "teriyaki.cli", "serve", "--ray", "--port", str(port),
                             "--replicas", "1"], stdout=log, stderr=log, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 240
        while True:
            try:
                if httpx.get(url + "/healthz", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert proc.poll() is None and time.time() < deadline, (tmp_path / "serve.log").read_text()[-2000:]
            time.sleep(1)
        _, events = stream_plan(url, MACRO_PROBLEMS[3])
        assert_valid(MACRO_PROBLEMS[3], events)
        r = httpx.post(url + "/v1/plan", json={"domain": "nowhere"}, timeout=30)
        assert r.status_code == 400 and "not a built-in" in r.json()["error"]["message"]
        proc.send_signal(signal.SIGTERM)  # serve and Ray shut down with it
        assert proc.wait(timeout=120) == 0
    finally:
        if proc.poll() is None:
            stop(proc)
        else:
            try:
                os.killpg(proc.pid, signal.SIGKILL)  # anything Ray left in the session
            except ProcessLookupError:
                pass
        log.close()

