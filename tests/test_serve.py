"""`teriyaki serve` for real: a uvicorn server on a free localhost port, driven by httpx and by the
official openai client: streaming (NDJSON, SSE), completions in the paper's format, validation,
disconnects, bad input, limits, API keys and concurrent streams."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

httpx = pytest.importorskip("httpx")
pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

from conftest import REFERENCE, free_port, start_server  # noqa: E402

from teriyaki.data.formats import paper_prompt  # noqa: E402
from teriyaki.domains import resolve_domain  # noqa: E402
from teriyaki.domains.blocksworld import problem_pddl  # noqa: E402
from teriyaki.pddl import Task  # noqa: E402
from teriyaki.pddl.plan import parse_plan  # noqa: E402
from teriyaki.pddl.validate import validate  # noqa: E402
from teriyaki.serve.tasks import goal_facts  # noqa: E402

KEY = "test-key-0123"
PROBLEMS = sorted((REFERENCE / "test" / "problems").glob("*.pddl"))
HEADERS = {"Authorization": f"Bearer {KEY}"}


@pytest.fixture(scope="module")
def server():
    proc, url = start_server("--api-key", KEY, "--max-request-bytes", "200000", "--max-objects", "200")
    yield url
    proc.terminate()
    proc.wait(timeout=30)


def plan_ndjson(url: str, body: dict) -> list[dict]:
    with httpx.stream("POST", url + "/v1/plan", json=body, headers=HEADERS, timeout=60) as r:
        assert r.status_code == 200, r.read()
        assert r.headers["content-type"].startswith("application/x-ndjson")
        return [json.loads(line) for line in r.iter_lines() if line]


def test_plan_streams_valid_actions_then_a_summary(server: str) -> None:
    domain = resolve_domain("joint_bar_macro")
    for f in PROBLEMS[:5]:
        events = plan_ndjson(server, {"domain": "joint_bar_macro", "problem": f.read_text()})
        *actions, summary = events
        assert all(e["type"] == "action" for e in actions) and summary["type"] == "summary"
        assert summary["reached_goal"] and summary["steps"] == len(actions) > 0
        plan = parse_plan("\n".join(e["line"] for e in actions))
        assert validate(Task.from_files(domain, f), plan).valid


def test_sse_and_non_streaming_give_the_same_plan(server: str) -> None:
    body = {"domain": "joint_bar_no_macro", "problem": PROBLEMS[7].read_text()}
    ndjson = [e["action"] for e in plan_ndjson(server, body)[:-1]]
    with httpx.stream("POST", server + "/v1/plan", json=body, headers={**HEADERS, "Accept": "text/event-stream"},
                      timeout=60) as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        text = r.read().decode()
    events = [json.loads(line[len("data: "):]) for line in text.splitlines() if line.startswith("data: ")]
    assert [e["action"] for e in events if e["type"] == "action"] == ndjson
    assert "event: summary" in text
    whole = httpx.post(server + "/v1/plan", json={**body, "stream": False}, headers=HEADERS, timeout=60).json()
    assert [line.split(": ", 1)[1] for line in whole["plan"]] == ndjson and whole["summary"]["reached_goal"]


def test_state_and_goal_as_facts_on_the_standard_instance(server: str) -> None:
    domain = resolve_domain("joint_bar_macro")
    task = Task.from_files(domain, PROBLEMS[3])
    state = [f"({' '.join(f)})" for f in task.facts(task.init)]
    events = plan_ndjson(server, {"domain": "joint_bar_macro", "state": state, "goal": goal_facts(task)})
    assert events[-1]["reached_goal"]
    assert validate(task, parse_plan("\n".join(e["line"] for e in events[:-1]))).valid


def test_validate_endpoint(server: str) -> None:
    f = PROBLEMS[0]
    plan = (REFERENCE / "test" / "probe_macro" / (f.stem + ".plan"))
    plan_text = plan.read_text() if plan.exists() else "\n".join(
        e["line"] for e in plan_ndjson(server, {"domain": "joint_bar_macro", "problem": f.read_text()})[:-1])
    ok = httpx.post(server + "/v1/validate", headers=HEADERS, timeout=60,
                    json={"domain": "joint_bar_macro", "problem": f.read_text(), "plan": plan_text}).json()
    assert ok["valid"] is True
    short = "\n".join(plan_text.strip().splitlines()[:-1])
    bad = httpx.post(server + "/v1/validate", headers=HEADERS, timeout=60,
                     json={"domain": "joint_bar_macro", "problem": f.read_text(), "plan": short}).json()
    assert bad["valid"] is False and bad["failure"]["kind"] == "goal"
    from test_pddl_features import COST_DOMAIN, COST_PROBLEM  # a user's domain as text: upper case, action costs

    priced = httpx.post(server + "/v1/validate", headers=HEADERS, timeout=60,
                        json={"domain": COST_DOMAIN.upper(), "problem": COST_PROBLEM,
                              "plan": "(drive a b)\n(drive b c)\n(drive c d)\n"}).json()
    assert priced["valid"] is True and priced["cost"] == 6


def test_openai_client_completions_stream_and_not(server: str) -> None:
    openai = pytest.importorskip("openai")
    client = openai.OpenAI(base_url=server + "/v1", api_key=KEY)
    assert "teriyaki-joint_bar_macro" in [m.id for m in client.models.list()]
    for name, f in (("joint_bar_macro", PROBLEMS[11]), ("joint_bar_no_macro", PROBLEMS[12])):
        domain = resolve_domain(name)
        task = Task.from_files(domain, f)
        prompt = paper_prompt(task, "NO-MACRO" if "no_macro" in name else None)
        # the paper's call: temperature 0, stop at END
        whole = client.completions.create(model="teriyaki-joint_bar_macro", prompt=prompt, temperature=0,
                                          max_tokens=1000, stop=["END"])
        text = whole.choices[0].text
        assert text.startswith(" 0.00100: (") and "END" not in text and whole.choices[0].finish_reason == "stop"
        assert validate(task, parse_plan(text)).valid
        pieces = [c.choices[0].text for c in client.completions.create(
            model="teriyaki-joint_bar_macro", prompt=prompt, temperature=0, stop=["END"], stream=True)]
        assert "".join(pieces) == text and len([p for p in pieces if p.strip()]) == len(parse_plan(text))
    no_stop = client.completions.create(model="teriyaki-joint_bar_macro", prompt=prompt, temperature=0)
    assert no_stop.choices[0].text.endswith("\n END")
    with pytest.raises(openai.BadRequestError, match="temperature"):
        client.completions.create(model="teriyaki-joint_bar_macro", prompt=prompt, temperature=0.7)


def long_blocksworld(n: int = 40) -> str:
    blocks = [f"b{i}" for i in range(1, n + 1)]
    return problem_pddl([blocks], [list(reversed(blocks))])


def test_a_client_that_disconnects_cancels_its_stream(server: str) -> None:
    body = {"domain": "blocksworld", "problem": long_blocksworld(), "max_steps": 1000}
    with httpx.stream("POST", server + "/v1/plan", json=body, headers=HEADERS, timeout=60) as r:
        first = next(r.iter_lines())
        assert json.loads(first)["type"] == "action"
    # the connection is closed here, long before a 40-block plan (~80 actions) is written
    deadline = time.time() + 30
    while True:
        health = httpx.get(server + "/healthz", timeout=5).json()
        if health["active_streams"] == 0 and health["cancelled"] >= 1:
            break
        assert time.time() < deadline, health
        time.sleep(0.1)


def test_bad_input_is_a_4xx_with_one_line(server: str, tmp_path: Path) -> None:
    broken = PROBLEMS[0].read_text().replace("(:goal", "(:goal (", 1)
    r = httpx.post(server + "/v1/plan", headers=HEADERS, timeout=30, json={"domain": "joint_bar_macro",
                                                                           "problem": broken})
    assert r.status_code == 400
    message = r.json()["error"]["message"]
    assert "\n" not in message and message.startswith("problem")
    # the CLI says the same of the same text
    (tmp_path / "problem").write_text(broken)
    cli = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan", "joint_bar_macro", "problem"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert cli.returncode == 2 and cli.stderr.strip() == f"teriyaki: error: {message}"
    for body, status, needle in [
        ({"domain": "joint_bar_macro", "state": ["(angle_joint angle0 nojoint)"], "goal": []}, 400, "unknown"),
        ({"domain": "nowhere", "problem": "x"}, 400, "not a built-in"),
        ({"domain": "joint_bar_macro", "problem": PROBLEMS[0].read_text(), "colour": 1}, 422, "colour"),
        ({"domain": "joint_bar_macro", "problem": PROBLEMS[0].read_text(), "max_steps": 10**6}, 400, "max_steps"),
    ]:
        r = httpx.post(server + "/v1/plan", headers=HEADERS, timeout=30, json=body)
        assert r.status_code == status and needle in r.json()["error"]["message"], r.text
    r = httpx.post(server + "/v1/plan", headers={**HEADERS, "Content-Type": "application/json"}, timeout=30,
                   content=b"{not json")
    assert r.status_code == 400 and "not JSON" in r.json()["error"]["message"]


def test_limits(server: str) -> None:
    huge = {"domain": "joint_bar_macro", "problem": PROBLEMS[0].read_text() + " " * 300_000}
    r = httpx.post(server + "/v1/plan", headers=HEADERS, timeout=30, json=huge)
    assert r.status_code == 413
    many = {"domain": "blocksworld", "problem": long_blocksworld(250)}
    r = httpx.post(server + "/v1/plan", headers=HEADERS, timeout=30, json=many)
    assert r.status_code == 400 and "at most 200" in r.json()["error"]["message"]


def test_api_key(server: str) -> None:
    body = {"domain": "joint_bar_macro", "problem": PROBLEMS[0].read_text(), "stream": False}
    assert httpx.post(server + "/v1/plan", json=body, timeout=30).status_code == 401
    assert httpx.post(server + "/v1/plan", json=body, timeout=30, headers={"X-API-Key": "wrong"}).status_code == 401
    assert httpx.post(server + "/v1/plan", json=body, timeout=30, headers={"X-API-Key": KEY}).status_code == 200
    assert httpx.get(server + "/healthz", timeout=5).status_code == 200  # liveness needs no key


def test_twenty_concurrent_streams(server: str) -> None:
    domain = resolve_domain("joint_bar_macro")
    results: dict[int, list[dict]] = {}
    errors: list[BaseException] = []

    def one(i: int) -> None:
        try:
            results[i] = plan_ndjson(server, {"domain": "joint_bar_macro", "problem": PROBLEMS[100 + i].read_text()})
        except BaseException as e:  # noqa: BLE001 (reported below)
            errors.append(e)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not errors and len(results) == 20
    for i, events in results.items():
        task = Task.from_files(domain, PROBLEMS[100 + i])
        assert events[-1]["reached_goal"]
        assert validate(task, parse_plan("\n".join(e["line"] for e in events[:-1]))).valid


def test_binds_localhost_by_default_and_needs_no_key_when_none_is_set() -> None:
    proc, url = start_server("--no-preload")
    try:
        body = {"domain": "blocksworld", "problem": long_blocksworld(6), "stream": False}
        r = httpx.post(url + "/v1/plan", json=body, timeout=60)
        assert r.status_code == 200 and r.json()["summary"]["reached_goal"]
        port = int(url.rsplit(":", 1)[1])
        listening = [line.split()[1] for line in Path("/proc/net/tcp").read_text().splitlines()[1:]
                     if line.split()[3] == "0A"] if Path("/proc/net/tcp").exists() else []
        if listening:  # local_address of listening sockets, hex IP:port; 0100007F is 127.0.0.1
            assert f"0100007F:{port:04X}" in listening and f"00000000:{port:04X}" not in listening
    finally:
        proc.terminate()
        proc.wait(timeout=30)


# ------------------------------------------------------------------ `plan --backend openai`, the paper's client
def test_openai_backend_against_our_server(server: str) -> None:
    f = PROBLEMS[21]
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan", "joint_bar_no_macro", str(f), "--backend",
                        "openai", "--base-url", server + "/v1", "--model", "teriyaki-joint_bar_macro", "--api-key",
                        KEY, "--json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    *lines, summary = r.stdout.strip().splitlines()
    summary = json.loads(summary)
    assert summary["reached_goal"] and summary["fallback_actions"] == 0 and summary["model_actions"] == len(lines)
    assert validate(Task.from_files(resolve_domain("joint_bar_no_macro"), f), parse_plan("\n".join(lines))).valid


class FakeCompletions:
    """An OpenAI-compatible server that streams a canned completion, line by line."""

    def __init__(self, text: str) -> None:
        import uvicorn
        from fastapi import FastAPI
        from fastapi.responses import StreamingResponse

        app = FastAPI()

        @app.post("/v1/completions")
        async def completions() -> StreamingResponse:
            async def events():
                for i, piece in enumerate(text.split("\n")):
                    chunk = {"id": "x", "object": "text_completion", "created": 0, "model": "fake",
                             "choices": [{"text": ("\n" if i else "") + piece, "index": 0, "logprobs": None,
                                          "finish_reason": None}]}
                    yield "data: " + json.dumps(chunk) + "\n\n"
                yield "data: [DONE]\n\n"

            return StreamingResponse(events(), media_type="text/event-stream")

        self.port = free_port()
        self.server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="error"))
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self) -> str:
        self.thread.start()
        deadline = time.time() + 30
        while not self.server.started:
            assert time.time() < deadline
            time.sleep(0.05)
        return f"http://127.0.0.1:{self.port}/v1"

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(10)


@pytest.mark.parametrize("corruption", ["inapplicable", "malformed"])
def test_openai_backend_falls_back_after_a_bad_streamed_action(corruption: str) -> None:
    from teriyaki.pddl.plan import format_plan
    from teriyaki.planners import PLANNERS
    from teriyaki.remote.openai_planner import OpenAIPlanner

    domain = resolve_domain("joint_bar_macro")
    task = Task.from_files(domain, PROBLEMS[30])
    plan = PLANNERS["bfs"](task).plan
    assert len(plan) >= 4
    bad = str(plan[3]) if corruption == "inapplicable" else "(rotate-everything now)"
    lines = format_plan(plan).splitlines()
    lines[2] = f"2.00100: {bad}"  # step 4's action at step 3: its preconditions do not hold yet
    assert corruption != "inapplicable" or not task.is_applicable(task.apply(task.apply(task.init, plan[0]),
                                                                             plan[1]), plan[3])
    with FakeCompletions(" " + "\n".join(lines) + "\n END") as url:
        stream = OpenAIPlanner(url, "fake", fallback="bfs").plan(task)
        actions = list(stream)
    s = stream.summary
    assert s.stop_reason == corruption and s.model_actions == 2 and s.fallback_actions > 0 and s.reached_goal
    assert actions[:2] == plan[:2]
    assert validate(task, parse_plan(format_plan(actions))).valid


def test_openai_backend_on_a_lazy_task_checks_each_action_before_any_grounding() -> None:
    """`plan --backend openai` checks streamed actions on a LazyTask (each instantiated when named): the first action
    is checked with nothing grounded; a stream that reaches the goal never grounds the task; only the fallback after
    a bad action does, and its actions continue the plan on the lazy task."""
    from teriyaki.pddl.lazy import LazyTask
    from teriyaki.pddl.plan import format_plan
    from teriyaki.planners import PLANNERS
    from teriyaki.remote.openai_planner import OpenAIPlanner

    domain = resolve_domain("joint_bar_macro")
    grounded = Task.from_files(domain, PROBLEMS[32])
    plan = PLANNERS["bfs"](grounded).plan
    lines = format_plan(plan).splitlines()
    good = LazyTask.from_files(domain, PROBLEMS[32])
    with FakeCompletions(" " + "\n".join(lines) + "\n END") as url:
        stream = OpenAIPlanner(url, "fake", fallback="bfs").plan(good)
        actions = list(stream)
    assert stream.summary.reached_goal and stream.summary.fallback_actions == 0 and good._grounded is None
    assert [str(a) for a in actions] == [str(a) for a in plan]
    lines[2] = "2.00100: (rotate-everything now)"
    lazy = LazyTask.from_files(domain, PROBLEMS[32])
    with FakeCompletions(" " + "\n".join(lines) + "\n END") as url:
        stream = OpenAIPlanner(url, "fake", fallback="bfs").plan(lazy)
        first = next(stream)
        assert lazy._grounded is None and str(first) == str(plan[0])
        actions = [first, *stream]
    s = stream.summary
    assert s.stop_reason == "malformed" and s.model_actions == 2 and s.fallback_actions > 0 and s.reached_goal
    assert lazy._grounded is not None and lazy.is_goal(stream.state)
    assert validate(grounded, parse_plan(format_plan(actions))).valid


def test_spem_on_a_lazy_task_with_a_remote_model_checks_and_replans_without_grounding() -> None:
    """SPEM's monitor checks each buffered action on the lazy task (the action instantiated when the stream named
    it): a hand that puts the object back to its start makes the next action inapplicable; SPEM cancels, replans
    from the observed state, and reaches the goal, with nothing grounded."""
    import random

    from teriyaki.execution.simulated import SimulatedWorld
    from teriyaki.execution.spem import run_episode
    from teriyaki.pddl.grounding import conjuncts
    from teriyaki.pddl.lazy import LazyTask
    from teriyaki.pddl.plan import format_plan
    from teriyaki.planners import PLANNERS
    from teriyaki.remote.openai_planner import OpenAIPlanner

    domain = resolve_domain("joint_bar_macro")
    grounded = Task.from_files(domain, PROBLEMS[33])
    plan = PLANNERS["bfs"](grounded).plan
    reset_after = next(k for k in range(1, len(plan)) if not grounded.is_applicable(grounded.init, plan[k]))
    lazy = LazyTask.from_files(domain, PROBLEMS[33])

    class PutBack(SimulatedWorld):
        def dispatch(self, action) -> None:
            super().dispatch(action)
            self.dispatched = getattr(self, "dispatched", 0) + 1
            if self.dispatched == reset_after:  # someone puts it back where it started
                self.state = self.task.init
                self.disturbances += 1

    goal = frozenset((a.pred, *a.args) for a in conjuncts(lazy.problem.goal))
    world = PutBack(lazy, goal, random.Random(0))
    events: list[dict] = []
    with FakeCompletions(" " + format_plan(plan).rstrip("\n") + "\n END") as url:
        ep = run_episode(lazy, world, OpenAIPlanner(url, "fake", fallback="bfs"), on_event=events.append)
    checks = [e for e in events if e["type"] == "check"]
    assert ep.success and ep.inapplicable_dispatched == 0 and ep.replans >= 1
    assert any(not e["applicable"] for e in checks) and lazy._grounded is None


def test_openai_backend_unreachable_server_still_plans_by_fallback() -> None:
    from teriyaki.remote.openai_planner import OpenAIPlanner

    task = Task.from_files(resolve_domain("joint_bar_macro"), PROBLEMS[31])
    stream = OpenAIPlanner(f"http://127.0.0.1:{free_port()}/v1", "none", fallback="bfs", timeout=5).plan(task)
    actions = list(stream)
    assert stream.summary.stop_reason == "server-error" and stream.summary.model_actions == 0
    assert stream.summary.reached_goal and validate(task, parse_plan("\n".join(map(str, actions)))).valid
