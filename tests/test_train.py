"""`teriyaki train` end to end on a tiny data set: snapshots per size, CSV, plot, resume, torchrun."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from teriyaki.data.build import BuildConfig, build_dataset
from teriyaki.model.sequence.checkpoint import load_checkpoint

TINY = ["--layers", "1", "--embd", "32", "--heads", "2", "--epochs", "1", "--eval-n", "4", "--batch-size", "32",
        "--quiet"]


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("data")
    build_dataset(BuildConfig(domain="joint_bar_macro", n=50, out=out, seed=11, n_validation=5, n_test=5, workers=1),
                  progress=False)
    return out


def cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "teriyaki.cli", *args], capture_output=True, text=True, timeout=600,
                          env=env)


def test_train_schedule_snapshots_csv_plot_and_resume(data: Path, tmp_path: Path) -> None:
    out = tmp_path / "model"
    r = cli("train", "--data", str(data), "--out", str(out), "--schedule", "10,20,40", *TINY)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [int(r["train_pairs"]) for r in rows] == [10, 20, 40]
    assert all(0 <= float(r["masked_no_fallback_valid_pct"]) <= 100 for r in rows)
    assert int(rows[0]["train_samples"]) < int(rows[-1]["train_samples"])
    for n in (10, 20, 40):
        load_checkpoint(out / "snapshots" / f"n{n:05d}")
    assert (out / "validity.png").stat().st_size > 1000
    model, tok, meta = load_checkpoint(out)
    assert meta["tag"] == "MACRO" and meta["train_pairs"] == 40
    # resume: a rerun trains nothing new; removing the last snapshot retrains only that size
    before = (out / "snapshots" / "n00020" / "model.safetensors").read_bytes()
    shutil.rmtree(out / "snapshots" / "n00040")
    (out / "metrics.csv").write_text("\n".join((out / "metrics.csv").read_text().splitlines()[:-1]) + "\n")
    r = cli("train", "--data", str(data), "--out", str(out), "--schedule", "10,20,40", *TINY)
    assert r.returncode == 0, r.stderr
    assert "[10 pairs]" not in r.stderr and "[40 pairs]" in r.stderr
    assert (out / "snapshots" / "n00020" / "model.safetensors").read_bytes() == before


def test_training_is_deterministic_for_a_seed(data: Path, tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert cli("train", "--data", str(data), "--out", str(out), "--schedule", "10", *TINY).returncode == 0
    assert (a / "model.safetensors").read_bytes() == (b / "model.safetensors").read_bytes()


def test_transfer_to_no_macro_extends_the_vocabulary(data: Path, tmp_path: Path) -> None:
    nm = tmp_path / "nm"
    build_dataset(BuildConfig(domain="joint_bar_no_macro", n=20, out=nm, seed=12, n_validation=2, n_test=2,
                              workers=1), progress=False)
    base = tmp_path / "base"
    assert cli("train", "--data", str(data), "--out", str(base), "--schedule", "10", *TINY).returncode == 0
    out = tmp_path / "transfer"
    r = cli("train", "--data", str(nm), "--out", str(out), "--schedule", "16", "--init", str(base), "--mix",
            str(data), "--mix-n", "8", *TINY)
    assert r.returncode == 0, r.stderr
    _, tok, meta = load_checkpoint(out)
    assert "move-link-to-central" in tok.index and meta["tags"] == ["MACRO", "NO-MACRO"]


def test_bad_data_dir_is_one_line_error(tmp_path: Path) -> None:
    r = cli("train", "--data", str(tmp_path), "--out", str(tmp_path / "m"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "splits.json" in r.stderr


@pytest.mark.skipif(shutil.which("torchrun") is None and not (Path(sys.executable).parent / "torchrun").exists(),
                    reason="torchrun not installed")
def test_runs_unchanged_under_torchrun(data: Path, tmp_path: Path) -> None:
    torchrun = shutil.which("torchrun") or str(Path(sys.executable).parent / "torchrun")
    out = tmp_path / "ddp"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    r = subprocess.run([torchrun, "--standalone", "--nproc_per_node", "2", "-m", "teriyaki.cli", "train", "--data",
                        str(data), "--out", str(out), "--schedule", "10", *TINY], capture_output=True, text=True,
                       timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    load_checkpoint(out)
