from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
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


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(*extra: str, wait_s: float = 120) -> tuple[subprocess.Popen, str]:
    """`teriyaki serve` on a free localhost port, once /healthz answers (needs the serve extra); in a session
    of its own, so that everything it starts (workers, a Ray instance) can be stopped with it."""
    import httpx

    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "teriyaki.cli", "serve", "--port", str(port), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + wait_s
    while True:
        try:
            if httpx.get(url + "/healthz", timeout=2).status_code == 200:
                return proc, url
        except httpx.TransportError:
            pass
        assert proc.poll() is None, proc.stderr.read()
        assert time.time() < deadline, "the server did not start"
        time.sleep(0.2)
