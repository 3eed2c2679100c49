"""The open-loop sequence model (the paper's setting): training samples, a round trip through training,
saving and loading, and both decoding modes."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from teriyaki.data.build import BuildConfig, build_dataset
from teriyaki.domains import resolve_domain
from teriyaki.model.pairs import load_pairs
from teriyaki.model.sequence.data import symbols_of
from teriyaki.model.sequence.open_loop import OpenLoopPlanner, encode_open_loop
from teriyaki.model.sequence.tokenizer import END, Tokenizer
from teriyaki.model.shipped import load_planner


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ol_data")
    build_dataset(BuildConfig(domain="joint_bar_macro", n=60, out=out, seed=12, n_validation=5, n_test=5, workers=1),
                  progress=False)
    return out


def test_one_sample_per_plan_prompt_is_the_problem(data: Path) -> None:
    pairs, tag = load_pairs(data, "train", limit=5)
    tok = Tokenizer.build(symbols_of(pairs))
    samples = encode_open_loop(pairs, tok, tag)
    assert len(samples) == len(pairs)
    for (prompt, target), pair in zip(samples, pairs):
        words = tok.decode(prompt + target).split()
        assert words[words.index(":plan") + 1:] == [w for a in pair.plan for w in ("(", a.name, *a.args, ")")] + [END]
        assert ":state" in tok.decode(prompt) and "(" not in tok.decode(prompt)  # the state only at the start


def test_round_trip_train_save_load_plan(data: Path, tmp_path: Path) -> None:
    out = tmp_path / "ol"
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "train", "--open-loop", "--data", str(data), "--out",
                        str(out), "--schedule", "50", "--epochs", "8", "--layers", "1", "--embd", "32", "--heads", "2",
                        "--eval-n", "5", "--batch-size", "16", "--lr", "3e-3", "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "config.json").read_text())["setting"] == "open-loop"
    planner = load_planner("joint_bar_macro", resolve_domain("joint_bar_macro"), out, fallback=None)
    assert isinstance(planner, OpenLoopPlanner)
    pairs, _ = load_pairs(data, "validation")
    for pair in pairs:
        stream = planner.plan(pair.task)
        state = pair.task.init
        for a in stream:  # masked: every action applicable, though the model never sees a state
            assert pair.task.is_applicable(state, a)
            state = pair.task.apply(state, a)
        assert stream.summary.valid
    free = load_planner("joint_bar_macro", resolve_domain("joint_bar_macro"), out, fallback=None, mask=False)
    for pair in pairs:
        stream = free.plan(pair.task)
        list(stream)
        s = stream.summary
        assert (s.valid and s.reached_goal) or s.stop_reason in ("malformed", "inapplicable", "end-token",
                                                                 "max-steps")
    (row,) = csv.DictReader((out / "metrics.csv").open())
    assert 0 <= float(row["masked_no_fallback_valid_pct"]) <= 100 and 0 <= float(row["free_valid_pct"]) <= 100


def test_extend_positions_keeps_what_the_model_knows() -> None:
    import numpy as np
    import torch

    from teriyaki.model.sequence.checkpoint import extend_positions
    from teriyaki.model.sequence.gpt import GPT, GPTConfig

    torch.manual_seed(0)
    small = GPT(GPTConfig(vocab_size=20, block_size=16, n_layer=1, n_head=2, n_embd=16)).eval()
    big = extend_positions(small, 40).eval()
    tokens = [int(t) for t in torch.randint(0, 20, (16,))]
    assert big.config.block_size == 40 and extend_positions(small, 8) is small
    assert np.allclose(small.step(tokens)[0], big.step(tokens)[0], atol=1e-6)
    big.step(tokens + tokens)  # 32 tokens: beyond the old block size


@pytest.mark.parametrize("name", ["joint_bar_macro", "joint_bar_no_macro"])
def test_shipped_open_loop_models(name: str) -> None:
    from conftest import PROBLEMS

    from teriyaki.model.shipped import shipped_open_loop
    from teriyaki.pddl import Task
    from teriyaki.pddl.plan import format_plan, parse_plan
    from teriyaki.pddl.validate import validate

    if shipped_open_loop(name) is None:
        pytest.skip(f"no shipped open-loop model for {name}")
    domain = resolve_domain(name)
    masked = load_planner(name, domain, open_loop=True, fallback=None)
    free = load_planner(name, domain, open_loop=True, fallback=None, mask=False)
    assert isinstance(masked, OpenLoopPlanner)
    files = sorted(PROBLEMS.glob("*.pddl"))[:20]
    free_ok = 0
    for f in files:
        task = Task.from_files(domain, f)
        plan = list(masked.plan(task))
        assert validate(task, parse_plan(format_plan(plan))).steps == len(plan)  # every step applicable
        stream = free.plan(task)
        plan = list(stream)
        free_ok += stream.summary.valid and validate(task, parse_plan(format_plan(plan))).valid
    assert free_ok >= 14  # measured on the 1000 test problems: see docs/open_loop.md
