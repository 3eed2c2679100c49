"""The neural planner's machinery, on untrained tiny models: tokenizer, checkpoint, KV cache, masking,
fallback, streaming and cancel. (Trained-model quality is measured by `teriyaki evaluate`.)"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from conftest import PROBLEMS

from teriyaki.domains import resolve_domain
from teriyaki.model.pairs import Pair
from teriyaki.model.sequence.checkpoint import extend_vocabulary, load_checkpoint, save_checkpoint
from teriyaki.model.sequence.data import encode_pairs, symbols_of, to_tensors
from teriyaki.model.sequence.encoding import StepEncoder
from teriyaki.model.sequence.gpt import GPT, GPTConfig
from teriyaki.model.sequence.planner import NeuralPlanner
from teriyaki.model.sequence.tokenizer import Tokenizer, symbols
from teriyaki.pddl import Task, TeriyakiError
from teriyaki.pddl.plan import Step
from teriyaki.pddl.validate import validate
from teriyaki.planners import bfs


@pytest.fixture(scope="module")
def tasks() -> list[Task]:
    domain = resolve_domain("joint_bar_macro")
    return [Task.from_files(domain, f) for f in sorted(PROBLEMS.glob("*.pddl"))[:6]]


@pytest.fixture(scope="module")
def tiny(tasks):
    torch.manual_seed(0)
    tok = Tokenizer.build(symbols_of([Pair("x", t, []) for t in tasks]))
    return GPT(GPTConfig(len(tok), block_size=96, n_layer=2, n_head=2, n_embd=32)), tok


def test_tokenizer_round_trip(tiny) -> None:
    _, tok = tiny
    text = "0.00100: (release-links link3 link2 joint2 gleft gright)"
    plan_part = text.split(": ", 1)[1]
    assert tok.decode(tok.encode(plan_part)) == " ".join(symbols(plan_part))
    assert symbols("(a  (b c))") == ["(", "a", "(", "b", "c", ")", ")"]
    with pytest.raises(TeriyakiError, match="vocabulary"):
        tok.encode("(fly to-the-moon)")


def test_first_prompt_is_the_fluent_init_and_goal(tiny, tasks) -> None:
    _, tok = tiny
    task = tasks[0]
    words = tok.decode(StepEncoder(tok, task, "MACRO").prompt(task.init)).split()
    assert words[:3] == ["<bos>", "MACRO", ":goal"] and words[-1] == ":plan"
    state = " ".join(words[words.index(":state") + 1:-1])
    for f in task.facts(task.init):
        assert " ".join(f) in state
    assert "angle-before" not in words  # static facts are not part of the prompt


def test_kv_cache_matches_full_forward(tiny) -> None:
    model, tok = tiny
    seq = torch.randint(0, len(tok), (1, 20))
    full, _ = model(seq)
    logits, cache = model(seq[:, :12])
    parts = [logits]
    for i in range(12, 20):
        step, cache = model(seq[:, i:i + 1], cache)
        parts.append(step)
    assert torch.allclose(torch.cat(parts, dim=1), full, atol=1e-5)
    chunk, _ = model(seq[:, 12:], model(seq[:, :12])[1])  # several new tokens after a cache
    assert torch.allclose(chunk, full[:, 12:], atol=1e-5)


def test_checkpoint_round_trip_and_vocab_extension(tiny, tmp_path: Path) -> None:
    model, tok = tiny
    save_checkpoint(tmp_path / "m", model, tok, {"tag": "MACRO"})
    loaded, tok2, meta = load_checkpoint(tmp_path / "m")
    assert tok2.vocab == tok.vocab and meta["tag"] == "MACRO"
    x = torch.randint(0, len(tok), (2, 10))
    assert torch.equal(loaded(x)[0], model.eval()(x)[0])
    bigger, tok3 = extend_vocabulary(loaded, tok2, ["move-link-to-central"])
    assert len(tok3) == len(tok) + 1 and torch.equal(bigger.wte.weight[: len(tok)], loaded.wte.weight)


def test_masked_decoding_only_emits_applicable_actions(tiny, tasks) -> None:
    model, tok = tiny  # untrained: its choices are arbitrary, the mask must still hold
    for task in tasks:
        stream = NeuralPlanner(model, tok, "MACRO", mask=True, fallback=None, max_steps=15).plan(task)
        s = task.init
        for a in stream:
            assert task.is_applicable(s, a)
            s = task.apply(s, a)
        assert stream.summary.valid


def test_fallback_always_reaches_the_goal(tiny, tasks) -> None:
    model, tok = tiny
    for task in tasks:
        stream = NeuralPlanner(model, tok, "MACRO", mask=True, fallback="bfs", max_steps=3).plan(task)
        plan = list(stream)
        assert validate(task, [Step(a.name, a.args) for a in plan]).valid
        assert stream.summary.model_actions + stream.summary.fallback_actions == len(plan)
        assert stream.summary.reached_goal


def test_free_generation_reports_invalid_steps(tiny, tasks) -> None:
    model, tok = tiny
    stream = NeuralPlanner(model, tok, "MACRO", mask=False, fallback=None).plan(tasks[0])
    list(stream)
    assert stream.summary.stop_reason in {"malformed", "inapplicable", "end-token", "loop", "max-steps"}
    if stream.summary.stop_reason in {"malformed", "inapplicable"}:
        assert not stream.summary.valid and stream.summary.error


def test_stream_yields_before_the_plan_is_complete_and_cancels(tiny, tasks) -> None:
    model, tok = tiny
    stream = NeuralPlanner(model, tok, "MACRO", mask=True, fallback="bfs", max_steps=10).plan(tasks[1])
    first = next(stream)
    assert stream.plan == [first]  # one action out, the rest not decoded yet
    stream.cancel()
    assert list(stream) == []
    assert stream.summary.stop_reason == "cancelled"


def test_a_model_trained_briefly_learns_the_teacher(tasks) -> None:
    """Overfit 6 problems: greedy masked decoding must then reproduce the optimal plans exactly."""
    torch.manual_seed(0)
    pairs = [Pair(str(i), t, bfs(t).plan) for i, t in enumerate(tasks)]
    tok = Tokenizer.build(symbols_of(pairs))
    x, y = to_tensors(encode_pairs(pairs, tok, "MACRO"), tok.pad)
    model = GPT(GPTConfig(len(tok), block_size=96, n_layer=2, n_head=2, n_embd=64))
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    for _ in range(250):
        logits, _ = model(x)
        loss = torch.nn.functional.cross_entropy(logits.reshape(-1, logits.shape[-1]), y.reshape(-1),
                                                 ignore_index=-100)
        opt.zero_grad()
        loss.backward()
        opt.step()
    planner = NeuralPlanner(model, tok, "MACRO", mask=False, fallback=None)
    for p in pairs:
        assert [str(a) for a in planner.plan(p.task)] == [str(a) for a in p.plan]
