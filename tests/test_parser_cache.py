"""The parsers with lark tables cached on disk read every domain exactly as the library's own do."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REFERENCE

from teriyaki.pddl import library_syntax
from teriyaki.pddl.parsers import new_parser

IPC = REFERENCE.parent / "ipc2023-learning"


def domain_texts() -> list[str]:
    texts = [p.read_text() for p in sorted((REFERENCE / "domains").glob("*.pddl"))]
    texts += [p.read_text() for p in sorted(IPC.glob("*/domain.pddl"))]
    return texts


def test_cached_and_uncached_parsers_agree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from pddl.parser.domain import DomainParser

    monkeypatch.setenv("TERIYAKI_CACHE_DIR", str(tmp_path))
    texts = domain_texts()
    assert len(texts) >= 2
    for round_ in range(2):  # the first builds and saves the tables, the second loads them
        cached = new_parser(DomainParser)
        assert type(cached) is DomainParser
        for text in texts:
            assert cached(text) == DomainParser()(text)
        assert list(tmp_path.glob("lark-domain-*.cache")), round_


def test_a_corrupt_cache_is_rebuilt(tmp_path: Path) -> None:
    from lark import __version__

    for name in ("lark-domain", "lark-problem"):
        (tmp_path / f"{name}-{__version__}.cache").write_bytes(b"\x00garbage")
    code = ("import sys; from teriyaki.cli import main; "
            "sys.exit(main(['validate', sys.argv[1], sys.argv[2], sys.argv[3]]))")
    domain = REFERENCE / "domains" / "joint_bar_macro.pddl"
    problem = sorted((REFERENCE / "test" / "problems").glob("*.pddl"))[0]
    plan = sorted((REFERENCE / "test" / "probe_macro").glob("*"))[0]
    r = subprocess.run([sys.executable, "-c", code, str(domain), str(problem), str(plan)], capture_output=True,
                       text=True, timeout=120, env={**os.environ, "TERIYAKI_CACHE_DIR": str(tmp_path)})
    assert r.returncode in (0, 1), r.stderr  # a verdict, not a crash
    assert "Traceback" not in r.stderr


def test_cache_off(monkeypatch: pytest.MonkeyPatch) -> None:
    from pddl.parser.problem import ProblemParser

    monkeypatch.setenv("TERIYAKI_CACHE_DIR", "off")
    assert type(new_parser(ProblemParser)) is ProblemParser
    assert library_syntax.new_parser is new_parser  # the one the loaders use


def test_domain_cache_round_trip_and_corruption(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from dataclasses import replace

    from teriyaki.pddl import load_domain_text

    monkeypatch.setenv("TERIYAKI_CACHE_DIR", str(tmp_path))
    text = (REFERENCE / "domains" / "joint_bar_no_macro.pddl").read_text()
    first = load_domain_text(text, "a.pddl")
    (pickled,) = tmp_path.glob("domain-*.pickle")
    second = load_domain_text(text, "b.pddl")  # from the cache: same model, the caller's file name
    assert replace(second, file="a.pddl") == first and second.file == "b.pddl" and second is not first
    pickled.write_bytes(b"\x80\x05broken")
    assert replace(load_domain_text(text, "c.pddl"), file="a.pddl") == first  # parsed again, cached anew
    monkeypatch.setenv("TERIYAKI_CACHE_DIR", "off")
    assert replace(load_domain_text(text), file="a.pddl") == first


def test_domain_cache_is_bounded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from teriyaki.pddl import load_domain_text
    from teriyaki.pddl.parsers import MAX_DOMAINS

    monkeypatch.setenv("TERIYAKI_CACHE_DIR", str(tmp_path))
    text = (REFERENCE / "domains" / "joint_bar_no_macro.pddl").read_text()
    for i in range(MAX_DOMAINS + 5):  # distinct texts (a comment differs)
        load_domain_text(f"; variant {i}\n" + text)
    assert len(list(tmp_path.glob("domain-*.pickle"))) == MAX_DOMAINS
