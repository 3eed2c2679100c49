"""The dataset build: splits without overlap, exclusion, formats, and resumption after a kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from teriyaki.data.build import BuildConfig, build_dataset
from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task
from teriyaki.pddl.plan import read_plan
from teriyaki.pddl.validate import validate


def small(out: Path, **kw) -> BuildConfig:
    args = dict(domain="joint_bar_macro", n=40, out=out, seed=5, n_validation=5, n_test=5, workers=1)
    args.update(kw)
    return BuildConfig(**args)


def test_build_splits_formats_and_validity(tmp_path: Path) -> None:
    m = build_dataset(small(tmp_path), progress=False)
    assert m["counts"] == {"train": 30, "validation": 5, "test": 5}
    splits = json.loads((tmp_path / "splits.json").read_text())
    ids = [i for s in splits.values() for i in s]
    assert len(ids) == len(set(ids)) == 40
    keys = {json.loads(line)["id"]: json.loads(line)["key"] for line in (tmp_path / "results.jsonl").open()}
    assert len({keys[i] for i in ids}) == 40  # no duplicate problem anywhere
    domain = resolve_domain("joint_bar_macro")
    for pid in ids[:10]:
        task = Task.from_files(domain, tmp_path / "problems" / f"{pid}.pddl")
        assert validate(task, read_plan(tmp_path / "plans" / f"{pid}.plan")).valid
    rec = json.loads((tmp_path / "train.jsonl").open().readline())
    assert rec["prompt"].startswith("(:init\n") and rec["prompt"].endswith("\n\n###\n\n")
    assert "angle-before" not in rec["prompt"] and "angle_joint" in rec["prompt"]
    assert rec["completion"].startswith(" 0.00100: (") and rec["completion"].endswith("\n END")
    chat = json.loads((tmp_path / "train_chat.jsonl").open().readline())
    assert [m["role"] for m in chat["messages"]] == ["system", "user", "assistant"]
    assert m["mean_plan_length"]["train"] > 0 and m["domain_sha256"]


def test_no_macro_prompt_tag(tmp_path: Path) -> None:
    build_dataset(small(tmp_path, domain="joint_bar_no_macro", n=12, n_validation=1, n_test=1), progress=False)
    assert json.loads((tmp_path / "train.jsonl").open().readline())["prompt"].startswith("\n--NO-MACRO\n(:init")


def test_exclusion(tmp_path: Path) -> None:
    first = tmp_path / "first"
    build_dataset(small(first, n=20), progress=False)
    excluded = sorted((first / "problems").glob("*.pddl"))[:7]
    ex_dir = tmp_path / "ex"
    ex_dir.mkdir()
    for f in excluded:  # the same problems, laid out differently: the key must still match
        (ex_dir / f.name).write_text(" ".join(f.read_text().split()))
    second = tmp_path / "second"
    m = build_dataset(small(second, n=20, exclude=[ex_dir]), progress=False)
    assert m["status"]["excluded"] == 7
    used = {i for s in json.loads((second / "splits.json").read_text()).values() for i in s}
    assert not used & {f.stem for f in excluded}


def test_other_settings_in_same_folder_are_refused(tmp_path: Path) -> None:
    build_dataset(small(tmp_path, n=12, n_validation=1, n_test=1), progress=False)
    from teriyaki.pddl import TeriyakiError

    with pytest.raises(TeriyakiError, match="other settings"):
        build_dataset(small(tmp_path, n=12, n_validation=1, n_test=1, seed=6), progress=False)


def test_killed_build_resumes_without_loss_or_duplicates(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    cmd = [sys.executable, "-m", "teriyaki.cli", "dataset", "build", "--domain", "joint_bar_macro", "--n", "150",
           "--seed", "9", "--validation", "10", "--test", "10", "--workers", "2", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    journal = out / "results.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and (not journal.exists() or len(journal.read_text().splitlines()) < 20):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = len(journal.read_text().splitlines())
    assert 20 <= partial < 150 + 10, "the kill should land mid-build"
    assert not (out / "manifest.json").exists()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    records = [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]
    ids = [r["id"] for r in records]
    splits = json.loads((out / "splits.json").read_text())
    used = [i for s in splits.values() for i in s]
    assert len(used) == len(set(used)) == 150
    # the resumed run solved only what was missing (a record can repeat only if cut mid-line)
    assert len(ids) - len(set(ids)) <= 1
    # the result equals an uninterrupted build
    fresh = tmp_path / "fresh"
    subprocess.run(cmd[:-2] + [str(fresh), "--quiet"], check=True, capture_output=True, timeout=600)
    assert json.loads((fresh / "splits.json").read_text()) == splits
    assert (fresh / "train.jsonl").read_text() == (out / "train.jsonl").read_text()


def test_ray_executor_when_available(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    m = build_dataset(small(tmp_path, n=12, n_validation=1, n_test=1, workers=2, executor="ray"), progress=False)
    assert m["counts"]["train"] == 10
