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
    # solved by the policy or by ff raced beside it (which wins a task this small as often as not)
    assert lines[0] == {"torch": False} and lines[1]["solved"] and lines[1]["winner"] in ("policy", "race")


def _reference_encode(g, state: int) -> list:
    """The encoder as it was written before it was vectorised: a walk over the state's atoms in Python."""
    from teriyaki.model.relational.graph import ACHIEVED, STATE, UNACHIEVED, VIOLATED, _closure
    from teriyaki.pddl import atom_ids

    code = g.vocab.code_index
    atoms = list(g.static)
    true_closure: dict[str, list] = {p: [] for p in g.fluent_closures}
    for i in atom_ids(state):
        pred, args = g._atom(i)
        colour = ACHIEVED if i in g.goal_pos else VIOLATED if i in g.goal_neg else STATE
        atoms.append((code[(pred, colour)], args))
        if pred in true_closure:
            true_closure[pred].append(args)
    for i, (pred, args) in g.goal_pos.items():
        if not state >> i & 1:
            atoms.append((code[(pred, UNACHIEVED)], args))
    for p, edges in true_closure.items():
        now, goal = _closure(edges) or set(), g._goal_closures[p]
        atoms += [(code[(p + "+", ACHIEVED if e in goal else STATE)], e) for e in now]
        atoms += [(code[(p + "+", UNACHIEVED)], e) for e in goal - now]
    return sorted((c, tuple(a)) for c, a in atoms)


def _atoms_of(graph) -> list:
    rows = [(int(c), ()) for c in graph.nullary]
    for codes, args in graph.atoms.values():
        rows += [(int(c), tuple(int(x) for x in a)) for c, a in zip(codes, args)]
    return sorted(rows)


@pytest.mark.parametrize("domain", DOMAINS)
def test_vectorised_encoding_equals_the_walk(domain: str) -> None:
    """The array encoder gives the same atoms (codes, colours, closures, arguments) as the per-atom walk."""
    task = ipc_task(domain)
    net, _ = load_numpy_relational(DK / f"{domain}.dk")
    graphs = RelationalPlanner(net).graphs(task)
    for s in random_states(task, 12, seed=3):
        assert _atoms_of(graphs.encode(s)) == _reference_encode(graphs, s)


def test_closure_codes_match_the_walk_and_reject_cycles() -> None:
    from teriyaki.model.relational.graph import _closure, _closure_codes

    rng = np.random.default_rng(0)
    for _ in range(50):
        n = int(rng.integers(2, 40))
        edges = {(int(a), int(b)) for a, b in rng.integers(0, n, size=(int(rng.integers(1, 30)), 2)) if a < b}
        if not edges:
            continue
        arr = np.array(sorted(edges), dtype=np.int64)
        want = sorted(a * n + b for a, b in _closure(sorted(edges)))
        assert _closure_codes(arr, n).tolist() == want
    assert _closure_codes(np.array([[0, 1], [1, 2], [2, 0]]), 3).tolist() == []  # a ring: no closure


def test_chain_closure_of_one_successor_relations_matches_the_walk() -> None:
    """Relations where each object has at most one successor (blocksworld's towers) take the chain path: the
    same codes as the walk on random forests of chains, and empty on a chain that runs into a ring."""
    from teriyaki.model.relational.graph import _closure, _closure_codes, _functional

    rng = np.random.default_rng(1)
    for _ in range(50):
        n = int(rng.integers(2, 60))
        order = rng.permutation(n)
        edges = sorted((int(order[i]), int(order[j])) for i in range(n - 1)
                       for j in [int(rng.integers(i + 1, n))] if rng.random() < 0.7)
        if not edges:
            continue
        arr = np.array(edges, dtype=np.int64)
        assert _functional(arr[:, 0])
        assert _closure_codes(arr, n).tolist() == sorted(a * n + b for a, b in _closure(edges))
    rho = np.array([[0, 1], [1, 2], [2, 3], [3, 1]])  # 0 -> 1 -> 2 -> 3 -> 1: a ring entered from outside
    assert _functional(rho[:, 0]) and _closure_codes(rho, 4).tolist() == []


@pytest.mark.parametrize("domain", ["blocksworld", "rovers", "sokoban", "transport"])
def test_compiled_message_layer_equals_numpy(domain: str) -> None:
    """`_mpcore` (C gathers and scatter-max) gives the numpy path's embeddings and scores bit for bit."""
    from teriyaki.model.relational import numpy_net
    from teriyaki.model.relational.graph import collate

    if numpy_net._mpcore is None:
        pytest.skip("the message-layer kernel was not built (no C compiler at install time)")
    task = ipc_task(domain)
    net, _ = load_numpy_relational(DK / f"{domain}.dk")
    graphs = RelationalPlanner(net).graphs(task)
    for s in random_states(task, 6, seed=11):
        actions = task.applicable_actions(s)
        if not actions:
            continue
        b = collate([graphs.encode(s), graphs.encode(task.init)], [graphs.actions(actions), graphs.actions([])])
        out = {}
        for compiled in (False, True):
            net.use_compiled = compiled
            h, ctx = net.embed(b)
            out[compiled] = (h, net.action_scores(b, h, ctx), net.values(b, h, ctx))
        for x, y in zip(out[False], out[True]):
            assert np.array_equal(x, y)


def test_message_kernel_checks_its_indices() -> None:
    from teriyaki.model.relational import numpy_net

    if numpy_net._mpcore is None:
        pytest.skip("the message-layer kernel was not built")
    x = np.empty((2, 4), np.float32)
    table, hw = np.ones((3, 4), np.float32), np.ones((5, 4), np.float32)
    with pytest.raises(IndexError):
        numpy_net._mpcore.gather_relu(x, table, np.array([0, 3]), (hw,), np.array([[0], [1]]), 4)
    with pytest.raises(IndexError):
        numpy_net._mpcore.scatter_max(np.zeros((2, 4), np.float32), x, np.zeros(4, np.float32),
                                      np.array([[0], [2]]), 1, 4)


@pytest.mark.parametrize("domain", ["blocksworld", "childsnack", "spanner"])
def test_choose_is_the_argmax_over_open_successors(domain: str) -> None:
    """`choose` scores every applicable action but applies only as many as it needs: the argmax over the actions
    whose successor is unvisited and not a relaxed dead end (the greedy step as it was written before, which the
    relaxed dead-end test narrows: spanner's random states have successors that walk past a needed spanner)."""
    task = ipc_task(domain)
    net, _ = load_numpy_relational(DK / f"{domain}.dk")
    planner = RelationalPlanner(net)
    graphs = planner.graphs(task)
    h = planner.relaxed_test(task).h
    rng = np.random.default_rng(5)
    dead = 0
    for s in random_states(task, 10, seed=5):
        actions = task.applicable_actions(s)
        successors = [task.apply(s, a) for a in actions]
        visited = {s, *(t for t in successors if rng.random() < 0.6)}
        dead += sum(1 for t in successors if t not in visited and h(t) == float("inf"))
        options = [a for a, t in zip(actions, successors) if t not in visited and h(t) != float("inf")]
        got = planner.choose(graphs, s, visited)
        if not options:
            assert got is None
            continue
        scores = planner.action_scores(graphs, s, options)
        # the argmax, up to ties between symmetric actions (equal scores but for float rounding: a batch of
        # another size may round the last bit otherwise)
        assert got in options and scores[options.index(got)] >= scores.max() - 1e-5
    assert planner.choose(graphs, task.init, {task.init, *(task.apply(task.init, a)
                                                            for a in task.applicable_actions(task.init))}) is None
    planner.relaxed_dead_ends = False  # without the test, the same as before: any unvisited successor
    assert planner.relaxed_test(task) is None
    if domain == "spanner":
        assert dead > 0  # the case the test is for occurred


def test_large_action_sets_group_as_the_loop_does() -> None:
    """The array path for large action sets (over 4,096) gives the loop's groups, positions and rows."""
    task = ipc_task("childsnack", "medium")  # ~3,500 applicable actions a state: call the array path directly
    net, _ = load_numpy_relational(DK / "childsnack.dk")
    graphs = RelationalPlanner(net).graphs(task)
    for s in random_states(task, 5, seed=2):
        actions = task.applicable_actions(s)
        loop, arrays = graphs.actions(actions), graphs._many_actions(actions)
        assert arrays.count == loop.count and list(arrays.by_schema) == list(loop.by_schema)
        for name, (pos, rows) in loop.by_schema.items():
            assert np.array_equal(arrays.by_schema[name][0], pos) and np.array_equal(arrays.by_schema[name][1], rows)
