from __future__ import annotations

import os
from pathlib import Path

import pytest

REFERENCE = Path(os.environ.get("TERIYAKI_REFERENCE", Path(__file__).resolve().parents[2] / "shared" / "reference"))
PROBLEMS = REFERENCE / "test" / "problems"
REF_DOMAINS = {"macro": REFERENCE / "domains" / "joint_bar_macro.pddl",
               "no_macro": REFERENCE / "domains" / "joint_bar_no_macro.pddl"}


def probe_plans(kind: str) -> list[Path]:
    return sorted((REFERENCE / "test" / f"probe_{kind}").glob("*.plan"))


def problem_for(plan: Path) -> Path:
    return PROBLEMS / (plan.stem + ".pddl")


@pytest.fixture(scope="session")
def reference() -> Path:
    if not REFERENCE.is_dir():
        pytest.skip(f"reference data not found at {REFERENCE}")
    return REFERENCE
