"""`teriyaki report` (Table 2 + Figures 4-6) and `teriyaki evaluate --data` on small samples."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from teriyaki.data.build import BuildConfig, build_dataset
from teriyaki.eval.config import CHOICES
from teriyaki.eval.evaluate import evaluate
from teriyaki.eval.report import LABELS, NEURAL, QUOTED

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "teriyaki.cli", *args], capture_output=True, text=True, timeout=900)


def test_report_table_and_figures(reference: Path, tmp_path: Path) -> None:
    out = tmp_path / "docs"
    r = cli("report", "--problems", str(reference / "test" / "problems"), "--out", str(out), "--limit", "3",
            "--domain", "joint_bar_macro", "--planner", "model", "model-free", "open-loop-free", "relational", "bfs",
            "gbfs", "--curve", f"MACRO={ROOT / 'reports' / 'train_macro_metrics.csv'}", "--quiet")
    assert r.returncode == 0, r.stderr
    rows = {row["solver"]: row for row in map(json.loads, r.stdout.splitlines())}
    assert rows[LABELS["bfs"]]["optimality_ratio"] == 1.0 and rows[LABELS["bfs"]]["problems"] == 3
    assert rows[LABELS["model"]]["valid_pct"] == 100.0  # valid by construction
    assert rows[LABELS["relational"]]["valid_pct"] == 100.0 and rows[LABELS["open-loop-free"]]["problems"] == 3
    assert rows[LABELS["gbfs"]]["optimality_ratio"] >= 1.0
    md = (out / "results.md").read_text()
    assert "No relational row" not in md  # MACRO has a relational model
    assert "Teriyaki GPT-3 (paper, open-loop, quoted) | 95.5" in md and "Probe (paper, quoted) | 98.6" in md
    for name in ("fig4_validity_vs_training_size.png", "fig5_plan_time.png", "fig6_first_action_vs_full_plan.png"):
        assert (out / name).stat().st_size > 1000 and f"]({name})" in md
    saved = json.loads((out / "results.json").read_text())
    assert len(saved["outcomes"]["joint_bar_macro"]["bfs"]) == 3


def test_a_row_without_a_model_is_said_not_silently_dropped(reference: Path, tmp_path: Path, monkeypatch) -> None:
    import teriyaki.model.shipped as shipped
    from teriyaki.eval.config import ReportConfig
    from teriyaki.eval.report import run_planners, write_report

    monkeypatch.setattr(shipped, "shipped_relational", lambda name: None)  # a domain with no relational model
    cfg = ReportConfig(problems=reference / "test" / "problems", out=tmp_path, planners=("relational", "bfs"),
                       domains=("joint_bar_no_macro",), limit=1)
    write_report(cfg, run_planners(cfg, progress=False))
    md = (tmp_path / "results.md").read_text()
    assert "No relational row: no such model for this domain." in md and LABELS["bfs"] in md


def test_every_report_row_names_its_setting() -> None:
    assert set(LABELS) == set(CHOICES)
    for planner, label in LABELS.items():
        if planner in NEURAL:  # which family, how the state reaches it, how it decodes, what completes it
            assert label.startswith(("sequence model", "relational model")), label
            assert sum(s in label for s in ("state-fed", "open-loop")) == 1, label
            assert sum(s in label for s in ("masked", "free")) == 1, label
            assert "fallback" in label, label
        else:
            assert "symbolic" in label, label
    for q in QUOTED:  # the paper's rows: quoted, GPT-3's with its setting
        assert q["solver"].endswith("quoted)") and ("GPT-3" not in q["solver"] or "open-loop" in q["solver"])


def test_report_bad_inputs_are_one_line(tmp_path: Path) -> None:
    r = cli("report", "--problems", str(tmp_path), "--out", str(tmp_path / "o"), "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no problem files" in r.stderr
    r = cli("report", "--curve", "nolabel", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "LABEL=PATH" in r.stderr


def test_evaluate_a_data_split_against_its_teacher(tmp_path: Path) -> None:
    data = tmp_path / "data"
    build_dataset(BuildConfig(domain="blocksworld", n=14, out=data, seed=2, n_validation=2, n_test=4, workers=1,
                              params={"min_blocks": 4, "max_blocks": 5}), progress=False)
    s = evaluate("blocksworld", None, "gbfs", data=data, split="test", progress=False)
    assert s["problems"] == 4 and s["valid_pct"] == 100.0 and s["reference"] == "teacher bfs (optimal)"
    assert s["optimality_ratio"] >= 1.0
    r = cli("evaluate", "--domain", "blocksworld", "--planner", "bfs", "--data", str(data), "--quiet")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.splitlines()[0])["optimality_ratio"] == 1.0
    r = cli("evaluate", "--domain", "blocksworld", "--planner", "bfs", "--quiet")
    assert r.returncode == 2 and "either --problems" in r.stderr
