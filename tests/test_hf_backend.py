"""The Hugging Face backend end to end on a tiny GPT-2-architecture model built from a config inside the
test (random weights, a tokenizer trained here, nothing downloaded)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

transformers = pytest.importorskip("transformers")
tokenizers = pytest.importorskip("tokenizers")

import torch  # noqa: E402
from conftest import PROBLEMS  # noqa: E402

from teriyaki.data.build import BuildConfig, build_dataset  # noqa: E402
from teriyaki.data.formats import paper_prompt  # noqa: E402
from teriyaki.domains import resolve_domain  # noqa: E402
from teriyaki.model.hf.decoding import ActionMask  # noqa: E402
from teriyaki.model.hf.planner import HFPlanner, load_hf  # noqa: E402
from teriyaki.model.hf.train import HFTrainConfig, fine_tune  # noqa: E402
from teriyaki.pddl import Task  # noqa: E402


def tiny_model(folder: Path, texts: list[str], n_layer: int = 2, n_embd: int = 64) -> Path:
    """A byte-level BPE tokenizer trained on `texts` and a GPT-2 of random weights, saved as a model folder."""
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import GPT2Config, GPT2LMHeadModel, PreTrainedTokenizerFast

    tok = Tokenizer(models.BPE())
    tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    tok.decoder = decoders.ByteLevel()
    tok.train_from_iterator(texts, trainers.BpeTrainer(vocab_size=400, special_tokens=["<|endoftext|>"],
                                                        initial_alphabet=pre_tokenizers.ByteLevel.alphabet()))
    fast = PreTrainedTokenizerFast(tokenizer_object=tok, eos_token="<|endoftext|>")
    torch.manual_seed(0)
    config = GPT2Config(vocab_size=len(fast), n_positions=1024, n_embd=n_embd, n_layer=n_layer, n_head=2,
                        bos_token_id=fast.eos_token_id, eos_token_id=fast.eos_token_id)
    GPT2LMHeadModel(config).save_pretrained(folder)
    fast.save_pretrained(folder)
    return folder


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hf_data")
    build_dataset(BuildConfig(domain="joint_bar_macro", n=40, out=out, seed=3, n_validation=6, n_test=2, workers=1),
                  progress=False)
    return out


@pytest.fixture(scope="module")
def model_dir(data: Path, tmp_path_factory) -> Path:
    texts = [json.loads(line)["prompt"] + json.loads(line)["completion"] for line in (data / "train.jsonl").open()]
    return tiny_model(tmp_path_factory.mktemp("tiny_gpt2"), texts)


def test_fine_tuning_lowers_the_loss(data: Path, model_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "tuned"
    metrics = fine_tune(HFTrainConfig(base_model=model_dir, data=[data], out=out, epochs=4, lr=2e-3, batch_size=8,
                                      threads=2), progress=False)
    assert metrics["pairs"] == 32 and metrics["validation_loss_after"] < metrics["validation_loss_before"]
    assert metrics["epoch_loss"][-1] < metrics["epoch_loss"][0]
    model, tokenizer = load_hf(out)  # a plain model folder, loadable by the planner
    assert (out / "teriyaki_metrics.json").exists() and tokenizer.eos_token_id is not None


def test_masked_decoding_with_random_weights_streams_only_applicable_actions(model_dir: Path) -> None:
    domain = resolve_domain("joint_bar_macro")
    planner = HFPlanner.load(model_dir, mask=True, fallback=None, max_tokens=300)
    for f in sorted(PROBLEMS.glob("*.pddl"))[:3]:
        task = Task.from_files(domain, f)
        stream = planner.plan(task)
        first = next(stream)  # streamed: one action is out before the plan is over
        assert stream.summary.model_actions == 1 and stream.summary.total_s == 0.0
        state = task.init
        for a in [first, *stream]:
            assert task.is_applicable(state, a)
            state = task.apply(state, a)
        assert stream.summary.valid and stream.summary.stop_reason in ("goal", "no-action", "max-tokens")


def test_the_mask_is_a_logits_processor_for_generate(model_dir: Path) -> None:
    model, tokenizer = load_hf(model_dir)
    task = Task.from_files(resolve_domain("joint_bar_macro"), sorted(PROBLEMS.glob("*.pddl"))[5])
    prompt = tokenizer(paper_prompt(task), add_special_tokens=False, return_tensors="pt")["input_ids"]
    mask = ActionMask(tokenizer, task, task.init, prompt.shape[1])
    out = model.generate(prompt, logits_processor=[mask], max_new_tokens=200, do_sample=False,
                         eos_token_id=tokenizer.eos_token_id, pad_token_id=tokenizer.eos_token_id)
    text = tokenizer.decode(out[0, prompt.shape[1]:], skip_special_tokens=True)
    # complete lines only: max_new_tokens may cut the last one
    lines = [line.split(": ", 1)[1] for line in text.split("\n") if ": (" in line and line.endswith(")")]
    assert lines
    state = task.init
    for line in lines:  # every line written is an applicable action, in order
        name, *args = line.strip("()").split()
        action = task.find_action(name, tuple(args))
        assert action is not None and task.is_applicable(state, action)
        state = task.apply(state, action)
    assert [str(a) for a in mask.completed] == lines


def test_free_decoding_and_the_fallback(model_dir: Path) -> None:
    task = Task.from_files(resolve_domain("joint_bar_macro"), sorted(PROBLEMS.glob("*.pddl"))[7])
    stream = HFPlanner.load(model_dir, mask=False, fallback="bfs", max_tokens=60).plan(task)
    list(stream)
    s = stream.summary
    # random weights write garbage: the plan is invalid, so no fallback on top of an invalid prefix
    assert (not s.valid and s.stop_reason in ("malformed", "inapplicable")) or s.reached_goal
    masked = HFPlanner.load(model_dir, mask=True, fallback="bfs", max_tokens=40).plan(task)
    done = list(masked)
    assert masked.summary.reached_goal  # the fallback completes what the model leaves
    state = task.init
    for a in done:
        assert task.is_applicable(state, a)
        state = task.apply(state, a)


def test_cli_plan_and_a_prompt_the_tokenizer_cannot_encode(model_dir: Path, tmp_path: Path) -> None:
    f = sorted(PROBLEMS.glob("*.pddl"))[0]
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan", "joint_bar_macro", str(f), "--backend", "hf",
                        "--model", str(model_dir), "--max-tokens", "400", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["reached_goal"]
    narrow = tiny_model(tmp_path / "narrow", ["(a b)"] * 5)  # a vocabulary of a few symbols, no byte fallback
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    words = Tokenizer(models.WordLevel({"[UNK]": 0, "(": 1, ")": 2, "<|endoftext|>": 3}, unk_token="[UNK]"))
    words.pre_tokenizer = pre_tokenizers.Whitespace()
    narrow_tokenizer = PreTrainedTokenizerFast(tokenizer_object=words, unk_token="[UNK]", eos_token="<|endoftext|>")
    narrow_tokenizer.save_pretrained(narrow)
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan", "joint_bar_macro", str(f), "--backend", "hf",
                        "--model", str(narrow)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "teriyaki: error: prompt: the model's tokenizer cannot encode this text exactly (unknown symbols?)"]
