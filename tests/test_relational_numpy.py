"""The relational network's numpy forward pass equals the torch one (scores, values, greedy choices up to ties) with the
committed IPC domain knowledge, and planning with it never imports torch."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_relaxed import DOMAINS, IPC, ipc_task, random_states

from teriyaki.model.relational import RelationalPlanner, load_numpy_relational, load_relational

DK = Path(__file__).resolve().parents[1] / "trained" / "ipc2023"


@pytest.mark.parametrize("domain", DOMAINS)
def test_numpy_scores_and_values_equal_torch(domain: str) -> None:
    task = ipc_task(domain)
    torch_net, _ = load_relational(DK / f"{domain}.dk")
    numpy_net, _ = load_numpy_relational(DK / f"{domain}.dk")
    with_torch, with_numpy = RelationalPlanner(torch_net), RelationalPlanner(numpy_net)
    graphs = with_torch.graphs(task)
    states = [s for s in random_states(task, 12, seed=7) if task.applicable_actions(s)]
    for s in states:
        actions = task.applicable_actions(s)
        a = with_torch.action_scores(graphs, s, actions).numpy()
        b = with_numpy.action_scores(graphs, s, actions)
        # the same choice, up to ties between symmetric actions (equal scores to float rounding)
        assert np.allclose(a, b, atol=1e-4) and a[int(b.argmax())] >= a.max() - 1e-4
    assert np.allclose(with_torch.state_values(graphs, states), with_numpy.state_values(graphs, states), atol=1e-3)


def test_plan_task_never_imports_torch(tmp_path: Path) -> None:
    domain, task = IPC / "ferry" / "domain.pddl", IPC / "ferry" / "testing" / "easy" / "p01.pddl"
    if not task.exists():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    # The work runs in the watchdog's child, so the check runs there too: after plan_task, inside the command.
    code = ("import sys, json; import teriyaki.ipc.plan_task as m; orig = m.plan_task\n"
            "def wrapped(*a, **k):\n    r = orig(*a, **k); print(json.dumps({'torch': 'torch' in sys.modules}));"
            " return r\n"
            "m.plan_task = wrapped\nfrom teriyaki.cli import main; sys.exit(main(sys.argv[1:]))")
    r = subprocess.run([sys.executable, "-c", code, "plan-task", str(DK / "ferry.dk"), str(domain), str(task),
                        str(tmp_path / "plan"), "--time-limit", "60"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(x) for x in r.stdout.splitlines() if x.startswith("{")]
    assert lines[0] == {"torch": False} and lines[1]["solved"] and lines[1]["greedy"]
