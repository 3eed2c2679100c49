"""The numpy forward pass equals the torch model's, and plans with it are the same plans."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch
from conftest import PROBLEMS

from teriyaki.domains import resolve_domain
from teriyaki.model.sequence.gpt import GPT, GPTConfig
from teriyaki.model.sequence.gpt_numpy import NumpyGPT, load_numpy_checkpoint
from teriyaki.model.sequence.planner import NeuralPlanner
from teriyaki.model.shipped import shipped_model
from teriyaki.pddl import Task, TeriyakiError


def test_logits_match_with_and_without_cache() -> None:
    torch.manual_seed(0)
    model = GPT(GPTConfig(vocab_size=50, block_size=40, n_layer=2, n_head=4, n_embd=32)).eval()
    weights = {k: v.detach().numpy() for k, v in model.state_dict().items() if k != "head.weight"}
    numpy_model = NumpyGPT(model.config.to_dict(), weights)
    tokens = [int(t) for t in torch.randint(0, 50, (30,))]
    a, ca = numpy_model.step(tokens[:17])
    b, cb = model.step(tokens[:17])
    assert np.allclose(a, b, atol=1e-5)
    for t in tokens[17:]:  # one token at a time, through the caches
        a, ca = numpy_model.step([t], ca)
        b, cb = model.step([t], cb)
        assert np.allclose(a, b, atol=1e-5)
    a, _ = numpy_model.step(tokens[20:25], numpy_model.step(tokens[:20])[1])  # several new tokens at once
    b, _ = model.step(tokens[20:25], model.step(tokens[:20])[1])
    assert np.allclose(a, b, atol=1e-5)
    with pytest.raises(ValueError, match="block size"):
        numpy_model.step(tokens + tokens)


@pytest.mark.parametrize("name", ["joint_bar_macro", "joint_bar_no_macro"])
def test_shipped_models_plan_the_same_with_numpy_and_torch(name: str) -> None:
    path = shipped_model(name)
    domain = resolve_domain(name)
    tag = "MACRO" if name == "joint_bar_macro" else "NO-MACRO"
    numpy_planner = NeuralPlanner.load(path, tag=tag, fallback=None)
    torch_planner = NeuralPlanner.load(path, tag=tag, fallback=None, backend="torch")
    assert isinstance(numpy_planner.model, NumpyGPT) and isinstance(torch_planner.model, GPT)
    for f in sorted(PROBLEMS.glob("*.pddl"))[:30]:
        task = Task.from_files(domain, f)
        assert [str(a) for a in numpy_planner.plan(task)] == [str(a) for a in torch_planner.plan(task)], f.name
    # free decoding too: every token is the model's
    free_n = NeuralPlanner.load(path, tag=tag, fallback=None, mask=False)
    free_t = NeuralPlanner.load(path, tag=tag, fallback=None, mask=False, backend="torch")
    for f in sorted(PROBLEMS.glob("*.pddl"))[30:40]:
        task = Task.from_files(domain, f)
        assert [str(a) for a in free_n.plan(task)] == [str(a) for a in free_t.plan(task)], f.name


def test_a_broken_checkpoint_is_a_one_line_error(tmp_path) -> None:
    for name in ("config.json", "vocab.json"):
        (tmp_path / name).write_text((shipped_model("joint_bar_macro") / name).read_text())
    (tmp_path / "model.safetensors").write_bytes(b"not safetensors")
    with pytest.raises(TeriyakiError, match="not a loadable teriyaki model"):
        load_numpy_checkpoint(tmp_path)


def test_planning_a_paper_problem_does_not_import_torch() -> None:
    f = sorted(PROBLEMS.glob("*.pddl"))[0]
    code = ("import sys; from teriyaki.cli import main; rc = main(['plan', 'joint_bar_macro', sys.argv[1]]); "
            "print('TORCH' if 'torch' in sys.modules else 'NO-TORCH', rc)")
    r = subprocess.run([sys.executable, "-c", code, str(f)], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip().splitlines()[-1] == "NO-TORCH 0", r.stderr
