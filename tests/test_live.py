"""The live session behind the web page, without a browser: episodes, disturbances, goals, other sizes."""

from __future__ import annotations

import threading
import time

import pytest

from teriyaki.pddl import TeriyakiError
from teriyaki.serve.live import LiveSession
from teriyaki.serve.registry import Registry


class Events(list):
    def __init__(self) -> None:
        super().__init__()
        self.changed = threading.Condition()

    def __call__(self, event: dict) -> None:
        with self.changed:
            self.append(event)
            self.changed.notify_all()

    def wait_for(self, predicate, seconds: float = 60.0) -> dict:
        deadline = time.time() + seconds
        with self.changed:
            while True:
                hits = [e for e in self if predicate(e)]
                if hits:
                    return hits[-1]
                assert time.time() < deadline, f"no such event in {[e['type'] for e in self][-30:]}"
                self.changed.wait(0.1)


@pytest.mark.parametrize("domain,links", [("joint_bar_macro", 4), ("joint_bar_macro", 6), ("joint_bar_no_macro", 5)])
def test_episode_then_a_disturbance_then_a_goal(domain: str, links: int) -> None:
    events = Events()
    session = LiveSession(Registry(), events, domain=domain, speed=50.0, seed=7, links=links)
    try:
        session.start()
        layout = events.wait_for(lambda e: e["type"] == "layout")
        assert len(layout["links"]) == links and len(layout["joints"]) == links - 1
        first = events.wait_for(lambda e: e["type"] == "episode")
        assert first["success"] and first["inapplicable_dispatched"] == 0
        produced = [e for e in events if e["type"] == "produced"]
        checks = [e for e in events if e["type"] == "check"]
        assert len(checks) == first["actions"] <= len(produced)  # every dispatched action was checked first
        # a person turns a joint: the next episode starts from the new state and reaches the goal again
        angle = (session.snapshot("t")["angles"][layout["joints"][0]] + 90) % 360
        session.command({"cmd": "set-angle", "joint": layout["joints"][0], "angle": angle})
        events.wait_for(lambda e: e["type"] == "state" and e["why"] == "set-angle")
        second = events.wait_for(lambda e: e["type"] == "episode" and e is not first)
        assert second["success"]
        goal = {j: 300 for j in layout["joints"]}
        session.command({"cmd": "goal", "angles": goal})
        events.wait_for(lambda e: e["type"] == "episode" and e is not first and e is not second)
        assert session.snapshot("t")["angles"] == goal
    finally:
        session.close()
    assert session.closed


def test_bad_commands_are_one_line_errors() -> None:
    session = LiveSession(Registry(), Events(), speed=50.0, seed=1)
    with pytest.raises(TeriyakiError, match="unknown joint"):
        session.command({"cmd": "set-angle", "joint": "joint9", "angle": 15})
    with pytest.raises(TeriyakiError, match="unknown command"):
        session.command({"cmd": "fly"})
    with pytest.raises(TeriyakiError, match="planner"):
        LiveSession(Registry(), Events(), planner="oracle")
    with pytest.raises(TeriyakiError, match="domain"):
        LiveSession(Registry(), Events(), domain="chess")
