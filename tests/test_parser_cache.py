"""Parsed domains cached on disk: the same model back, a corrupt file parsed again, the cache bounded."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import REFERENCE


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
