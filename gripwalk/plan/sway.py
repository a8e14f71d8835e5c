"""A crawl that keeps the centre of mass over its three holding grippers: a sway.

Under the paper's microgravity a gripper holds the whole robot; under a gravity
whose weight the grippers cannot hold (the Moon's on a 13 kg Go1 with a spine
gripper that pulls off at 5.9 N), the crawl of Sec. 3.1 lets go: with the duty ratio
0.75 each swing starts when the last one ends, the robot balances on one diagonal,
and whenever the centre of mass (CoM) is outside the three holding grippers' triangle
one of them must pull it back. The classic statically stable crawl (McGhee and
Frank's, with its four-grip phases) keeps the CoM inside instead:

- **four-grip phases**: each foot down :data:`SWAY_DUTY_RATIO` of the cycle
  (:func:`gripwalk.engine.assembly.build_world` sets it where the scenario keeps the
  paper's 0.75), so the body can cross from one support triangle to the next while
  all four grip;
- **fore and aft**: the base shifted so that the CoM stands over the centroid of the
  four feet at the start (a robot's standing posture may put its feet 3 cm ahead of
  its CoM, Go1's);
- **sideways**: the base sways at the gait's frequency, ``y = -A cos(2 pi (t -
  t_c) / T)`` across the direction of travel, away from the side whose two legs
  swing one after the other (with the sequence 1-3-4-2: the left legs 2 and 1
  around ``t_c``, the right legs 3 and 4 half a period later), with the smallest
  amplitude A that keeps the centre of pressure :data:`MARGIN` of the feet's lateral
  distance inside the holding grippers all along the walk (:func:`best_sway`; a wider
  sway swings the body harder: Go1 on the Moon with the rock's friction uses 0.18 of
  its grip at A = 5 cm, 0.52 at 9 cm, and lets go at 11 cm).

The margin at a time of a swing is the distance of the centre of pressure inside the
triangle of the three holding grippers (along the terrain's z; negative outside).
The centre of pressure is the cart-table model's (Kajita's zero-moment point): the
point where the weight and the body's inertia meet the ground, ``p = c - h (a -
g)_xy / (a - g)_z`` for the CoM ``c`` at height ``h`` above the feet, accelerating at
``a`` under the gravity ``g``. The CoM is taken as the base's position plus its offset
at the stance, its acceleration as the base's (the legs' own motion moves it by
millimetres). Under the Moon's gravity a sway's acceleration moves the centre of
pressure 0.5-0.9 times as far again as the CoM (HyQ: h = 0.57 m, ``h w^2 / g`` =
0.87 at T = 4 s), so that the CoM's own margin asks for twice the sway the robot can
stand: HyQ let go at the 14 cm that it gave, and holds at 11 cm. Without a gravity
(``gravity`` None) the centre of pressure is the CoM. The swayed base path is a chain of
quintics through the crawl's base path plus the sway at :data:`KNOTS_PER_CYCLE`
knots a cycle (exact for the crawl's cubics), at rest at its ends, so the compiled
loop follows it as any path.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gripwalk.errors import ConfigurationError
from gripwalk.lazy import lazy_module
from gripwalk.plan.trajectory import Path, PolynomialSegment

pin = lazy_module("pinocchio")

#: The duty ratio of the swaying crawl (0.15 of each cycle in swing, a four-grip
#: phase of 0.1 of it after each swing).
SWAY_DUTY_RATIO = 0.85
#: The knots a cycle of the swayed base path.
KNOTS_PER_CYCLE = 32
#: The amplitudes :func:`best_sway` tries: this many, from 0 to the feet's smallest
#: lateral distance from the CoM.
AMPLITUDES = 41
#: The margin :func:`best_sway` asks of the centre of pressure, as a fraction of the
#: feet's smallest lateral distance from the CoM (13 mm of Go1's 13 cm): the
#: cart-table model leaves out the legs' swing and the body's rocking on its grips,
#: and with 10 % every quadruped of example-robot-data holds on the Moon (with 5 %, B1
#: sways 3 cm and lets go).
MARGIN = 0.10
#: The margin's samples a swing.
SAMPLES_PER_SWING = 16
#: Legs on the left (1 left-front, 2 left-rear: the paper's Fig. 4).
LEFT = (1, 2)


def sway_centre(gait) -> float:
    """The time [s] of the cycle around which the left legs swing one after the other
    (the middle of their two swings), where the sway leans right.

    Raises:
        ConfigurationError: the gait's sequence does not swing the two legs of a side
            one after the other (1-2-3-4 alternates them): no sway keeps its CoM in.
    """
    sequence, quarter = list(gait.sequence), gait.period / 4.0
    for j in range(4):
        if sequence[j] in LEFT and sequence[(j + 1) % 4] in LEFT:
            return (j * quarter + (j + 1) * quarter + gait.swing_time) / 2.0
    raise ConfigurationError(
        f"sway: the sequence {tuple(sequence)} does not swing the left legs one after the "
        "other; a sway needs one that does (the paper's 1-3-4-2), or sway = 0"
    )


def sway_offset(gait, amplitude: float, times: np.ndarray):
    """The sway's position, velocity and acceleration (N, 3) [m, m/s, m/s^2] at
    ``times`` (N,) [s]: ``-A cos(w (t - t_c))`` across the gait's direction."""
    direction = np.asarray(gait.direction, dtype=float)
    across = np.array([-direction[1], direction[0], 0.0])
    omega = 2.0 * np.pi / gait.period
    phase = omega * (np.asarray(times, dtype=float) - sway_centre(gait))
    y = -amplitude * np.cos(phase)
    v = amplitude * omega * np.sin(phase)
    a = amplitude * omega**2 * np.cos(phase)
    return np.outer(y, across), np.outer(v, across), np.outer(a, across)


def stance_com(robot, plan) -> np.ndarray:
    """The CoM (3,) [m] at the plan's stance."""
    return np.array(pin.centerOfMass(robot.model, robot.model.createData(), plan.stance.q))


def com_offset(robot, plan) -> np.ndarray:
    """The CoM's horizontal offset from the base (2,) [m] at the plan's stance."""
    return stance_com(robot, plan)[:2] - plan.stance.base_position_world[:2]


def forward_shift(robot, plan) -> np.ndarray:
    """The base's horizontal shift (3,) [m] that puts the CoM over the centroid of the
    four feet at the start, along the gait's direction."""
    direction = np.array([*plan.gait.direction, 0.0])
    centroid = plan.footholds_world[0, :, :2].mean(axis=0)
    com = plan.stance.base_position_world[:2] + com_offset(robot, plan)
    return float((centroid - com) @ direction[:2]) * direction


def pressure_margins(
    plan, robot, amplitudes: np.ndarray, shift: np.ndarray, gravity=None
) -> np.ndarray:
    """The walk's smallest margin [m] of the centre of pressure (module doc) for each
    sway amplitude (A,) [m], the base shifted by ``shift`` (3,) [m], under ``gravity``
    (3,) [m/s^2] in the terrain's frame (None, or one that does not press the robot
    onto the ground: the CoM's own margin)."""
    gait = plan.gait
    offset = com_offset(robot, plan)
    times, triangles = [], []
    ends = [np.array([s.t_end for s in plan.swings if s.leg == k]) for k in (1, 2, 3, 4)]
    for swing in plan.swings:
        # the three holding grippers, each at its foothold after its swings ended by then
        for t in np.linspace(swing.t_start, swing.t_end, SAMPLES_PER_SWING):
            holding = [k for k in range(4) if k != swing.leg - 1]
            triangles.append(
                [plan.footholds_world[int(np.sum(ends[k] <= t)), k, :2] for k in holding]
            )
            times.append(t)
    times, triangles = np.array(times), np.array(triangles)  # (M,), (M, 3, 2)
    position, _, acceleration = plan.base.evaluate(times)
    base = position[:, :2] + shift[:2] + offset
    height = com_height(robot, plan)
    out = np.empty(len(amplitudes))
    for i, amplitude in enumerate(amplitudes):
        offset_i, _, swing = sway_offset(gait, float(amplitude), times)
        com = base + offset_i[:, :2]
        if gravity is not None and gravity[2] < 0.0:
            com = centre_of_pressure(com, height, acceleration + swing, gravity)
        out[i] = float(np.min(_inside(com, triangles)))
    return out


def com_height(robot, plan) -> float:
    """The CoM's height [m] above the mean of the four footholds at the start."""
    return float(stance_com(robot, plan)[2] - plan.footholds_world[0, :, 2].mean())


def centre_of_pressure(com: np.ndarray, height: float, acceleration, gravity) -> np.ndarray:
    """The cart-table model's centre of pressure (N, 2) [m] of a CoM at horizontal
    positions ``com`` (N, 2) [m] and ``height`` [m] above the ground, accelerating at
    ``acceleration`` (N, 3) [m/s^2] under ``gravity`` (3,) [m/s^2]: ``c - h (a - g)_xy
    / (a - g)_z``, where the moment of the weight and the inertia about it vanishes."""
    load = np.asarray(acceleration, dtype=float) - np.asarray(gravity, dtype=float)
    return com - height * load[:, :2] / load[:, 2:3]


def best_sway(plan, robot, gravity=None) -> tuple[float, float]:
    """The smallest amplitude [m] of :data:`AMPLITUDES` from 0 to the feet's smallest
    lateral distance from the CoM whose walk keeps the centre of pressure under
    ``gravity`` (:func:`pressure_margins`) :data:`MARGIN` of that distance inside (else
    the one with the largest margin; 0 where none keeps it inside at all, as on a
    slope steep enough), and the walk's smallest margin [m] with it."""
    shift = forward_shift(robot, plan)
    across = np.array([-plan.gait.direction[1], plan.gait.direction[0]])
    com = plan.stance.base_position_world[:2] + com_offset(robot, plan)
    reach = float(np.min(np.abs((plan.footholds_world[0, :, :2] - com) @ across)))
    amplitudes = np.linspace(0.0, reach, AMPLITUDES)
    margins = pressure_margins(plan, robot, amplitudes, shift, gravity)
    enough = np.flatnonzero(margins >= MARGIN * reach)
    best = int(enough[0]) if enough.size else int(np.argmax(margins))
    if margins[best] <= 0.0:  # no sway keeps it in (a slope's weight): none
        best = 0
    return float(amplitudes[best]), float(margins[best])


def swayed(plan, robot, amplitude: float):
    """The walk plan with its base shifted fore and aft (:func:`forward_shift`) and
    swaying by ``amplitude`` [m] (module doc); its stance at the swayed start, its
    footholds and swings the crawl's. ``plan.sway`` records the amplitude."""
    gait = plan.gait
    n = KNOTS_PER_CYCLE * gait.cycles
    knots = np.linspace(0.0, gait.duration, n + 1)
    position, velocity, acceleration = plan.base.evaluate(knots)
    sway = sway_offset(gait, amplitude, knots)
    position = position + sway[0] + forward_shift(robot, plan)
    velocity, acceleration = velocity + sway[1], acceleration + sway[2]
    for end in (0, -1):  # at rest at both ends, as the simulation starts and settles
        velocity[end] = acceleration[end] = 0.0
    base = Path(
        [
            PolynomialSegment.quintic(
                position[i],
                position[i + 1],
                velocity[i],
                velocity[i + 1],
                knots[i],
                knots[i + 1],
                acceleration[i],
                acceleration[i + 1],
            )
            for i in range(n)
        ]
    )
    feet = plan.stance.gripper_positions_world
    stance = dataclasses.replace(
        plan.stance,
        q=robot.configuration(position[0], feet),
        base_position_world=position[0],
    )
    return dataclasses.replace(plan, base=base, stance=stance, sway=float(amplitude))


def _inside(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """The signed distance (M,) [m] of each point (M, 2) inside its triangle (M, 3, 2)
    (the smallest to its three edges' lines; negative outside)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    turn = np.sign(_cross(b - a, c - a))  # counter-clockwise: +1
    out = np.full(points.shape[0], np.inf)
    for p, q in ((a, b), (b, c), (c, a)):
        edge = q - p
        length = np.maximum(np.hypot(edge[:, 0], edge[:, 1]), 1e-12)
        out = np.minimum(out, turn * _cross(edge, points - p) / length)
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
