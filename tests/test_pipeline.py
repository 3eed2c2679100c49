"""`teriyaki pipeline`: a domain file and one example task -> a trained, evaluated model folder that `plan` streams
from and the server loads; every step resumable."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_walk_generator import HAULING, HAULING_EXAMPLE

from teriyaki.pddl import Task, load_domain_text, load_problem_text
from teriyaki.pddl.plan import parse_plan
from teriyaki.pddl.validate import validate

# --scale 1,2: tasks up to twice the example's parcels (the defaults reach 12 of them: a 4-epoch model's SPEM runs
# then end at the action limit in a third of the disturbed episodes)
SMALL = ["--tasks", "24", "--held-out", "4", "--time-budget", "60", "--teacher-time", "5", "--epochs", "4",
         "--iterations", "2", "--hidden", "16", "--eval-time", "5", "--scale", "1,2", "--quiet"]


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "teriyaki.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def pipeline_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict, float]:
    tmp = tmp_path_factory.mktemp("byo")
    domain, example = tmp / "hauling.pddl", tmp / "h1.pddl"
    domain.write_text(HAULING)
    example.write_text(HAULING_EXAMPLE)
    t0 = time.perf_counter()
    r = cli("pipeline", str(domain), str(example), "--out", str(tmp / "out"), *SMALL)
    assert r.returncode == 0, r.stderr[-3000:]
    return tmp, example, json.loads(r.stdout.strip().splitlines()[-1]), time.perf_counter() - t0


def test_pipeline_writes_a_model_folder_with_its_figures_and_commands(pipeline_run) -> None:
    tmp, example, summary, _ = pipeline_run
    out = tmp / "out"
    assert summary["generated"] == 28 and summary["train_tasks"] == 24
    assert summary["learn"]["solved_tasks"] == 24  # solvable by construction, and the teacher's plans valid
    assert summary["held-out"]["tasks"] == 4 and summary["example"]["tasks"] == 1
    assert summary["held-out"]["solved"] == 4 and summary["example"]["solved"] == 1  # plan-task's search backs it
    rows = [json.loads(line) for line in (out / "eval.jsonl").read_text().splitlines()]
    assert len(rows) == 5 and all(r["cost"] is not None for r in rows if r["solved"])
    manifest = json.loads((out / "tasks" / "manifest.json").read_text())
    assert not set(manifest["train"]) & set(manifest["test"])
    recorded = json.loads((out / "pipeline.json").read_text())
    assert recorded["command"][:2] == ["teriyaki", "pipeline"] and recorded["config"]["tasks"] == 24
    assert (out / "model" / "config.json").exists() and (out / "learn.dk").exists()
    assert set(summary["commands"]) == {"plan", "plan_task", "serve", "simulate"}


def test_plan_streams_from_the_model_folder_and_the_plan_is_valid(pipeline_run) -> None:
    tmp, example, _, _ = pipeline_run
    r = cli("plan", str(tmp / "out" / "domain.pddl"), str(example), "--model", str(tmp / "out" / "model"), "--json")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary["reached_goal"] and summary["valid"]
    d = load_domain_text(HAULING)
    task = Task(d, load_problem_text(HAULING_EXAMPLE, d))
    assert validate(task, parse_plan("\n".join(lines[:-1]))).valid


def test_the_server_loads_the_model_folder(pipeline_run) -> None:
    pytest.importorskip("fastapi")
    from teriyaki.serve.registry import Registry

    tmp, _, _, _ = pipeline_run
    registry = Registry(models={"hauling": tmp / "out" / "model"})
    key, domain = registry.domain(HAULING)
    planner = registry.planner(key, domain, "hauling")
    stream = planner.plan(Task(domain, load_problem_text(HAULING_EXAMPLE, domain)))
    list(stream)
    assert stream.summary.reached_goal


def test_spem_on_the_model_folder_never_executes_an_inapplicable_action(pipeline_run) -> None:
    tmp, _, _, _ = pipeline_run
    out = tmp / "out"
    r = cli("simulate", "--domain", str(out / "domain.pddl"), "--problems", str(out / "tasks" / "test"), "--model",
            str(out / "model"), "--episodes", "40", "--disturbance-rate", "0.3", "--goal-change-rate", "0.05",
            "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout.strip().splitlines()[-1])
    # tasks up to 2x the example, a 4-epoch model, 30 % disturbances: most episodes end at the goal, none unsafely
    assert s["episodes"] == 40 and s["inapplicable_dispatched"] == 0 and s["success_pct"] >= 85.0
    assert s["disturbances"] > 0 and s["replans_mean"] > 0  # the world was disturbed and SPEM replanned


def test_a_second_run_resumes_instead_of_redoing(pipeline_run) -> None:
    tmp, example, summary, first_seconds = pipeline_run
    t0 = time.perf_counter()
    r = cli("pipeline", str(tmp / "hauling.pddl"), str(example), "--out", str(tmp / "out"), *SMALL)
    assert r.returncode == 0, r.stderr[-2000:]
    again = json.loads(r.stdout.strip().splitlines()[-1])
    assert again["learn"] == summary["learn"] and again["held-out"] == summary["held-out"]
    assert time.perf_counter() - t0 < first_seconds  # nothing trained or planned again


def test_bad_input_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    domain = tmp_path / "d.pddl"
    domain.write_text(HAULING)
    bad = tmp_path / "bad.pddl"
    bad.write_text(HAULING_EXAMPLE.replace("(at t d1)", "(at t nowhere)"))
    r = cli("pipeline", str(domain), str(bad), "--out", str(tmp_path / "out"), *SMALL, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "bad.pddl" in r.stderr
    assert not (tmp_path / "out").exists()


def test_the_default_scales_reach_three_times_the_examples_size(tmp_path: Path) -> None:
    """Issue 43: generated tasks must reach beyond the example's size (1, 2 and 3 times the kinds its goal is about);
    given scales stand, and a generator command makes its own sizes."""
    from teriyaki.byo.pipeline import PipelineConfig

    domain, example = tmp_path / "hauling.pddl", tmp_path / "one.pddl"
    domain.write_text(HAULING)
    example.write_text(HAULING_EXAMPLE)
    assert PipelineConfig(domain, [example], tmp_path / "out").resolved_scales() == [1.0, 2.0, 3.0]
    assert PipelineConfig(domain, [example], tmp_path / "out", scales=[1.0]).resolved_scales() == [1.0]
    assert PipelineConfig(domain, [example], tmp_path / "out", generator_cmd="x").resolved_scales() == [1.0]
    assert PipelineConfig(domain, [example], tmp_path / "out").generation_key()["scales"] == [1.0, 2.0, 3.0]
