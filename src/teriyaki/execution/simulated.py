"""Executors: the interface a robot stack implements, and a simulated articulated object.

The simulated executor keeps the true world state, applies dispatched actions with the shared
simulator, and lets a seeded "human" rotate random joints and change the goal at given rates
(events per second of simulated time). Execution uses a simulated clock; planning time is real.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Protocol

from ..domains.joint_bar import JointBarConfig
from ..pddl import GroundAction, Task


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


class SimulatedJointBar:
    def __init__(self, task: Task, goal: frozenset[tuple[str, ...]], rng: random.Random,
                 disturbance_rate: float = 0.0, goal_change_rate: float = 0.0,
                 durations: Durations | None = None, cfg: JointBarConfig | None = None) -> None:
        self.task, self.rng = task, rng
        self.state = task.init
        self._goal = goal
        self.disturbance_rate, self.goal_change_rate = disturbance_rate, goal_change_rate
        self.durations = durations or Durations()
        self.cfg = cfg or JointBarConfig()
        self.now = 0.0
        self.inapplicable_dispatched = 0
        self.disturbances = 0
        self.goal_changes = 0
        self.joints = sorted({a[2] for a in task.atoms if a[0] == "angle_joint"})
        self.angles = self.cfg.angles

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
            self._rotate_random_joint()
        for _ in range(self._events(self.goal_change_rate * seconds)):
            self._new_goal()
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

    def _rotate_random_joint(self) -> None:
        joint = self.rng.choice(self.joints)
        facts = self.task.facts(self.state)
        current = next(f for f in facts if f[0] == "angle_joint" and f[2] == joint)
        i = self.angles.index(current[1]) + self.rng.choice((-2, -1, 1, 2))
        new = ("angle_joint", self.angles[i % len(self.angles)], joint)
        self.state = self.task.state_from_facts([f for f in facts if f != current] + [new])
        self.disturbances += 1

    def _new_goal(self) -> None:
        pool = self.cfg.sampled_angles
        self._goal = frozenset(("angle_joint", self.rng.choice(pool), j) for j in self.joints)
        self.goal_changes += 1
