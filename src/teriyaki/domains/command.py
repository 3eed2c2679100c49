"""A problem generator that is a command: the field's generators (AI-Planning/pddl-generators, the IPC's own
scripts) plug in without Python. The template's `{seed}` and `{size}` are filled in per problem; the command
prints one problem on stdout (or writes the file `{out}` names). Every text is read against the domain, so a
generator's bad output is reported on one line naming the command; duplicates (the same objects, initial facts
and goal, whatever the name) are skipped, as the walk generator skips them.
"""

from __future__ import annotations

import hashlib
import shlex
import subprocess
import tempfile
from pathlib import Path

from ..pddl import PDDLError, TeriyakiError, load_domain, load_problem_text
from .family import distinct_texts

COMMAND_TIMEOUT = 60.0  # seconds per problem
MAX_TRIES_PER_TASK = 20


class CommandGenerator:
    """`generate(n, seed)` -> n distinct problem texts from `template` run with seeds seed, seed + 1, ..."""

    def __init__(self, domain_file: str | Path, template: str, sizes: list[str]) -> None:
        if "{seed}" not in template:
            raise TeriyakiError(f"--generator-cmd {template!r}: the template needs {{seed}} (each problem its own)")
        self.domain = load_domain(domain_file)
        self.template, self.sizes = template, sizes

    def generate(self, n: int, seed: int) -> list[str]:
        def draw(k: int, found: int) -> tuple[str, str]:
            text, key = self._run(seed + k, self.sizes[k % len(self.sizes)])
            return key, text

        return distinct_texts(n, draw, MAX_TRIES_PER_TASK, lambda found: (
            f"--generator-cmd {self.template!r}: {MAX_TRIES_PER_TASK} runs in a row printed no new problem after "
            f"{found} of {n}"))

    def _run(self, seed: int, size: str) -> tuple[str, str]:
        """(problem text, canonical key: its objects, initial facts and goal, whatever its name and layout)."""
        with tempfile.TemporaryDirectory() as tmp:
            target = Path(tmp) / "problem.pddl"
            cmd = self.template.format(seed=seed, size=shlex.quote(size), out=shlex.quote(str(target)))
            try:
                done = subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=COMMAND_TIMEOUT)
            except subprocess.TimeoutExpired:
                raise TeriyakiError(f"--generator-cmd: {cmd!r} ran past {COMMAND_TIMEOUT:g} s") from None
            if done.returncode != 0:
                last = (done.stderr.strip().splitlines() or [""])[-1][:200]
                raise TeriyakiError(f"--generator-cmd: {cmd!r} exited {done.returncode}: {last}")
            text = target.read_text() if "{out}" in self.template and target.exists() else done.stdout
        try:
            p = load_problem_text(text, self.domain, f"<{cmd}>")
        except PDDLError as e:
            raise TeriyakiError(f"--generator-cmd: {cmd!r} printed no problem of this domain: {e}") from None
        canonical = (sorted(p.objects.items()), sorted(map(str, p.init)), str(p.goal), sorted(p.functions.items()))
        return text, hashlib.sha256(repr(canonical).encode()).hexdigest()
