"""Ray for real: `dataset build --executor ray` on a local Ray cluster started by the test, with a Ray
worker killed mid-build (the build completes) and then the driver killed (the rerun resumes), and the
result compared with an uninterrupted local build: nothing lost, nothing recorded twice."""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")
RAY = Path(sys.executable).parent / "ray"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def _wait(condition, seconds: float, what: str) -> None:
    deadline = time.time() + seconds
    while not condition():
        if time.time() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _solving_workers() -> list[int]:
    """Ray worker processes that are running one of our chunks (Ray names them after the task)."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and (proc / "cmdline").read_bytes().startswith(b"ray::_solve_chunk"):
                pids.append(int(proc.name))
        except OSError:
            continue
    return pids


@pytest.fixture
def ray_cluster(tmp_path: Path):
    """A one-node cluster with token authentication, as `ray start --head` makes it; stopped afterwards."""
    port = _free_port()
    env = {**os.environ, "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    head = subprocess.Popen([str(RAY), "start", "--head", "--block", f"--port={port}", "--num-cpus=2",
                             "--include-dashboard=false", "--disable-usage-stats",
                             "--object-store-memory=100000000"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True)
    try:
        probe = [sys.executable, "-c", f"import ray; ray.init(address='127.0.0.1:{port}'); ray.shutdown()"]
        deadline = time.time() + 120
        while subprocess.run(probe, env=env, capture_output=True, timeout=120).returncode != 0:
            assert head.poll() is None and time.time() < deadline, "the Ray head did not start"
            time.sleep(1)
        yield f"127.0.0.1:{port}", env
    finally:
        os.killpg(head.pid, signal.SIGTERM)  # the head and every Ray process it started
        try:
            head.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds Ray workers through /proc")
def test_worker_and_driver_kills_lose_and_duplicate_nothing(tmp_path: Path, ray_cluster) -> None:
    address, env = ray_cluster
    out = tmp_path / "ray"
    common = ["--domain", "joint_bar_macro", "--n", "400", "--seed", "13", "--validation", "20", "--test", "20",
              "--workers", "2", "--quiet"]
    cmd = [sys.executable, "-m", "teriyaki.cli", "dataset", "build", *common, "--out", str(out),
           "--executor", "ray", "--ray-address", address]
    journal = out / "results.jsonl"
    build = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    try:
        _wait(lambda: _lines(journal) >= 8, 120, "the first records")
        _wait(lambda: bool(_solving_workers()), 60, "a Ray worker running a chunk")
        victim = _solving_workers()[0]
        os.kill(victim, signal.SIGKILL)
        at_worker_kill = _lines(journal)
        # the build goes on past the killed chunk: Ray reruns it on a new worker
        _wait(lambda: _lines(journal) >= at_worker_kill + 100 or build.poll() is not None, 240, "progress")
        assert build.poll() is None, f"the build ended early: {build.stderr.read()}"
        os.killpg(build.pid, signal.SIGKILL)  # now the driver itself
        build.wait()
    finally:
        if build.poll() is None:
            os.killpg(build.pid, signal.SIGKILL)
    partial = _lines(journal)
    assert at_worker_kill + 100 <= partial < 440, "the driver kill should land mid-build"
    assert not (out / "manifest.json").exists()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr

    records = [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]
    ids = [rec["id"] for rec in records]
    assert len(ids) - len(set(ids)) <= 1  # only a line cut by the driver kill can repeat
    splits = json.loads((out / "splits.json").read_text())
    used = [i for s in splits.values() for i in s]
    assert len(used) == len(set(used)) == 400
    assert all((out / "plans" / f"{i}.plan").exists() for i in used)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["counts"] == {"train": 360, "validation": 20, "test": 20}
    # the same data as an uninterrupted build with the local process pool
    fresh = tmp_path / "local"
    subprocess.run([sys.executable, "-m", "teriyaki.cli", "dataset", "build", *common, "--out", str(fresh)],
                   check=True, capture_output=True, timeout=600)
    assert json.loads((fresh / "splits.json").read_text()) == splits
    for name in ("train.jsonl", "validation.jsonl", "test.jsonl", "train_chat.jsonl"):
        assert (fresh / name).read_text() == (out / name).read_text(), name
    assert victim not in _solving_workers()


def test_unreachable_cluster_is_one_line_error(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "teriyaki.cli", "dataset", "build", "--domain", "joint_bar_macro", "--n", "12",
           "--validation", "1", "--test", "1", "--out", str(tmp_path / "ds"), "--quiet", "--executor", "ray",
           "--ray-address", f"127.0.0.1:{_free_port()}"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("teriyaki: error: --ray-address 127.0.0.1:") and "cannot connect" in last
