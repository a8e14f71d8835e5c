"""A robot's own stance and PD gains, where its leg mapping gives none (issue 34).

A quadruped of one's own stands and is driven as its description says, or as its
legs' geometry and inertia allow; never with the paper robot's 8 cm stance and
kp = 3 N m/rad by default. Each value comes with where it came from
(``gripwalk info --urdf`` prints both).

**Stance.** In order:

1. the leg mapping's ``[stance]`` (the paper robot's Section 5.1, Solo12's);
2. the robot's SRDF (example-robot-data's quadrupeds ship one beside their URDF:
   ``<name>.srdf`` there, or in ``../srdf/``), its reference configuration
   ``standing`` (read by ``pinocchio.loadReferenceConfigurations``): the base height
   is the base's height above the feet at that posture, and the feet stand where
   that posture puts them about the centre of mass;
3. the legs' geometry (:func:`geometric_stance`): each foot under its hip fore and
   aft (at the hip's x in the base frame, the foot's y of the URDF's zero posture;
   a leg of two joints, which reaches only its plane, at the point of the plane
   nearest that), and the base at the height where each leg's hip flexion joint
   (the first of two joints, else the second) is :data:`KNEE_REACH` of the leg's
   reach (its links from that joint on, straight) from its foot: a knee bent well
   inside the workspace, with room for the swing's lift.

**Gains** (:func:`rule_gains`): the leg mapping's ``[gains]`` where it gives them
(the paper robot keeps the paper's kp = 3 N m/rad, kd = 0.02 N m s/rad); else a
joint of inertia I (the largest diagonal entry of the legs' joint-space inertia at
the stance, armature included) closed-loop at :data:`BANDWIDTH_HZ` with the damping
ratio :data:`DAMPING_RATIO`: ``kp = I w^2``, ``kd = 2 zeta I w``, ``w = 2 pi f``.
Applied to the paper robot (I = 0.00365 kg m^2), the rule gives kp = 3.6 N m/rad and
kd = 0.16 N m s/rad: 1.2 times its stiffness and 8 times its damping (the paper's
joints are closed-loop at 4.6 Hz and ring, at a damping ratio of 0.096).
Under a gravity whose weight the stance holds only by sagging more than
:data:`GRAVITY_SAG` (:func:`gripwalk.engine.assembly_checks.stance_sag`),
:func:`gripwalk.engine.assembly.build_world` raises kp until it sags that much (kd with it, at
the same damping ratio): Go1 on the Moon gets kp = 330 N m/rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gripwalk.lazy import lazy_module
from gripwalk.model.legs import N_LEGS, NominalStance, hip_flexion

if TYPE_CHECKING:
    from gripwalk.model.robot import Robot

pin = lazy_module("pinocchio")

#: The derived gains' closed-loop bandwidth [Hz] (the paper robot's kp = 3 is 4.4 Hz).
BANDWIDTH_HZ = 5.0
#: The derived gains' damping ratio.
DAMPING_RATIO = 0.7
#: The derived gains hold the stance's weight with at most this sag [rad]: half a
#: millimetre at a 0.2 m leg, well inside a gripper's few millimetres of grasp
#: tolerance (Go1 on the Moon at 0.05 rad of sag misses its footholds by 1-7 cm).
GRAVITY_SAG = 0.0025
#: A leg's hip flexion joint (the first of two, else the second) is this fraction of
#: the leg's reach (its links from that joint on, straight) from its foot at the
#: derived stance.
KNEE_REACH = 0.65
#: The SRDF reference configurations a stance is taken from, in order.
STANDING_NAMES = ("standing", "straight_standing", "half_sitting")


@dataclass(frozen=True)
class Sizing:
    """A robot's stance and gains and where each came from.

    Attributes:
        stance: the nominal stance.
        stance_source: where it came from ("leg mapping ...", "srdf ...", "leg geometry").
        kp, kd: the PD gains [N m/rad], [N m s/rad].
        gains_source: where they came from.
        robot: the robot sized (for :attr:`inertia`, the legs' largest joint inertia
            at the stance [kg m^2]).
    """

    stance: NominalStance
    stance_source: str
    kp: float
    kd: float
    gains_source: str
    robot: Any = field(repr=False, compare=False, default=None)

    @cached_property
    def inertia(self) -> float:
        """The legs' largest joint inertia at the stance [kg m^2], computed when first
        asked for (a robot whose leg file gives its gains needs none to load)."""
        return leg_inertia(self.robot, _stance_q(self.robot, self.stance))


def srdf_path(urdf: str | Path) -> Path | None:
    """The SRDF beside a URDF, in its folder or in ``../srdf/`` (as example-robot-data
    lays them out): ``<stem>.srdf``, else the one whose name begins the URDF's
    (``solo.srdf`` for ``solo12.urdf``, ``hyq.srdf`` for ``hyq_no_sensors.urdf``), the
    longest such; or None."""
    urdf = Path(urdf)
    folders = (urdf.parent, urdf.parent.parent / "srdf")
    for folder in folders:
        if (folder / f"{urdf.stem}.srdf").is_file():
            return folder / f"{urdf.stem}.srdf"
    found = [
        path
        for folder in folders
        if folder.is_dir()
        for path in sorted(folder.glob("*.srdf"))
        if urdf.stem.startswith(path.stem)
    ]
    return max(found, key=lambda path: len(path.stem)) if found else None


def srdf_standing(robot: Robot, srdf: Path) -> tuple[np.ndarray, str] | None:
    """The robot's standing configuration from ``srdf`` (its reference configuration
    named as in :data:`STANDING_NAMES`), and its name; None if it has none that fits
    the model."""
    model = robot.model.copy()
    try:
        pin.loadReferenceConfigurations(model, str(srdf), False)
    except Exception:  # noqa: BLE001 (an SRDF pinocchio cannot read: no stance from it)
        return None
    found = model.referenceConfigurations
    for name in STANDING_NAMES:
        q = found[name] if name in found else None  # noqa: SIM401 (a pinocchio StdMap: no get)
        if q is not None and np.shape(q) == (model.nq,) and np.isfinite(q).all():
            return np.array(q, dtype=float), name
    return None


def _seed_from(robot: Robot, q: np.ndarray) -> None:
    """Seed each leg's numeric IK that has no seed of its mapping's with the leg's
    angles at ``q`` (an SRDF's standing posture: its knee branch)."""
    specs = {spec.number: spec for spec in robot.mapping.legs} if robot.mapping else {}
    for leg in robot.legs:
        spec = specs.get(leg.number)
        if hasattr(leg.ik, "seed") and (spec is None or spec.seed is None):
            leg.ik.seed = np.array(q[leg.q_index], dtype=float)


def stance_from_configuration(robot: Robot, q: np.ndarray) -> NominalStance:
    """The nominal stance of a standing configuration: the base's height above its
    feet (their mean, in the base frame) and the feet's horizontal offsets from the
    centre of mass (base axes)."""
    model = robot.model
    data = model.createData()
    q = np.array(q, dtype=float)
    q[:3] = 0.0
    q[3:7] = (0.0, 0.0, 0.0, 1.0)  # the base level at the origin
    pin.framesForwardKinematics(model, data, q)
    feet = np.array([data.oMf[leg.gripper_frame_id].translation for leg in robot.legs])
    com = pin.centerOfMass(model, data, q)
    offsets = feet[:, :2] - com[:2]
    return NominalStance(
        base_height=float(-feet[:, 2].mean()),
        gripper_distance=float(np.hypot(offsets[:, 0], offsets[:, 1]).mean()),
        gripper_directions_deg=None,
        foot_offsets=tuple((float(x), float(y)) for x, y in offsets),
    )


def geometric_stance(robot: Robot) -> NominalStance:
    """The stance of the legs' geometry (module doc, rule 3), at the URDF's zero
    posture: each foot under its hip's x at its own y, the base at the height that
    puts the leg's hip flexion joint :data:`KNEE_REACH` of the thigh and shank's
    length from the foot (the lowest of the four legs' heights, so that none is stretched)."""
    model = robot.model
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    heights, feet_xy = [], []
    for leg in robot.legs:
        first = data.oMi[leg.joint_ids[0]].translation
        hip = hip_flexion(len(leg.joint_ids))
        chain = [data.oMi[j].translation for j in leg.joint_ids[hip:]]
        second, foot = chain[0], data.oMf[leg.gripper_frame_id].translation
        reach = float(
            sum(np.linalg.norm(b - a) for a, b in zip(chain, chain[1:] + [foot], strict=True))
        )
        xy = np.array([first[0], foot[1]])
        across = float(np.hypot(*(xy - second[:2])))
        span = KNEE_REACH * reach  # the second joint to the foot
        down = math.sqrt(max(span**2 - across**2, (0.25 * span) ** 2))
        heights.append(down - float(second[2]))
        feet_xy.append(xy)
    base_height = float(min(heights))
    stand = np.zeros((N_LEGS, 3))
    stand[:, :2] = feet_xy
    stand[:, 2] = -base_height
    stand = robot.onto_leg_planes(np.zeros(3), stand)
    feet_xy = stand[:, :2]
    com = pin.centerOfMass(model, data, robot.configuration(np.zeros(3), stand))
    offsets = feet_xy - com[:2]
    return NominalStance(
        base_height=base_height,
        gripper_distance=float(np.hypot(offsets[:, 0], offsets[:, 1]).mean()),
        gripper_directions_deg=None,
        foot_offsets=tuple((float(x), float(y)) for x, y in offsets),
    )


def leg_inertia(robot: Robot, q: np.ndarray) -> float:
    """The largest diagonal entry of the legs' joint-space inertia at ``q`` [kg m^2]
    (the joint that moves the most mass: a hip's), the rotors' armature included."""
    model = robot.model
    inertia = pin.crba(model, model.createData(), np.asarray(q, dtype=float))
    diagonal = np.diag(inertia)[robot.joint_v_index]
    return float(diagonal.max())


def rule_gains(inertia: float, kp: float | None = None) -> tuple[float, float]:
    """``(kp, kd)`` of a joint of ``inertia`` [kg m^2] closed-loop at
    :data:`BANDWIDTH_HZ` with :data:`DAMPING_RATIO`; with ``kp`` given (raised for
    gravity), its kd at the same damping ratio."""
    omega = 2.0 * math.pi * BANDWIDTH_HZ
    kp = inertia * omega**2 if kp is None else float(kp)
    return kp, 2.0 * DAMPING_RATIO * math.sqrt(kp * inertia)


def size_robot(robot: Robot) -> Sizing:
    """The robot's stance and gains (module doc), each with its source."""
    mapping = robot.mapping
    urdf = Path(robot.urdf_path)
    q = None  # the stance's configuration, where finding the stance solved it
    if mapping is not None and mapping.has_stance:
        stance, stance_source = mapping.stance, mapping.source
    else:
        stance, q, stance_source = _own_stance(robot, urdf)
    if mapping is not None and mapping.kp is not None:
        return Sizing(stance, stance_source, mapping.kp, mapping.kd, mapping.source, robot)
    inertia = leg_inertia(robot, q if q is not None else _stance_q(robot, stance))
    kp, kd = rule_gains(inertia)
    source = (
        f"rule: the legs' largest joint inertia {inertia:.3g} kg m^2 closed-loop at "
        f"{BANDWIDTH_HZ:g} Hz, damping ratio {DAMPING_RATIO:g}"
    )
    sizing = Sizing(stance, stance_source, float(kp), float(kd), source, robot)
    sizing.__dict__["inertia"] = inertia  # Sizing.inertia's cache: not solved again
    return sizing


def _own_stance(robot: Robot, urdf: Path) -> tuple[NominalStance, np.ndarray, str]:
    """The stance of the robot's SRDF, else of its legs' geometry (module doc), its
    configuration and its source; an SRDF posture that the legs' IK cannot stand on
    (beyond the joints' limits) gives way to the geometry."""
    from gripwalk.errors import UnreachableTargetError

    srdf = srdf_path(urdf)
    standing = srdf_standing(robot, srdf) if srdf is not None else None
    if standing is not None:
        _seed_from(robot, standing[0])
        stance = stance_from_configuration(robot, standing[0])
        try:
            q = _stance_q(robot, stance)
        except UnreachableTargetError:
            pass
        else:
            return stance, q, f"srdf {srdf.name}, reference configuration {standing[1]!r}"
    stance = geometric_stance(robot)
    source = (
        f"leg geometry (feet under the hips, each leg's hip flexion joint {KNEE_REACH:.0%} of "
        f"its reach from its foot)"
    )
    return stance, _stance_q(robot, stance), source


def _stance_q(robot: Robot, stance: NominalStance) -> np.ndarray:
    """The configuration of ``stance`` on flat ground (the base level at its height)."""
    base = np.array([0.0, 0.0, stance.base_height])
    feet = np.zeros((N_LEGS, 3))
    feet[:, :2] = stance.gripper_offsets()
    return robot.configuration(base, robot.onto_leg_planes(base, feet))
