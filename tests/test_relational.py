"""The relational model family: trained for seconds on 3-4 block problems, it must plan larger problems
with names it never saw, every action applicable; renaming objects renames the plan; checkpoints round
trip; bad checkpoints and wrong domains are one-line errors."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from teriyaki.data.build import BuildConfig, build_dataset
from teriyaki.domains import blocksworld, joint_bar, resolve_domain
from teriyaki.model.relational import RelationalPlanner, load_numpy_relational, load_relational, save_relational
from teriyaki.model.relational.checkpoint import save_dk
from teriyaki.model.relational.graph import TaskGraphs, Vocabulary
from teriyaki.model.relational.network import RelationalConfig, RelationalNet
from teriyaki.model.relational.train import RelationalTrainConfig, train_relational
from teriyaki.pddl import Task, TeriyakiError, load_problem_text


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "teriyaki.cli", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("relational")
    data = root / "data"
    build_dataset(BuildConfig(domain="blocksworld", n=80, out=data, seed=3, planner="bfs", workers=1, n_validation=5,
                              n_test=5, params={"min_blocks": 3, "max_blocks": 4}), progress=False)
    cfg = RelationalTrainConfig(data=[data], out=root / "model", schedule=[70], epochs=6, eval_n=5, threads=1,
                                hidden=32, iterations=4)
    train_relational(cfg, progress=False)
    return root / "model"


def _task(text: str) -> Task:
    d = resolve_domain("blocksworld")
    return Task(d, load_problem_text(text, d))


def test_plans_larger_problems_with_unseen_names_every_action_applicable(tiny_model: Path) -> None:
    planner = RelationalPlanner.load(tiny_model, fallback="gbfs")
    for text in blocksworld.generate(4, 21, min_blocks=9, max_blocks=9):
        task = _task(_rename(text, {f"b{i}": f"block_{i}" for i in range(1, 10)}))  # names never seen
        assert len(task.objects) == 9
        state = task.init
        stream = planner.plan(task)
        for a in stream:
            assert task.is_applicable(state, a)
            state = task.apply(state, a)
        assert stream.summary.reached_goal and task.is_goal(state)


def _rename(text: str, mapping: dict[str, str]) -> str:
    return " ".join(mapping.get(tok, tok) for tok in text.replace("(", " ( ").replace(")", " ) ").split())


@pytest.mark.parametrize("shuffle", [False, True])
def test_renaming_objects_renames_the_plan(tiny_model: Path, shuffle: bool) -> None:
    planner = RelationalPlanner.load(tiny_model, fallback=None, search=False)
    text = blocksworld.generate(1, 5, min_blocks=6, max_blocks=6)[0]
    names = [f"b{i}" for i in range(1, 7)]
    new = [f"x{i}" for i in range(1, 7)]
    if shuffle:  # another order of the objects in the file and of the ground actions
        random.Random(1).shuffle(new)
    mapping = dict(zip(names, new))
    plan = [(a.name, a.args) for a in planner.plan(_task(text))]
    renamed = [(a.name, a.args) for a in planner.plan(_task(_rename(text, mapping)))]
    assert renamed == [(n, tuple(mapping[x] for x in args)) for n, args in plan]


def test_checkpoint_round_trip(tiny_model: Path, tmp_path: Path) -> None:
    net, meta = load_relational(tiny_model)
    save_relational(tmp_path / "copy", net, {"tag": meta["tag"]})
    again, _ = load_relational(tmp_path / "copy")
    task = _task(blocksworld.generate(1, 8, min_blocks=5, max_blocks=5)[0])
    graphs = TaskGraphs(net.vocab, task)
    options = task.applicable_actions(task.init)
    a = RelationalPlanner(net).action_scores(graphs, task.init, options)
    b = RelationalPlanner(again).action_scores(graphs, task.init, options)
    assert torch.equal(a, b)
    assert json.loads((tmp_path / "copy" / "config.json").read_text())["arch"] == "relational"


def test_a_saved_model_scores_as_the_trained_one(tmp_path: Path) -> None:
    """A model read back scores as the network it was saved from, in both file forms and with both forward passes.
    blocksworld declares its predicates out of alphabetical order (clear, on-table, ...): the configs' JSON sorts
    keys, and before `predicate_order` every atom read back got another predicate's code. A file without the field
    is read in alphabetical order, the order its model was trained in if it predates our own reader."""
    torch.manual_seed(0)
    domain = resolve_domain("blocksworld")
    assert list(domain.predicates) != sorted(domain.predicates)
    task = _task(blocksworld.generate(1, 8, min_blocks=5, max_blocks=5)[0])
    options = task.applicable_actions(task.init)
    for order in ("declared", "alphabetical"):
        vocab = Vocabulary.of_domain(domain)
        if order == "alphabetical":
            vocab = Vocabulary(vocab.domain_name, vocab.types, dict(sorted(vocab.predicates.items())), vocab.schemas,
                               vocab.closures)
        net = RelationalNet(vocab, RelationalConfig(hidden=16, iterations=2))
        want = RelationalPlanner(net).action_scores(TaskGraphs(net.vocab, task), task.init, options).numpy()
        root = tmp_path / order
        save_relational(root / "folder", net)
        save_dk(root / "model.dk", net)
        paths = [root / "folder", root / "model.dk"]
        if order == "alphabetical":  # as written before `predicate_order`
            old = json.loads((root / "folder" / "config.json").read_text())
            del old["vocab"]["predicate_order"]
            (root / "old").mkdir()
            (root / "old" / "config.json").write_text(json.dumps(old, sort_keys=True))
            (root / "old" / "model.safetensors").write_bytes((root / "folder" / "model.safetensors").read_bytes())
            paths.append(root / "old")
        for path in paths:
            for loader in (load_relational, load_numpy_relational):
                planner = RelationalPlanner(loader(path)[0])
                got = np.asarray(planner.action_scores(planner.graphs(task), task.init, options), dtype=np.float32)
                assert np.allclose(got, want, atol=1e-5), (order, path.name, loader.__name__)


def test_the_shipped_model_still_reads_as_it_was_trained() -> None:
    """The shipped blocksworld model (trained before our own reader, with predicates in alphabetical order, and saved
    without `predicate_order`) plans 12-block problems with the policy alone; read in the domain's declaration
    order it does not (1 of 10 20-block problems, against 10 of 10)."""
    from teriyaki.model import shipped

    planner = RelationalPlanner.load(Path(shipped.__file__).parent / "relational" / "blocksworld", fallback=None,
                                     search=False)
    for text in blocksworld.generate(3, 11, min_blocks=12, max_blocks=12):
        stream = planner.plan(_task(text))
        list(stream)
        assert stream.summary.greedy


def test_bad_checkpoint_and_wrong_domain_are_one_line_errors(tiny_model: Path, tmp_path: Path) -> None:
    problem = tmp_path / "p.pddl"
    problem.write_text(blocksworld.generate(1, 2, min_blocks=5, max_blocks=5)[0])
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "config.json").write_text((tiny_model / "config.json").read_text())
    (broken / "model.safetensors").write_bytes(b"not safetensors")
    r = cli("plan", "blocksworld", str(problem), "--model", str(broken))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a loadable relational model" in r.stderr
    jb = tmp_path / "jb.pddl"
    jb.write_text(joint_bar.generate_texts(1, 0)[0])
    r = cli("plan", "joint_bar_macro", str(jb), "--model", str(tiny_model))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "trained on domain 'blocksworld'" in r.stderr
    with pytest.raises(TeriyakiError):
        RelationalPlanner.load(tiny_model, mask=False)


def test_cli_train_and_plan_relational(tmp_path: Path, tiny_model: Path) -> None:
    data = tmp_path / "data"
    build_dataset(BuildConfig(domain="blocksworld", n=30, out=data, seed=4, planner="bfs", workers=1, n_validation=3,
                              n_test=2, params={"min_blocks": 3, "max_blocks": 4}), progress=False)
    r = cli("train", "--arch", "relational", "--data", str(data), "--out", str(tmp_path / "m"), "--schedule", "25",
            "--epochs", "1", "--eval-n", "2", "--hidden", "16", "--iterations", "2", "--threads", "1", "--quiet",
            "--optimal-labels")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "m" / "metrics.csv").read_text().startswith("train_pairs,")
    labels = json.loads((tmp_path / "m" / "config.json").read_text())["labels"]
    assert labels["kind"] == "optimal" and labels["relabelled"] == 25 and labels["optimal_actions_per_step"] >= 1
    problem = tmp_path / "big.pddl"
    problem.write_text(blocksworld.generate(1, 9, min_blocks=12, max_blocks=12)[0])
    r = cli("plan", "blocksworld", str(problem), "--model", str(tiny_model), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["reached_goal"] and summary["valid"]
    assert len(r.stdout.strip().splitlines()) == summary["steps"] + 1
