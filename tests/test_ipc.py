"""The IPC learning track's entry points: `learn` then `plan-task` end to end on a real IPC domain,
SIGTERM during `learn`, a plan the validator rejects is never written, malformed input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from teriyaki.ipc import plan_task as plan_task_module
from teriyaki.ipc.plan_task import plan_task
from teriyaki.model.relational import load_relational
from teriyaki.pddl import Task, load_domain, load_problem
from teriyaki.pddl.plan import Step, read_plan
from teriyaki.pddl.validate import ValidationResult, validate

IPC = Path(os.environ.get("TERIYAKI_IPC2023", Path(__file__).resolve().parents[2] / "shared" / "ipc2023-learning"))
FERRY = IPC / "ferry"


def cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "teriyaki.cli", *args], capture_output=True, text=True, timeout=600,
                          **kw)


@pytest.fixture(scope="module")
def ferry_dk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not FERRY.is_dir():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    dk = tmp_path_factory.mktemp("ipc") / "ferry.dk"
    tasks = [str(FERRY / "training" / "easy" / f"p0{i}.pddl") for i in (1, 2)]
    r = cli("learn", str(dk), str(FERRY / "domain.pddl"), *tasks, "--teacher-time", "10", "--epochs", "20",
            "--workers", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["solved_tasks"] == 2 and summary["epochs"] == 20 and not summary["stopped"]
    return dk


def test_learn_then_plan_task_writes_a_valid_plan(ferry_dk: Path, tmp_path: Path) -> None:
    task_file = FERRY / "testing" / "easy" / "p01.pddl"
    r = cli("plan-task", str(ferry_dk), str(FERRY / "domain.pddl"), str(task_file), str(tmp_path / "plan"),
            "--time-limit", "60")
    assert r.returncode == 0, r.stderr
    plan = tmp_path / "plan.1"
    assert plan.exists() and plan.read_text().startswith("0.00100: (")
    domain = load_domain(FERRY / "domain.pddl")
    assert validate(Task(domain, load_problem(task_file, domain)), read_plan(plan)).valid
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["solved"] and summary["first_steps"] == len(read_plan(plan)) and summary["removed"] >= 0
    best = Path(summary["plan_file"])  # PLAN.2 when the improvement phase found a shorter plan
    assert summary["steps"] == len(read_plan(best)) <= len(read_plan(plan))


def test_a_plan_the_validator_rejects_is_never_written(ferry_dk: Path, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(plan_task_module, "validate", lambda task, plan: ValidationResult(False, len(plan)))
    r = plan_task(ferry_dk, FERRY / "domain.pddl", FERRY / "testing" / "easy" / "p01.pddl", tmp_path / "plan",
                  time_limit=60)
    assert not r.solved and not (tmp_path / "plan.1").exists()


def test_sigterm_during_learn_leaves_a_readable_dk(tmp_path: Path) -> None:
    if not FERRY.is_dir():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    dk = tmp_path / "ferry.dk"
    tasks = [str(FERRY / "training" / "easy" / f"p0{i}.pddl") for i in range(1, 7)]
    proc = subprocess.Popen([sys.executable, "-m", "teriyaki.cli", "learn", str(dk), str(FERRY / "domain.pddl"),
                             *tasks, "--epochs", "100000", "--workers", "1", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while not dk.exists() and time.time() < deadline:  # the first epoch has been written
        time.sleep(0.2)
    assert dk.exists()
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["stopped"] and summary["epochs"] >= 1
    net, meta = load_relational(dk)
    assert meta["epochs"] == summary["epochs"] and not list(tmp_path.glob(".*.tmp"))


def test_malformed_task_and_bad_dk_are_one_line_errors(ferry_dk: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.pddl"
    bad.write_text("(define (problem p) (:domain ferry) (:objects c1 - car) (:init (at-ferry l9)) (:goal (and)")
    r = cli("plan-task", str(ferry_dk), str(FERRY / "domain.pddl"), str(bad), str(tmp_path / "plan"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("teriyaki: error:")
    r = cli("learn", str(tmp_path / "x.dk"), str(FERRY / "domain.pddl"), str(bad))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and not (tmp_path / "x.dk").exists()
    junk = tmp_path / "junk.dk"
    junk.write_bytes(b"\x00" * 64)
    r = cli("plan-task", str(junk), str(FERRY / "domain.pddl"), str(FERRY / "testing" / "easy" / "p01.pddl"),
            str(tmp_path / "plan"))
    assert r.returncode == 2 and "not a teriyaki domain knowledge file" in r.stderr
    other = IPC / "blocksworld" / "domain.pddl"
    r = cli("plan-task", str(ferry_dk), str(other), str(IPC / "blocksworld" / "testing" / "easy" / "p01.pddl"),
            str(tmp_path / "plan"))
    assert r.returncode == 2 and "trained on domain 'ferry'" in r.stderr


def test_search_again_from_the_initial_state_finds_a_valid_plan(ferry_dk: Path) -> None:
    from teriyaki.ipc.plan_task import _from_start
    from teriyaki.model.relational import RelationalPlanner

    domain = load_domain(FERRY / "domain.pddl")
    task = Task(domain, load_problem(FERRY / "testing" / "easy" / "p01.pddl", domain))
    net, _ = load_relational(ferry_dk)
    for fallback in (None, "gbfs", "ff"):
        plan, error = _from_start(RelationalPlanner(net), task, time.perf_counter() + 60, fallback)
        assert error is None and validate(task, [Step(a.name, a.args) for a in plan]).valid


def test_each_later_plan_file_is_valid_and_shorter_and_the_first_comes_as_found(
        ferry_dk: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """PLAN.1 is the plan as found (before redundant actions go); each later PLAN.N is valid and shorter than the
    one before; the result names the last; with no improvement phase, PLAN.2 only where actions were redundant. A
    plan with a redundant detour gets PLAN.2 without it."""
    task_file = FERRY / "testing" / "easy" / "p11.pddl"
    domain = load_domain(FERRY / "domain.pddl")
    task = Task(domain, load_problem(task_file, domain))
    r = plan_task(ferry_dk, FERRY / "domain.pddl", task_file, tmp_path / "plan", time_limit=60, improve_time=0.5)
    files = sorted(tmp_path.glob("plan.*"), key=lambda f: int(f.suffix[1:]))
    plans = [read_plan(f) for f in files]
    assert r.solved and files[0].name == "plan.1" and r.first_steps == len(plans[0]) and r.plan_file == files[-1]
    assert all(validate(task, p).valid for p in plans) and r.steps == len(plans[-1])
    assert all(len(b) < len(a) for a, b in zip(plans, plans[1:]))
    r0 = plan_task(ferry_dk, FERRY / "domain.pddl", task_file, tmp_path / "none", time_limit=60, improve_time=0)
    assert r0.solved and (tmp_path / "none.2").exists() == (r0.removed > 0) and not (tmp_path / "none.3").exists()

    # a detour (sail away and back) before the policy's plan: PLAN.1 keeps it, PLAN.2 drops it
    found = plan_task_module.RelationalPlanner.plan
    away = next(a for a in task.applicable_actions(task.init) if a.name == "sail")
    back = task.action_index[("sail", (away.args[1], away.args[0]))]

    def with_detour(self, t):  # noqa: ANN001, ANN202
        stream = found(self, t)

        class Detour(list):  # sailing away and back leaves the policy's state as it was
            summary = stream.summary
            cancel = stream.cancel
            state = property(lambda self: stream.state)
            plan = property(lambda self: list(self))
        return Detour([t.action_index[(away.name, away.args)], t.action_index[(back.name, back.args)], *stream])

    monkeypatch.setattr(plan_task_module.RelationalPlanner, "plan", with_detour)
    r2 = plan_task(ferry_dk, FERRY / "domain.pddl", task_file, tmp_path / "detour", time_limit=60, improve_time=0,
                   race=False)  # the detoured policy's plan, not ff's raced beside it
    first, second = read_plan(tmp_path / "detour.1"), read_plan(tmp_path / "detour.2")
    assert r2.removed >= 2 and len(first) == r2.first_steps and len(second) <= len(first) - 2
    assert validate(task, first).valid and validate(task, second).valid and r2.plan_file == tmp_path / "detour.2"


def test_an_invalid_improved_plan_is_dropped(monkeypatch: pytest.MonkeyPatch) -> None:
    if not FERRY.is_dir():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    from teriyaki.planners import SearchResult

    domain = load_domain(FERRY / "domain.pddl")
    task = Task(domain, load_problem(FERRY / "testing" / "easy" / "p01.pddl", domain))
    one = task.applicable_actions(task.init)[:1]  # a one-action "plan" that does not reach the goal
    monkeypatch.setitem(plan_task_module.PLANNERS, "ff", lambda task, time_limit=None: SearchResult(one))
    assert plan_task_module._improve(task, "ff", time.perf_counter() + 5) is None


def test_grounding_runs_without_collections_and_leaves_the_collector_on(ferry_dk: Path, tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """plan_task grounds with the cyclic collector off and freezes the task's objects; the collector is on after."""
    import gc

    seen = []
    original = plan_task_module.Task

    def spy(*args, **kw):
        seen.append(gc.isenabled())
        return original(*args, **kw)

    gc.unfreeze()
    monkeypatch.setattr(plan_task_module, "Task", spy)
    r = plan_task(ferry_dk, FERRY / "domain.pddl", FERRY / "testing" / "easy" / "p01.pddl", tmp_path / "plan",
                  time_limit=60, improve_time=0)
    assert r.solved and seen == [False] and gc.isenabled() and gc.get_freeze_count() > 0
    gc.unfreeze()


@pytest.mark.parametrize("first", [False, True])
def test_the_fallback_and_the_restart_take_opposite_landmark_settings(ferry_dk: Path, tmp_path: Path, first: bool,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """plan-task's ff runs are a portfolio: from the policy's last state with `fallback_landmarks`; from the
    initial state first with the landmark count's preferred operators for a share of the time, then with the other
    landmark setting (after the first restart's timeout too)."""
    from teriyaki.model.relational import RelationalPlanner
    from teriyaki.planners.base import PlannerTimeout, SearchResult

    seen = []

    def ff(task: Task, state: int | None = None, time_limit: float | None = None, **options: object) -> SearchResult:
        seen.append((state, options.get("landmarks"), options.get("lm_preferred", False)))
        if options.get("lm_preferred"):
            raise PlannerTimeout("time limit reached")
        return SearchResult(None)

    monkeypatch.setitem(plan_task_module.PLANNERS, "ff", ff)
    monkeypatch.setattr(RelationalPlanner, "choose", lambda self, graphs, state, visited: None)  # the policy stalls
    monkeypatch.setattr(RelationalPlanner, "value_search", lambda self, *a, **kw: None)
    r = plan_task(ferry_dk, FERRY / "domain.pddl", FERRY / "testing" / "easy" / "p01.pddl", tmp_path / "plan",
                  time_limit=30, fallback_landmarks=first, race=False)
    assert not r.solved
    assert [(landmarks, lm_preferred) for _, landmarks, lm_preferred in seen] == \
        [(first, False), (True, True), (not first, False)]
    assert seen[1][0] is None and seen[2][0] is None  # the restart: from the initial state
    # Raced (the default): ff runs from the start in the forked rival (its calls are not seen here); a policy that made
    # no progress gets no search from its last state beside it, and the restarts come only once the rival has none
    seen.clear()
    r = plan_task(ferry_dk, FERRY / "domain.pddl", FERRY / "testing" / "easy" / "p01.pddl", tmp_path / "raced",
                  time_limit=30, fallback_landmarks=first)
    assert not r.solved and [(landmarks, lm) for _, landmarks, lm in seen] == [(True, True), (not first, False)]


def test_beside_the_rival_the_other_halves_of_the_portfolio_run_where_the_policy_got_nearer(
        ferry_dk: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Raced, a policy that got nearer the goal is followed here by ff from its last state (with
    `fallback_landmarks`), then by ff from the initial state with the landmark count's preferred operators: the halves
    of the portfolio the rival (ff's default, from the start) is not (depot p12 / p14 need the second); the restarts
    come only once the rival has no plan."""
    from teriyaki.model.relational import RelationalPlanner
    from teriyaki.planners.base import SearchResult

    seen = []

    def ff(task: Task, state: int | None = None, time_limit: float | None = None, **options: object) -> SearchResult:
        if state is None and not options:  # the rival, in its forked child: slow, and no plan
            time.sleep(2.0)
        seen.append((state, options.get("landmarks"), options.get("lm_preferred", False)))
        return SearchResult(None)

    steps = []

    def one_step(self, graphs, state, visited):  # noqa: ANN001, ANN202
        steps.append(state)
        return next(a for a in graphs.task.applicable_actions(state) if a.name == "sail") if len(steps) == 1 else None

    monkeypatch.setitem(plan_task_module.PLANNERS, "ff", ff)
    monkeypatch.setattr(RelationalPlanner, "choose", one_step)
    monkeypatch.setattr(RelationalPlanner, "value_search", lambda self, *a, **kw: None)
    monkeypatch.setattr(plan_task_module, "_unachieved", lambda task, state: int(state == task.init))  # nearer
    r = plan_task(ferry_dk, FERRY / "domain.pddl", FERRY / "testing" / "easy" / "p01.pddl", tmp_path / "plan",
                  time_limit=30, fallback_landmarks=False)
    assert not r.solved
    init = steps[0]
    assert [(s == init, lm, pref) for s, lm, pref in seen] == \
        [(False, False, False), (True, True, True), (False, True, True), (False, True, False)]
    assert seen[2][0] is None and seen[3][0] is None  # the restarts, after the rival's answer: from the start


def test_where_the_rival_planned_first_the_policy_alone_is_the_improvement(
        ferry_dk: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The raced ff's plan is written first where it comes first; then, in the improvement window, the policy alone
    plans from the start, and its plan is the next PLAN.N where it costs less (as ff's is where the policy won)."""
    from teriyaki.model.relational import RelationalPlanner
    from teriyaki.planners import PLANNERS
    from teriyaki.planners.base import SearchResult

    task_file = FERRY / "testing" / "easy" / "p01.pddl"
    domain = load_domain(FERRY / "domain.pddl")
    task = Task(domain, load_problem(task_file, domain))
    best = PLANNERS["bfs"](task, time_limit=60).plan
    there = next(a for a in task.applicable_actions(task.init) if a.name == "sail")
    back = task.find_action("sail", (there.args[1], there.args[0]))
    detour = [there, back, *best]  # valid, two steps longer
    plan_of = {}
    state = task.init
    for a in best:
        plan_of[state] = a.name, tuple(a.args)
        state = task.apply(state, a)
    runs = []

    def ff(task: Task, state: int | None = None, time_limit: float | None = None, **options: object) -> SearchResult:
        return SearchResult([task.find_action(a.name, tuple(a.args)) for a in detour])  # the rival's, at once

    def scripted(self, graphs, state, visited):  # noqa: ANN001, ANN202
        if len(runs) == 1:
            time.sleep(0.3)  # the first run is slow: the rival wins
        name, args = plan_of[state]
        return graphs.task.find_action(name, args)

    found = RelationalPlanner.plan
    monkeypatch.setattr(RelationalPlanner, "plan", lambda self, t: (runs.append(1), found(self, t))[1])
    monkeypatch.setitem(plan_task_module.PLANNERS, "ff", ff)
    monkeypatch.setattr(RelationalPlanner, "choose", scripted)
    r = plan_task(ferry_dk, FERRY / "domain.pddl", task_file, tmp_path / "plan", time_limit=60, improve_time=0.5)
    assert r.solved and r.winner == "race" and len(runs) == 2
    assert len(read_plan(tmp_path / "plan.1")) == len(detour)  # the rival's, as it came
    assert r.plan_file == tmp_path / "plan.2" and r.steps == len(best)  # the policy's, cheaper
    assert validate(task, read_plan(r.plan_file)).valid


@pytest.mark.parametrize(("optimal", "kept"), [(9, 9), (7, 10), (10, 10)])
def test_satisficing_labels_go_where_most_are_optimal(optimal: int, kept: int) -> None:
    """With 80 % or more of the solved tasks labelled optimally (bfs), the ff- and lama-first-taught ones are left
    out; below that share every solved task is kept."""
    from teriyaki.ipc.config import LearnConfig
    from teriyaki.ipc.learn import _optimal_only

    sources = ["bfs"] * optimal + ["ff"] * (10 - optimal)
    pairs, labels = [f"pair{i}" for i in range(10)], [f"labels{i}" for i in range(10)]
    got_pairs, got_labels = _optimal_only(LearnConfig(Path("x.dk"), Path("d.pddl"), []), pairs, labels, sources)
    assert len(got_pairs) == len(got_labels) == kept
    assert all(sources[int(p[4:])] == "bfs" for p in got_pairs) or kept == 10
    assert [int(p[4:]) for p in got_pairs] == [int(x[6:]) for x in got_labels]


def test_a_useless_policy_is_stopped_the_moment_the_raced_ff_has_a_plan(
        ferry_dk: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 43: learning must never make the planner slower than the search it stands on. A policy that only sails
    back and forth (slowly) is cancelled as soon as ff, raced beside it from the initial state, has its plan; that plan
    is written and nothing else runs in between (the order of events, not a time, is asserted)."""
    from teriyaki.planners import race as race_module

    events: list[str] = []
    start = race_module.BackgroundSearch.__init__

    def logged_start(self, *a, **kw):  # noqa: ANN001, ANN202
        start(self, *a, **kw)
        self.on_answer(lambda: events.append("ff answered"))  # the first callback: it runs before plan-task's

    def useless(self, graphs, state, visited):  # noqa: ANN001, ANN202
        time.sleep(0.05)
        return next(a for a in graphs.task.applicable_actions(state) if a.name == "sail")

    found = plan_task_module.RelationalPlanner.plan

    def logged_plan(self, task):  # noqa: ANN001, ANN202
        stream = found(self, task)
        cancel = stream.cancel

        def logged_cancel() -> None:
            events.append("policy cancelled")
            cancel()
        stream.cancel = logged_cancel
        return stream

    from_start = plan_task_module._from_start
    monkeypatch.setattr(plan_task_module, "_from_start", lambda *a: (events.append("restart"), from_start(*a))[1])
    monkeypatch.setattr(race_module.BackgroundSearch, "__init__", logged_start)
    monkeypatch.setattr(plan_task_module.RelationalPlanner, "choose", useless)
    monkeypatch.setattr(plan_task_module.RelationalPlanner, "plan", logged_plan)
    task_file = FERRY / "testing" / "easy" / "p01.pddl"
    r = plan_task(ferry_dk, FERRY / "domain.pddl", task_file, tmp_path / "plan", time_limit=120, improve_time=0)
    events.append("plan written")
    assert r.solved and r.winner == "race" and not r.greedy
    assert events == ["ff answered", "policy cancelled", "plan written"]
    assert "restart" not in events  # no search of our own after ff's plan came
    domain = load_domain(FERRY / "domain.pddl")
    assert validate(Task(domain, load_problem(task_file, domain)), read_plan(r.plan_file)).valid


def test_the_raced_search_plans_as_the_same_search_here_and_stops_on_demand() -> None:
    if not FERRY.is_dir():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    from teriyaki.planners import PLANNERS
    from teriyaki.planners.race import BackgroundSearch

    domain = load_domain(FERRY / "domain.pddl")
    task = Task(domain, load_problem(FERRY / "testing" / "easy" / "p02.pddl", domain))
    with BackgroundSearch(task, "ff", time_limit=60) as rival:
        assert rival.wait(60) and rival.error is None
        assert rival.plan() == PLANNERS["ff"](task, time_limit=60).plan  # the same call, the same plan
    big = Task(domain, load_problem(FERRY / "testing" / "medium" / "p01.pddl", domain))
    rival = BackgroundSearch(big, "bfs", time_limit=600)
    assert not rival.wait(0.2)
    rival.stop()
    assert rival.wait(10) and rival.plan() is None and "without an answer" in rival.error


def test_plan_keeps_its_time_limit_where_neither_the_policy_nor_ff_can_plan(ferry_dk: Path, tmp_path: Path) -> None:
    """`plan --model DK --time-limit S` on a task no plan exists for (two cars on a one-car ferry: the relaxation
    cannot tell, so ff searches the reachable states and the policy wanders): the command ends by itself or by its
    watchdog, with exit 1, no plan printed and one line saying why."""
    text = (FERRY / "testing" / "medium" / "p01.pddl").read_text()
    start = text.index("(:goal")
    impossible = tmp_path / "impossible.pddl"
    impossible.write_text(text[:start] + "(:goal (and (on car1) (on car2) (at car3 loc15)))\n)\n")
    r = cli("plan", str(FERRY / "domain.pddl"), str(impossible), "--model", str(ferry_dk), "--time-limit", "4")
    assert r.returncode == 1 and not r.stdout.strip()
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and ("time limit of 4 s" in lines[0] or "does not reach the goal" in lines[0])
