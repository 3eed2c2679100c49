"""Executors: the interface a robot stack implements, a simulated world for any domain, and the
simulated articulated object.

A simulated executor keeps the true world state, applies dispatched actions with the shared
simulator, and lets a seeded "human" disturb the world and change the goal at given rates (events per
second of simulated time). Execution uses a simulated clock; planning time is real. For any domain a
disturbance is one random applicable action done by someone else, and a new goal is the original
goal's predicates as they hold after a random walk; the articulated object overrides both with what
a person does to it (turn a joint by hand, ask for another pose).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Protocol

from ..domains.joint_bar import JointBarConfig
from ..pddl import GroundAction, Task
from ..pddl.task import NOT


class Executor(Protocol):
    now: float  # seconds on the executor's clock

    def observe(self) -> int: ...
    def goal(self) -> frozenset[tuple[str, ...]]: ...
    def dispatch(self, action: GroundAction) -> None: ...
    def wait(self, seconds: float) -> None: ...


@dataclass
class Durations:
    """Seconds per action, by action name; `default` for the rest."""

    default: float = 2.0
    by_name: dict[str, float] = field(default_factory=dict)

    def __call__(self, a: GroundAction) -> float:
        return self.by_name.get(a.name, self.default)


class SimulatedWorld:
    def __init__(self, task: Task, goal: frozenset[tuple[str, ...]], rng: random.Random,
                 disturbance_rate: float = 0.0, goal_change_rate: float = 0.0,
                 durations: Durations | None = None) -> None:
        self.task, self.rng = task, rng
        self.state = task.init
        self._goal = goal
        self.disturbance_rate, self.goal_change_rate = disturbance_rate, goal_change_rate
        self.durations = durations or Durations()
        self.now = 0.0
        self.inapplicable_dispatched = 0
        self.disturbances = 0
        self.goal_changes = 0

    def observe(self) -> int:
        return self.state

    def goal(self) -> frozenset[tuple[str, ...]]:
        return self._goal

    def dispatch(self, action: GroundAction) -> None:
        if self.task.is_applicable(self.state, action):
            self.state = self.task.apply(self.state, action)
        else:  # the monitor exists to make this impossible; counted, never hidden
            self.inapplicable_dispatched += 1
        self.wait(self.durations(action))

    def wait(self, seconds: float) -> None:
        """Advance the clock; the human acts meanwhile (Poisson events at the given rates)."""
        for _ in range(self._events(self.disturbance_rate * seconds)):
            if self.disturb():
                self.disturbances += 1
        for _ in range(self._events(self.goal_change_rate * seconds)):
            if self.new_goal():
                self.goal_changes += 1
        self.now += seconds

    def _events(self, mean: float) -> int:
        if mean <= 0:
            return 0
        k, p, limit = 0, 1.0, math.exp(-mean)  # Knuth's Poisson sampler
        while True:
            p *= self.rng.random()
            if p <= limit:
                return k
            k += 1

    def _random_walk(self, state: int, steps: int) -> int:
        for _ in range(steps):
            actions = self.task.applicable_actions(state)
            if not actions:
                break
            state = self.task.apply(state, self.rng.choice(actions))
        return state

    def disturb(self) -> bool:
        """Someone else does one random applicable action. False if nothing could be done."""
        new = self._random_walk(self.state, 1)
        changed, self.state = new != self.state, new
        return changed

    def new_goal(self) -> bool:
        """The goal's predicates as they hold a random walk away (reachable by construction); the atoms it asks to be
        false (`("not", ...)` facts), those of them false there."""
        state = self._random_walk(self.state, 4 * max(1, len(self._goal)))
        goal = walked_goal(self.task, state, self._goal)
        if not goal or goal == self._goal:
            return False
        self._goal = goal
        return True


def walked_goal(task: Task, state: int, goal: frozenset[tuple[str, ...]]) -> frozenset[tuple[str, ...]]:
    """A goal like `goal` that holds in `state`: the atoms of its positive predicates true there, and its negative
    literals whose atoms are false there."""
    predicates = {f[0] for f in goal if f[0] != NOT}
    facts = set(task.facts(state))
    return frozenset({f for f in facts if f[0] in predicates} | {f for f in goal if f[0] == NOT and f[1:] not in facts})


class SimulatedJointBar(SimulatedWorld):
    """The articulated object: a person turns a random joint by hand (1 or 2 angle steps either way,
    whatever the grippers hold) and asks for new random joint angles."""

    def __init__(self, task: Task, goal: frozenset[tuple[str, ...]], rng: random.Random,
                 disturbance_rate: float = 0.0, goal_change_rate: float = 0.0,
                 durations: Durations | None = None, cfg: JointBarConfig | None = None) -> None:
        super().__init__(task, goal, rng, disturbance_rate, goal_change_rate, durations)
        self.cfg = cfg or JointBarConfig()
        self.joints = sorted({a[2] for a in task.atoms if a[0] == "angle_joint"})
        self.angles = self.cfg.angles

    def disturb(self) -> bool:
        joint = self.rng.choice(self.joints)
        facts = self.task.facts(self.state)
        current = next(f for f in facts if f[0] == "angle_joint" and f[2] == joint)
        i = self.angles.index(current[1]) + self.rng.choice((-2, -1, 1, 2))
        new = ("angle_joint", self.angles[i % len(self.angles)], joint)
        self.state = self.task.state_from_facts([f for f in facts if f != current] + [new])
        return True

    def new_goal(self) -> bool:
        pool = self.cfg.sampled_angles
        self._goal = frozenset(("angle_joint", self.rng.choice(pool), j) for j in self.joints)
        return True
