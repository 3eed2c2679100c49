"""One live session per web page: SPEM drives a real-time world while the page watches and disturbs it.

The monitor runs in a thread (`spem.run_episode` on a `LiveWorld`); everything it does, and every change
of the world, becomes an event for the page (`send`); the page's commands (turn a joint, set a goal,
change the speed, restart with another planner or mode) arrive through `command`. After an episode
reaches its goal the session waits for the next goal or disturbance and runs the next episode, until
the page goes away (`close`).
"""

from __future__ import annotations

import random
import re
import threading
import time
from collections.abc import Callable

from ..domains import is_joint_bar, resolve_domain
from ..domains.blocksworld import generate as blocksworld_problems
from ..domains.joint_bar import generate_texts
from ..execution.live import LiveWorld, Stopped
from ..execution.simulated import Durations, walked_goal
from ..execution.spem import MODES, run_episode
from ..pddl import Task, TeriyakiError, load_problem_text
from ..pddl.task import NOT
from .registry import Registry, model_tasks

PLANNERS = ("model", "bfs", "gbfs", "ff")
DOMAINS = ("joint_bar_macro", "joint_bar_no_macro", "blocksworld")


class LiveSession:
    """One live page's session: a simulated world, a planner under SPEM (or sense-plan-act) in its own thread, events
    sent to the page as they happen and the page's commands applied to the world."""

    def __init__(self, registry: Registry, send: Callable[[dict], None], domain: str = "joint_bar_macro",
                 planner: str = "model", mode: str = "spem", speed: float = 1.0, seed: int | None = None,
                 action_seconds: float = 1.0, links: int = 4, problem: str | None = None) -> None:
        # `domain`: a built-in, or the name of a model the server was started with (`serve --model NAME=DIR`): its
        # domain, its test tasks (`problem`: one of their names, or a pasted problem's text), its model
        self.model = domain if domain in registry.models else None
        if domain not in DOMAINS and self.model is None:
            raise TeriyakiError(f"domain {domain!r}: the page knows {', '.join(page_domains(registry))}")
        if not 2 <= links <= 12:
            raise TeriyakiError(f"links {links}: 2 to 12")
        self.registry, self.send, self.domain_name, self.links = registry, send, domain, links
        self.rng = random.Random(seed if seed is not None else time.time_ns())
        if self.model is not None:
            text, self.tasks = model_tasks(registry.models[domain])
            self.domain_key, self.domain = registry.domain(text)
        else:
            self.tasks = {}
            self.domain_key, self.domain = domain, resolve_domain(domain)
        self.task_name, self.task = self._load(problem)
        self.joint_bar = is_joint_bar(self.domain)
        self.speed, self.action_seconds = speed, action_seconds
        self.planner_name, self.mode = planner, mode
        self._check_choice(planner, mode)
        self.world = self._new_world(self.task.goal_literals(), self.task.init)
        self._changed = threading.Event()
        self._restart = False
        self._thread: threading.Thread | None = None

    def _load(self, problem: str | None) -> tuple[str, Task]:
        """(name, task) of a listed task's name, a pasted problem's text, or by default the first listed task (a
        model) or a generated one (a built-in)."""
        if problem is None and self.model is not None:
            if not self.tasks:
                raise TeriyakiError(f"model {self.model!r}: its folder lists no tasks; paste a problem")
            problem = next(iter(self.tasks))
        if problem is None:
            name, text = "generated", self._problem_text()
        elif problem in self.tasks:
            name, text = problem, self.tasks[problem]
        elif problem.lstrip().startswith("("):
            name, text = "pasted", problem
        else:
            raise TeriyakiError(f"problem {problem[:40]!r}: not one of the model's tasks "
                                f"({', '.join(list(self.tasks)[:8]) or 'none'}) nor PDDL text")
        return name, Task(self.domain, load_problem_text(text, self.domain, f"live problem ({name})"))

    # ------------------------------------------------------------ the page's view
    def layout(self) -> dict:
        """What the page needs once: the chain of links and joints, the angles, the goal's choices."""
        out: dict = {"type": "layout", "domain": self.domain_name, "planners": list(PLANNERS), "modes": list(MODES),
                     "planner": self.planner_name, "mode": self.mode, "speed": self.speed,
                     "domains": page_domains(self.registry), "model": self.model, "tasks": list(self.tasks),
                     "task": self.task_name}
        if self.joint_bar:
            objects = self.task.objects
            out["links"] = sorted((o for o, t in objects.items() if t == "link"), key=_number)
            out["joints"] = sorted((o for o, t in objects.items() if t == "joint"), key=_number)
            out["grippers"] = sorted(o for o, t in objects.items() if t == "gripper")
            out["angles"] = sorted((o for o, t in objects.items() if t == "angle"), key=_number)
        return out

    def snapshot(self, why: str) -> dict:
        """The world's current state as an event for the page (`why`: what changed it)."""
        world = self.world
        facts = self.task.facts(world.observe())
        goal = world.goal()
        true = set(facts)
        missing = [f for f in goal if (f[1:] in true if f[0] == NOT else f not in true)]
        out = {"type": "state", "why": why, "t": round(world.now, 3), "facts": [_show(f) for f in facts],
               "goal": sorted(_show(f) for f in goal), "missing": sorted(_show(f) for f in missing),
               "executing": str(world.executing) if world.executing is not None else None,
               "disturbances": world.disturbances, "goal_changes": world.goal_changes,
               "inapplicable_dispatched": world.inapplicable_dispatched}
        if self.joint_bar:
            out["angles"] = {f[2]: _number(f[1]) for f in facts if f[0] == "angle_joint"}
            out["grasp"] = {f[1]: f[2] for f in facts if f[0] == "grasp"}
            out["goal_angles"] = {f[2]: _number(f[1]) for f in world.goal() if f[0] == "angle_joint"}
        return out

    # ------------------------------------------------------------ running
    def start(self) -> None:
        """Send the layout and first state, then start the monitor's thread."""
        self.send(self.layout())
        self.send(self.snapshot("start"))
        self._thread = threading.Thread(target=self._loop, name="teriyaki-live", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the world and the monitor's thread (the page went away)."""
        self.world.stop()
        self._changed.set()
        if self._thread is not None:
            self._thread.join(timeout=10)

    @property
    def closed(self) -> bool:
        """Whether the session has stopped, thread included."""
        return self.world.stopped and (self._thread is None or not self._thread.is_alive())

    def _loop(self) -> None:
        try:
            while not self.world.stopped:
                self._changed.clear()
                planner = self._planner()
                self.send({"type": "episode-start", "planner": self.planner_name, "mode": self.mode})
                ep = run_episode(self.task, self.world, planner, self.mode, on_event=self.send)
                self.send({"type": "episode", "success": ep.success, "failure": ep.failure, "replans": ep.replans,
                           "waits": [round(w, 4) for w in ep.waits], "actions": ep.actions,
                           "inapplicable_dispatched": ep.inapplicable_dispatched, "faults": ep.faults})
                self.send(self.snapshot("episode-end"))
                while not self.world.stopped and not self._changed.wait(0.1):
                    pass  # idle at the goal until the person changes something
        except Stopped:
            pass
        except Exception as e:  # noqa: BLE001 (the page hears of it; the server goes on)
            self.send({"type": "error", "message": f"{type(e).__name__}: {e}"})

    def _planner(self):
        if self.planner_name != "model":
            return self.planner_name
        return self.registry.planner(self.domain_key, self.domain, self.model)

    # ------------------------------------------------------------ the page's commands
    def command(self, msg: dict) -> None:
        """Apply one command from the page (move a joint or block, change the goal, pause, speed, ...)."""
        cmd = msg.get("cmd")
        if cmd == "set-angle" and self.joint_bar:
            joint, angle = str(msg["joint"]), f"angle{int(msg['angle']) % 360}"
            if joint not in self.task.objects or angle not in self.task.objects:
                raise TeriyakiError(f"set-angle: unknown joint {joint} or angle {angle}")
            old = [f for f in self.task.facts(self.world.observe()) if f[0] == "angle_joint" and f[2] == joint]
            self.world.set_facts(old, [("angle_joint", angle, joint)])
        elif cmd == "goal" and self.joint_bar:
            angles = {str(j): f"angle{int(a) % 360}" for j, a in dict(msg["angles"]).items()}
            if not set(angles) <= set(self.layout()["joints"]):
                raise TeriyakiError(f"goal: unknown joints {sorted(set(angles) - set(self.layout()['joints']))}")
            self.world.set_goal(frozenset(("angle_joint", a, j) for j, a in angles.items()))
        elif cmd == "random-goal":
            self.world.set_goal(self._random_goal())
        elif cmd == "disturb":
            self._random_disturbance()
        elif cmd == "speed":
            self.world.speed = self.speed = max(0.05, min(50.0, float(msg["value"])))
        elif cmd == "problem":  # another of the model's tasks, or a pasted problem: a new world, the monitor anew
            self.task_name, self.task = self._load(str(msg.get("name") or msg.get("text") or ""))
            self.close()
            self.world = self._new_world(self.task.goal_literals(), self.task.init)
            self.start()
            return
        elif cmd == "restart":
            planner, mode = str(msg.get("planner", self.planner_name)), str(msg.get("mode", self.mode))
            self._check_choice(planner, mode)
            self.close()
            self.planner_name, self.mode = planner, mode
            self.world = self._new_world(self.world.goal(), self.world.observe())
            self.start()
            return
        else:
            raise TeriyakiError(f"unknown command {cmd!r}")
        self._changed.set()
        self.send(self.snapshot(cmd))

    # ------------------------------------------------------------ helpers
    def _new_world(self, goal: frozenset, state: int) -> LiveWorld:
        world = LiveWorld(self.task, goal, lambda why: self.send(self.snapshot(why)),
                          Durations(default=self.action_seconds), self.speed)
        world.state = state
        return world

    def _check_choice(self, planner: str, mode: str) -> None:
        if planner not in PLANNERS or mode not in MODES:
            raise TeriyakiError(f"planner {planner!r} / mode {mode!r}: choose from {PLANNERS} / {MODES}")

    def _problem_text(self) -> str:
        seed = self.rng.randrange(10**6)
        if is_joint_bar(self.domain):  # other than 4 links, the relational model plans (the router picks it)
            return generate_texts(1, seed, links=self.links)[0]
        return blocksworld_problems(1, seed, min_blocks=5, max_blocks=7)[0]

    def _random_goal(self) -> frozenset:
        """The goal's predicates as they hold some random actions away (reachable by construction)."""
        if self.joint_bar:
            joints = self.layout()["joints"]
            pool = [a for a in self.layout()["angles"] if _number(a) >= 270 or _number(a) == 0]  # [-90, 0] deg
            return frozenset(("angle_joint", self.rng.choice(pool), j) for j in joints)
        state = self.world.observe()
        for _ in range(12):
            actions = self.task.applicable_actions(state)
            state = self.task.apply(state, self.rng.choice(actions)) if actions else state
        return walked_goal(self.task, state, self.world.goal()) or self.world.goal()

    def _random_disturbance(self) -> None:
        state = self.world.observe()
        actions = self.task.applicable_actions(state)
        if actions:
            after = self.task.apply(state, self.rng.choice(actions))
            self.world.set_facts([f for f in self.task.facts(state) if f not in set(self.task.facts(after))],
                                 [f for f in self.task.facts(after) if f not in set(self.task.facts(state))])


def _number(name: str) -> int:
    m = re.search(r"(\d+)$", name)
    return int(m.group(1)) if m else 0


def page_domains(registry: Registry) -> list[str]:
    """What the page can show: the built-in domains, then the models the server was started with."""
    return [*DOMAINS, *(name for name in registry.models if name not in DOMAINS)]


def _show(f: tuple[str, ...]) -> str:
    if f[0] == NOT:
        return f"(not {_show(f[1:])})"
    return "(" + " ".join(f) + ")"
