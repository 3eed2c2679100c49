"""Keeping a wall-clock limit whatever the work is doing: the work runs in a forked child, the parent waits.

Why a process and not only a clock checked in the search loops: a limit checked there is not kept while
the engine parses a 2 MB task, grounds 650,000 actions or builds a heuristic over them, nor inside one
long numpy or torch call, nor by an external planner's translator. A competition kills a planner at its
limit with whatever it has written. So the child does all the work and writes its results atomically as
it goes (PLAN.1, then PLAN.2); the parent kills the child and every process it started just before the
limit, which loses nothing already written. A leaf module: imports nothing of teriyaki.
"""

from __future__ import annotations

import ctypes
import os
import select
import signal
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

_PR_SET_PDEATHSIG = 1
def kill_margin(limit: float) -> float:
    """Seconds before the limit at which the child is killed: room for the kernel to tear down a process of
    several GB and for the parent to report (1 % of the limit, 0.3 to 2 s)."""
    return max(0.3, min(2.0, 0.01 * limit))


@dataclass
class Outcome:
    code: int | None  # the child's exit code; None: killed at the limit
    seconds: float  # since the process started


def process_age() -> float:
    """Seconds since this process started (the interpreter's start-up included), 0.0 where unknown."""
    try:
        with open("/proc/self/stat") as f:
            start_ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return 0.0


def run_within(limit: float | None, work: Callable[[float], int]) -> Outcome:
    """Runs `work(deadline)` (deadline on `time.monotonic()`) and returns its exit code; with a limit it runs
    in a forked child that is killed, with all its descendants, `kill_margin(limit)` before `limit` seconds
    have passed since this process started. Without a limit, or without fork, it runs here."""
    born = time.monotonic() - process_age()
    if limit is None or not hasattr(os, "fork"):
        deadline = float("inf") if limit is None else born + limit - kill_margin(limit)
        return Outcome(work(deadline), time.monotonic() - born)
    deadline = born + limit - kill_margin(limit)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        _child(work, deadline)
    code = _wait(pid, deadline)
    return Outcome(code, time.monotonic() - born)


def _child(work: Callable[[float], int], deadline: float) -> None:
    code = 1
    try:
        _die_with_parent()
        code = work(deadline)
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    except BaseException:  # noqa: BLE001 -- a child must never return into the parent's code
        traceback.print_exc()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def _die_with_parent() -> None:
    """If the parent is killed (a competition's own limit), the child goes too (Linux; elsewhere a no-op)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _wait(pid: int, deadline: float) -> int | None:
    """The child's exit code, or None after killing it (and its descendants) at `deadline`."""
    try:
        fd = os.pidfd_open(pid) if hasattr(os, "pidfd_open") else None
    except OSError:
        fd = None
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return os.waitstatus_to_exitcode(status)
            left = deadline - time.monotonic()
            if left <= 0:
                _kill_tree(pid)
                os.waitpid(pid, 0)
                return None
            if fd is not None:
                select.select([fd], [], [], left)
            else:
                time.sleep(min(left, 0.01))
    except KeyboardInterrupt:
        _kill_tree(pid)
        os.waitpid(pid, 0)
        raise
    finally:
        if fd is not None:
            os.close(fd)


def _kill_tree(pid: int) -> None:
    """SIGKILL `pid` and every process below it (Fast Downward's driver starts a translator and a search)."""
    tree = [pid, *_descendants(pid)]
    for p in tree:
        try:
            os.kill(p, signal.SIGSTOP)  # freeze first, so no one forks while we kill
        except ProcessLookupError:
            pass
    for p in [pid, *_descendants(pid)]:
        try:
            os.kill(p, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for name in entries:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(name))
    out, stack = [], [pid]
    while stack:
        for c in children.get(stack.pop(), []):
            out.append(c)
            stack.append(c)
    return out
