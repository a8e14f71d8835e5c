"""A walk slowed to what its grippers hold: the crawl's period from the robot.

Under the paper's microgravity nothing presses a robot onto the rock: its grippers
alone carry every force that its own motion asks for, the mass times the CoM's
acceleration. A crawl scaled in time keeps its paths and scales its accelerations by
``1 / T^2``, so the paper's T = 4 s that asks 0.06 N of the paper's 1.6 kg robot asks
3.4 N of a 52 kg ANYmal C, 57 % of the paper gripper's 5.9 N pull-off: its grips
ring on their springs and one lets go at t = 3.67 s. The period that a robot's
grippers can carry is found from its plan:

- **the planned pull** (:func:`planned_pull`): ``F = m max_t |c''(t)|``, the CoM ``c``
  at the plan's base position and joint targets (``pinocchio.centerOfMass``), its
  acceleration by central differences at :data:`PULL_SAMPLES` times a cycle, none
  across a knot of the base's or a swing's path (the linear swing's corners, where
  the planned velocity jumps: a difference across one measures the sampling step);
- **the rule** (:func:`slowdown`): where ``F`` is above :data:`PULL_SHARE` (15 %) of
  one grip's pull-off force ``F_p``, the period is lengthened by ``sqrt(F / (share
  F_p))``, so that the slowed walk's planned pull is that share exactly; else it is
  kept.

:func:`gripwalk.engine.assembly.build_world` applies the rule where the scenario leaves
``slowdown`` to gripwalk (None) and the grippers hold the robot's weight by themselves
(the weight under the scenario's gravity at most the pull-off force: the paper's
microgravity); where the weight presses the robot onto the rock, the rock's push and
friction carry the inertia, and the crawl sways instead (:mod:`gripwalk.plan.sway`).
It applies to the walk that gripwalk sizes (a robot whose stance or gains it chose,
:mod:`gripwalk.model.sizing`): never to the paper robot (0.06 N at T = 4 s, 0.9 N at
the paper's T = 1 s, whose leg file gives both) nor to Solo8 and Solo12 (light enough).
A one-line warning gives the period and ``--slowdown 1`` to keep the scenario's; the
run's scenario records the period walked.
"""

from __future__ import annotations

import math

import numpy as np

from gripwalk.lazy import lazy_module

pin = lazy_module("pinocchio")

#: The share of one grip's pull-off force that the planned pull may take. The rest is
#: for the swings' reactions and the body ringing on its grasp springs, which damp it
#: hardly at all (HyQ's 87 kg on the paper gripper's 1000 N/m and 1 N s/m: 1.1 Hz at a
#: damping ratio of 0.003), so that a step of the pull comes back up to twice and an
#: event in phase with the ringing adds to it. With 25 %, HyQ walked at T = 4.9 s, used
#: 0.91 of a grip and overshot its goal; with 15 % every quadruped of
#: example-robot-data holds at Comparison I's and II's periods (peak grip use <= 0.69).
PULL_SHARE = 0.15
#: The samples of the CoM a cycle of the plan.
PULL_SAMPLES = 256


def planned_pull(plan, robot, targets=None) -> float:
    """The largest force [N] that the plan's own motion asks of the robot's grippers
    in all: its mass times the largest acceleration of its CoM along the plan
    (module doc), the base level at the planned position, the legs at the plan's
    joint targets (``targets(times) -> (angles, rates)``, the plan's compiled ones,
    else ``plan.joint_targets``)."""
    times = np.linspace(0.0, plan.duration, PULL_SAMPLES * plan.gait.cycles + 1)
    solved = None if targets is None else targets(times)
    angles = plan.joint_targets(robot, times)[0] if solved is None else solved[0]
    base, _ = plan.base_targets(times)
    model, data = robot.model, robot.model.createData()
    q = pin.neutral(model)
    columns = np.concatenate([np.asarray(leg.q_index) for leg in robot.legs])
    com = np.empty((times.size, 3))
    for i in range(times.size):
        q[:3] = base[i]
        q[columns] = angles[i]
        com[i] = pin.centerOfMass(model, data, q)
    step = times[1] - times[0]
    acceleration = (com[2:] - 2.0 * com[1:-1] + com[:-2]) / step**2
    smooth = np.ones(times.size - 2, dtype=bool)  # the differences within one piece
    for knot in _knots(plan):
        smooth &= ~((times[:-2] < knot) & (knot < times[2:]))
    return float(robot.mass * np.max(np.linalg.norm(acceleration[smooth], axis=1)))


def _knots(plan) -> np.ndarray:
    """The times [s] where the plan's base or a swing's path changes piece."""
    paths = [plan.base, *(swing.path for swing in plan.swings)]
    return np.unique([t for p in paths for t in (*(s.t0 for s in p.segments), p.tf)])


def slowdown(pull: float, pull_off: float) -> float:
    """The factor (>= 1) by which the period is lengthened so that a planned pull of
    ``pull`` [N] is at most :data:`PULL_SHARE` of ``pull_off`` [N] (module doc)."""
    allowed = PULL_SHARE * pull_off
    return math.sqrt(pull / allowed) if pull > allowed else 1.0
