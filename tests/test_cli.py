"""The command line: exit codes, one-line errors naming file and line, no tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REF_DOMAINS, probe_plans, problem_for


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "teriyaki.cli", *args], capture_output=True, text=True, timeout=120)


def assert_one_line_error(r: subprocess.CompletedProcess, file: Path, line: int | None, slack: int = 0) -> None:
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert str(file) in err
    if line is not None:
        assert any(f"{file}:{n}:" in err for n in range(line, line + slack + 1)), err


def test_validate_exit_codes(reference, tmp_path: Path) -> None:
    plan = probe_plans("macro")[0]
    problem = problem_for(plan)
    r = run("validate", "joint_bar_macro", str(problem), str(plan))
    assert r.returncode == 0 and "valid" in r.stdout
    bad = tmp_path / "bad.plan"
    bad.write_text("\n".join(plan.read_text().splitlines()[1:]))
    r = run("validate", "joint_bar_macro", str(problem), str(bad), "--json")
    assert r.returncode == 1
    out = json.loads(r.stdout)
    assert out["valid"] is False and out["failure"]["step"] == 1 and out["failure"]["line"] == 1


def test_truncated_plan_line_is_bad_input(reference, tmp_path: Path) -> None:
    plan = probe_plans("no_macro")[0]
    lines = plan.read_text().splitlines()
    bad = tmp_path / "truncated.plan"
    bad.write_text("\n".join(lines[:2] + [lines[2][:15]]))
    r = run("validate", "joint_bar_no_macro", str(problem_for(plan)), str(bad))
    assert_one_line_error(r, bad, 3)


MALFORMED = {
    "unbalanced": (lambda t: t.replace("(in-centre ?joint1)", "(in-centre ?joint1", 1), None),
    "undefined_type": (lambda t: t.replace("?g2 ?g1 - gripper)", "?g2 ?g1 - grippr)", 1), "grippr"),
    "unknown_predicate": (lambda t: t.replace("(free ?g2)", "(freee ?g2)", 1), "freee"),
    "extra_paren": (lambda t: t.replace("(free ?g2)", "(free ?g2))", 1), "(free ?g2))"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_domain(reference, tmp_path: Path, case: str) -> None:
    edit, token = MALFORMED[case]
    text = REF_DOMAINS["macro"].read_text()
    bad = tmp_path / f"{case}.pddl"
    bad.write_text(edit(text))
    assert bad.read_text() != text
    plan = probe_plans("macro")[0]
    r = run("validate", str(bad), str(problem_for(plan)), str(plan))
    expected_line = None
    if token:
        expected_line = next(i for i, line in enumerate(bad.read_text().splitlines(), 1) if token in line)
    # an extra ')' is only detectable where the parser next trips over it: the line after
    assert_one_line_error(r, bad, expected_line, slack=1 if case == "extra_paren" else 0)


def test_malformed_problem(reference, tmp_path: Path) -> None:
    plan = probe_plans("macro")[0]
    text = problem_for(plan).read_text()
    for name, new in [("obj", text.replace("(in-centre joint3)", "(in-centre joint9)")),
                      ("pred", text.replace("(in-centre joint3)", "(in-center joint3)"))]:
        bad = tmp_path / f"{name}.pddl"
        bad.write_text(new)
        line = next(i for i, t in enumerate(new.splitlines(), 1) if "joint9" in t or "in-center" in t)
        assert_one_line_error(run("validate", "joint_bar_macro", str(bad), str(plan)), bad, line)


def test_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.pddl"
    assert_one_line_error(run("validate", str(missing), str(missing), str(missing)), missing, None)


def test_generate_is_deterministic(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert run("generate", "--domain", "joint_bar_no_macro", "--n", "20", "--seed", "7", "--out", str(out)
                   ).returncode == 0
    files = sorted((a / "problems").glob("*.pddl"))
    assert len(files) == 20
    assert all(f.read_text() == (b / "problems" / f.name).read_text() for f in files)
    assert len({f.read_text() for f in files}) == 20
    assert "move-link-to-central" in (a / "domain.pddl").read_text()


def test_generate_rejects_unknown_family(tmp_path: Path) -> None:
    r = run("generate", "--domain", str(REF_DOMAINS["macro"]), "--n", "2", "--out", str(tmp_path))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
