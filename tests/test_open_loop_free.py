"""Free open-loop decoding (the paper's setting) never lets the engine choose or write a token: the mask is
never asked, and every token fed to the model after the problem's prompt is the model's own greedy choice.
The engine only judges each finished action. The same holds with the model's own state notes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PROBLEMS

from teriyaki.domains import resolve_domain
from teriyaki.model.sequence.encoding import StepEncoder, vocabulary
from teriyaki.model.sequence.open_loop import OpenLoopPlanner
from teriyaki.model.sequence.open_loop_notes import OpenLoopNotesPlanner, encode_open_loop_notes
from teriyaki.model.sequence.tokenizer import Tokenizer
from teriyaki.pddl import Task


class _ScriptedModel:
    """A model that writes `script` (the problem's prompt, then a plan): its logits put the maximum on the
    script's next token. It records what it is fed and what it chose, to show who wrote each token."""

    block_size = 1000

    def __init__(self, script: list[int], vocab: int) -> None:
        self.script, self.vocab, self.fed, self.chose = script, vocab, [], []

    def step(self, tokens: list[int], cache: int | None = None):
        self.fed.append(list(tokens))
        position = (cache or 0) + len(tokens)
        logits = np.zeros(self.vocab, dtype=np.float32)
        logits[self.script[position] if position < len(self.script) else 0] = 1.0
        self.chose.append(int(np.argmax(logits)))
        return logits, position


def _task_and_tokenizer() -> tuple[Task, Tokenizer]:
    domain = resolve_domain("joint_bar_macro")
    task = Task.from_files(domain, sorted(PROBLEMS.glob("*.pddl"))[0])
    tok = Tokenizer.build(set(vocabulary(list(domain.actions), list(domain.predicates), set(task.objects)))
                          | {"MACRO"})
    return task, tok


@pytest.mark.parametrize("family", [OpenLoopPlanner, OpenLoopNotesPlanner])
def test_free_decoding_feeds_the_model_only_its_own_tokens(family, monkeypatch: pytest.MonkeyPatch) -> None:
    from teriyaki.model.pairs import Pair
    from teriyaki.model.sequence.open_loop import encode_open_loop
    from teriyaki.planners import PLANNERS

    task, tok = _task_and_tokenizer()
    plan = PLANNERS["bfs"](task).plan
    encode = encode_open_loop_notes if family is OpenLoopNotesPlanner else encode_open_loop
    ((prompt, target),) = encode([Pair("p", task, plan)], tok, "MACRO")
    if family is OpenLoopNotesPlanner:  # a wrong belief in the first note: decoding must keep it, not fix it
        at = target.index(tok.index[":state"]) + 2  # an angle of the first angle_joint atom
        target = target[:at] + [tok.index["angle105"] if target[at] != tok.index["angle105"] else tok.index["angle0"]] \
            + target[at + 1:]
    model = _ScriptedModel(prompt + target, len(tok))

    def no_mask(*_a, **_k):
        raise AssertionError("free decoding asked the engine for applicable actions")

    monkeypatch.setattr(Task, "applicable_actions", no_mask)
    stream = family(model, tok, "MACRO", mask=False, fallback=None).plan(task)
    assert list(stream) == plan and stream.summary.reached_goal and stream.summary.stop_reason == "goal"
    assert model.fed[0] == prompt  # the problem, once: the only tokens the model did not choose
    state_marker = tok.index[":state"]
    for i, chunk in enumerate(model.fed[1:]):
        # the first token of each chunk is what the model chose last; after it only the notes format's
        # ':state' (the one continuation of an action's ')') may follow
        assert chunk[0] == model.chose[i] and all(t == state_marker for t in chunk[1:]), (i, chunk)
    written = [t for chunk in model.fed for t in chunk] + [model.chose[-1]]
    assert written == prompt + target  # notes included: every one of them is the model's own


def test_notes_samples_write_the_state_after_each_action() -> None:
    from teriyaki.model.pairs import Pair
    from teriyaki.planners import PLANNERS

    task, tok = _task_and_tokenizer()
    plan = PLANNERS["bfs"](task).plan
    ((prompt, target),) = encode_open_loop_notes([Pair("p", task, plan)], tok, "MACRO")
    enc = StepEncoder(tok, task, "MACRO")
    state, expected = task.init, []
    for a in plan:
        state = task.apply(state, a)
        expected += enc.action(a) + enc.state(state)
    assert prompt == enc.prompt(task.init) and target == expected + [tok.index["END"]]
    assert tok.decode(target).split().count(":state") == len(plan)
