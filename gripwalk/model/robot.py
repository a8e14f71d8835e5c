"""Loading a robot: a URDF in Pinocchio with a free-flyer root, its legs and grippers.

The URDF is the single source of truth. :func:`load_robot` builds the Pinocchio
model (root joint: free flyer, so ``nq == 7 + n_joints`` and ``nv == 6 + n_joints``),
finds the four legs from a leg mapping (:mod:`gripwalk.model.legs`: a TOML file beside
the URDF, or the naming convention ``leg{i}_joint{1,2,3}`` / ``gripper_{i}`` when the
URDF uses it, or else the legs found in its kinematic tree,
:func:`gripwalk.model.leg_finder.find_legs`; legs numbered as in the paper's Fig. 4),
gives each leg the analytic IK when its layout allows and the numeric one else,
and computes the nominal stance (the paper's, or the one the mapping gives).

Named robots (:data:`ROBOTS`): ``"paper"`` (the default, ``robot_description/``),
``"solo12"`` (example-robot-data's Solo12, feet as grippers) and those registered by
``gripwalk.register("robot", name, urdf)`` (:mod:`gripwalk.registry`).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from gripwalk.errors import ConfigurationError, GripwalkWarning, ModelError, native_stderr
from gripwalk.lazy import lazy_module
from gripwalk.model.frames import frame_id
from gripwalk.model.kinematics import AnalyticLegIK, LegIK
from gripwalk.model.leg_finder import find_legs, joint_names
from gripwalk.model.legs import (
    IK_CHOICES,
    LEG_LABELS,
    PAPER_BASE_HEIGHT,
    PAPER_GRIPPER_DIRECTIONS_DEG,
    PAPER_GRIPPER_DISTANCE,
    LegMapping,
    LegSpec,
    NominalStance,
    convention_mapping,
    find_legs_file,
    read_legs_file,
    solo12_mapping,
    solo12_urdf_path,
)
from gripwalk.model.numeric_ik import NumericLegIK

pin = lazy_module("pinocchio")

N_LEGS = 4
URDF_NAME = "gripwalk_quadruped.urdf"

#: Nominal stance of the paper (Section 5.1): base height above the ground [m]
#: and horizontal distance of each gripper from the projection of the centre
#: of mass [m]; grippers diametrically opposed along the legs' diagonals.
NOMINAL_BASE_HEIGHT = PAPER_BASE_HEIGHT
NOMINAL_GRIPPER_DISTANCE = PAPER_GRIPPER_DISTANCE
NOMINAL_GRIPPER_DIRECTIONS_DEG = PAPER_GRIPPER_DIRECTIONS_DEG


def description_dir() -> Path:
    """The folder holding the robot description (installed package data or source tree)."""
    try:
        folder = resources.files("gripwalk.robot_description")
        path = Path(str(folder))
        if (path / URDF_NAME).is_file():
            return path
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parents[2] / "robot_description"


def default_urdf_path() -> Path:
    """Path of the paper's quadruped URDF."""
    return description_dir() / URDF_NAME


@dataclass(frozen=True)
class Leg:
    """One leg: its joints, where they sit in q and v, and its gripper frame.

    Attributes:
        number: leg number as in the paper's Fig. 4 (1 left-front ... 4 right-front).
        joint_names: the leg's joint names (two to four), from the body outwards.
        joint_ids: their Pinocchio joint ids.
        q_index: indices of the leg's joint angles in the configuration q.
        v_index: indices of the leg's joint velocities in the velocity v.
        gripper_frame: name of the gripper frame.
        gripper_frame_id: its Pinocchio frame id.
        ik: the leg's inverse kinematics (analytic when the layout allows, else numeric).
    """

    number: int
    joint_names: tuple[str, ...]
    joint_ids: tuple[int, ...]
    q_index: np.ndarray
    v_index: np.ndarray
    gripper_frame: str
    gripper_frame_id: int
    ik: LegIK

    @property
    def plane(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The only plane the foot reaches (two joints: ``NumericLegIK.plane``), or None."""
        return self.ik.plane() if hasattr(self.ik, "plane") else None


@dataclass(frozen=True)
class Stance:
    """A standing configuration.

    Attributes:
        q: Pinocchio configuration (nq,).
        gripper_positions_world: (4, 3) gripper positions [m].
        base_position_world: (3,) base position [m].
    """

    q: np.ndarray
    gripper_positions_world: np.ndarray
    base_position_world: np.ndarray


@dataclass
class Robot:
    """A legged robot ready for simulation.

    Attributes:
        model: the Pinocchio model with a free-flyer root.
        data: a Pinocchio data for it.
        legs: the four legs, index 0 is leg 1.
        urdf_path: the URDF it was loaded from.
        name: the model's name.
        nominal: the nominal stance (the leg mapping's, else the robot's own:
            :mod:`gripwalk.model.sizing`).
        mapping: the leg mapping the legs were found with.
        sizing: the stance and PD gains and where each came from
            (:class:`gripwalk.model.sizing.Sizing`; None for a robot built by hand).
    """

    model: pin.Model
    data: pin.Data
    legs: tuple[Leg, ...]
    urdf_path: Path
    name: str = field(default="")
    nominal: NominalStance = field(default_factory=NominalStance)
    mapping: LegMapping | None = None
    sizing: Any = None

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def joint_q_index(self) -> np.ndarray:
        """Indices of all leg joint angles in q, leg by leg (two to four a leg)."""
        return np.concatenate([leg.q_index for leg in self.legs])

    @property
    def joint_v_index(self) -> np.ndarray:
        """Indices of all leg joint velocities in v, leg by leg (two to four a leg)."""
        return np.concatenate([leg.v_index for leg in self.legs])

    @property
    def gripper_frame_ids(self) -> list[int]:
        """Frame ids of the four grippers, in leg order."""
        return [leg.gripper_frame_id for leg in self.legs]

    def gripper_positions(self, q: np.ndarray) -> np.ndarray:
        """Gripper positions in the world frame (4, 3) [m] for configuration q."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.asarray(q, dtype=float))
        return np.array([data.oMf[f].translation for f in self.gripper_frame_ids])

    def configuration(
        self, base_position_world: np.ndarray, gripper_positions_world: np.ndarray
    ) -> np.ndarray:
        """Configuration q with a level base at ``base_position_world`` and the grippers
        at ``gripper_positions_world`` (4, 3), by inverse kinematics."""
        q = pin.neutral(self.model)
        base = np.asarray(base_position_world, dtype=float)
        q[:3] = base
        for leg, target in zip(self.legs, np.asarray(gripper_positions_world), strict=True):
            q[leg.q_index] = leg.ik.inverse(target - base)
        return q

    def onto_leg_planes(
        self, base_position_world: np.ndarray, gripper_positions_world: np.ndarray, ground=None
    ) -> np.ndarray:
        """The gripper positions (4, 3) [m], each of a leg that reaches only a vertical
        plane (Solo8's) moved horizontally to its plane's nearest point, a level base at
        ``base_position_world``; at the height of ``ground(x, y)`` where given, else at
        its own. The other legs' grippers stay."""
        base = np.asarray(base_position_world, dtype=float)
        out = np.array(gripper_positions_world, dtype=float)
        for k, leg in enumerate(self.legs):
            plane = leg.plane
            if plane is None or abs(plane[1][2]) > 1e-9:
                continue
            normal = plane[1][:2] / np.linalg.norm(plane[1][:2])
            off = (out[k, :2] - base[:2] - plane[0][:2]) @ normal
            out[k, :2] -= off * normal
            if ground is not None:
                out[k, 2] = float(ground(out[k, 0], out[k, 1]))
        return out

    def stance(
        self,
        height_fn=None,
        base_xy: tuple[float, float] = (0.0, 0.0),
        base_height: float | None = None,
        gripper_distance: float | None = None,
        iterations: int = 4,
    ) -> Stance:
        """The nominal stance (the paper's Section 5.1, or the leg mapping's) on a terrain.

        The base is level, ``base_height`` above the ground below its centre; the
        grippers lie on the ground around the projection of the whole robot's
        centre of mass: for the paper's robot ``gripper_distance`` from it along
        the diagonals (diametrically opposed); for a mapping with per-leg foot
        offsets, at those offsets (scaled so that their mean length is
        ``gripper_distance``). The centre of mass depends on the legs' posture,
        so the placement is refined by fixed-point iteration. A leg of two joints
        puts its gripper at the point of its plane nearest that place
        (:meth:`onto_leg_planes`).

        Args:
            height_fn: ground height [m] as a function of (x, y) [m], called with
                arrays of points (as :meth:`gripwalk.world.terrain.Terrain.height`); flat
                z = 0 if None.
            base_xy: horizontal position of the base centre [m].
            base_height: base height above the ground [m]; the nominal one if None.
            gripper_distance: horizontal distance of the grippers from the CoM
                projection [m]; the nominal one if None.
            iterations: fixed-point iterations for the CoM projection.
        """
        if base_height is None:
            base_height = self.nominal.base_height
        offsets = self.nominal.gripper_offsets(gripper_distance)
        ground = height_fn if height_fn is not None else (lambda x, y: 0.0)
        base = np.array([base_xy[0], base_xy[1], 0.0])
        base[2] = float(ground(base[0], base[1])) + base_height
        com_xy = base[:2].copy()
        data = self.model.createData()
        for _ in range(max(1, iterations)):
            grippers = np.zeros((N_LEGS, 3))
            grippers[:, :2] = com_xy + offsets
            grippers[:, 2] = ground(grippers[:, 0], grippers[:, 1])
            grippers = self.onto_leg_planes(base, grippers, ground)
            q = self.configuration(base, grippers)
            com = pin.centerOfMass(self.model, data, q)
            com_xy = np.array(com[:2])
        return Stance(q=q, gripper_positions_world=grippers, base_position_world=base)


def mesh_package_dirs(urdf: str | Path) -> list[str]:
    """The folders where a URDF's ``package://NAME/...`` meshes are looked for.

    Every folder above the URDF (a robot package keeps its URDF in a subfolder
    of the folder that holds ``NAME``: example-robot-data's Solo12 four levels
    down), then the folder of the robot packages whose loaders gripwalk knows
    (example-robot-data's ``getModelPath``, when it is installed).
    """
    here = Path(urdf).resolve()
    dirs = [str(p) for p in here.parents]
    try:
        import example_robot_data as erd
    except ImportError:  # pragma: no cover - a dependency, but optional for this
        return dirs
    try:
        # getModelPath finds the folder that holds "robots/"; package:// names its parent
        robots = Path(erd.getModelPath("solo_description/robots/solo12.urdf")).resolve()
    except OSError:  # pragma: no cover - an example-robot-data without Solo12
        return dirs
    return dirs + [str(p) for p in (robots.parent, robots.parent.parent) if str(p) not in dirs]


def load_robot(
    path: str | Path | None = None,
    legs: str | Path | LegMapping | None = None,
    *,
    robot: str | None = None,
    ik: str | None = None,
) -> Robot:
    """Load a quadruped URDF into Pinocchio with a free-flyer root.

    Args:
        path: a URDF file; the named ``robot``'s (the paper's quadruped by default) if None.
        legs: the leg mapping: a TOML file (:mod:`gripwalk.model.legs`) or a
            :class:`~gripwalk.model.legs.LegMapping`; if None, the named robot's, else
            ``<urdf stem>.legs.toml`` or ``legs.toml`` beside the URDF, else the
            naming convention ``leg{i}_joint{1,2,3}`` / ``gripper_{i}`` when the URDF
            has such joints, else the legs found in the URDF's kinematic tree
            (:func:`~gripwalk.model.leg_finder.find_legs`).
        robot: a robot name, one of :data:`ROBOTS` ("paper" if None).
        ik: "auto" (analytic where the leg's layout allows, numeric else),
            "analytic" or "numeric"; the mapping's choice if None.

    Raises:
        ModelError: the file is missing or malformed, or lacks the four legs and
            gripper frames the mapping names (the message names the file, the
            mapping and what is missing), or its tree is not four legs of three
            joints (without a mapping), or the robot name is unknown.
    """
    urdf, mapping = resolve_description(path, legs, robot)
    ik = mapping.ik if ik is None else ik
    if ik not in IK_CHOICES:
        raise ModelError(f"ik must be one of {', '.join(map(repr, IK_CHOICES))}, got {ik!r}")
    if not urdf.is_file():
        raise ModelError(f"robot description {urdf}: no such file")
    model, found = _description(urdf, mapping, ik)
    if np.any(model.friction != 0.0):
        warnings.warn(
            f"robot description {urdf}: its joints' Coulomb friction (<dynamics friction>) "
            "is not modelled; their viscous damping (<dynamics damping>) is",
            UserWarning,
            stacklevel=2,
        )
    robot = Robot(
        model=model,
        data=model.createData(),
        legs=found,
        urdf_path=urdf,
        name=model.name,
        nominal=mapping.stance,
        mapping=mapping,
    )
    from gripwalk.model.sizing import size_robot

    # the robot's own stance and gains where the mapping gives none (gripwalk.model.sizing)
    robot.sizing = size_robot(robot)
    robot.nominal = robot.sizing.stance
    return robot


def _description(urdf: Path, mapping: LegMapping, ik: str) -> tuple[pin.Model, tuple[Leg, ...]]:
    """The Pinocchio model of a URDF (its leg joints' armature set from the mapping)
    and its legs, each call its own copies: they are built once per file content,
    mapping and IK choice (:func:`_parsed`) and copied, so that no two robots share
    anything a caller or a thread could change (the model, the legs' index arrays,
    a numeric IK's Pinocchio data and last answers)."""
    try:
        key = (str(urdf), hashlib.sha256(urdf.read_bytes()).hexdigest(), mapping, ik)
        hash(key)
    except (OSError, TypeError):  # unreadable (the build says why), or an unhashable mapping
        return _build(urdf, mapping, ik)
    model, found = _parsed(*key)
    return pin.Model(model), copy.deepcopy(found)


@functools.lru_cache(maxsize=16)
def _parsed(
    urdf: str, _digest: str, mapping: LegMapping, ik: str
) -> tuple[pin.Model, tuple[Leg, ...]]:
    """:func:`_build` of a URDF whose content has the SHA-256 ``_digest``, kept (never
    handed out: :func:`_description` copies it)."""
    return _build(Path(urdf), mapping, ik)


def _build(urdf: Path, mapping: LegMapping, ik: str) -> tuple[pin.Model, tuple[Leg, ...]]:
    """The Pinocchio model of a URDF with a free-flyer root and its legs (the armature of
    the mapping on the legs' joints).

    Raises:
        ModelError: as :func:`load_robot`.
    """
    model = continuous_as_revolute(_urdf_model(urdf))
    found = tuple(_find_leg(model, spec, urdf, mapping, ik) for spec in mapping.legs)
    _check_no_other_joints(model, found, urdf, mapping)
    if mapping.armature:
        armature = model.armature.copy()
        for leg in found:
            for joint in leg.joint_ids:
                armature[model.joints[joint].idx_v] = mapping.armature
        model.armature = armature
    return model, found


def _urdf_model(urdf: Path) -> pin.Model:
    """Pinocchio's model of a URDF with a free-flyer root, urdfdom's complaints as
    gripwalk's one line (an error) or warnings.

    Raises:
        ModelError: Pinocchio (urdfdom) refuses the file; the message has its reason.
    """
    try:
        # urdfdom's own lines (C++'s stderr) go into the one line of the error
        with native_stderr() as said:
            model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError, OSError) as exc:
        why = [line.split(":", 1)[1].strip() for line in said if line.startswith("Error:")]
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        reason = why[0] if why else first
        raise ModelError(f"robot description {urdf}: not a valid URDF ({reason})") from None
    for line in said:  # a warning of the parser's, as one line of gripwalk's
        warnings.warn(f"robot description {urdf}: {line.strip()}", GripwalkWarning, stacklevel=3)
    return model


#: Pinocchio's joints of a URDF's ``continuous`` joints (an angle as its cosine and
#: sine, nq = 2) and the revolute joint each becomes.
_UNBOUNDED = {
    "JointModelRUBX": lambda joint: pin.JointModelRX(),
    "JointModelRUBY": lambda joint: pin.JointModelRY(),
    "JointModelRUBZ": lambda joint: pin.JointModelRZ(),
    "JointModelRevoluteUnboundedUnaligned": None,  # its axis: _local_axis
}


def _local_axis(model: pin.Model, j: int) -> np.ndarray:
    """Joint ``j``'s axis in its own frame: the angular part of its column of the
    joint's local Jacobian (Pinocchio's Python has no accessor for an unbounded
    unaligned joint's axis)."""
    data = model.createData()
    jacobian = pin.computeJointJacobian(model, data, pin.neutral(model), j)
    return np.array(jacobian[3:, model.joints[j].idx_v])


def continuous_as_revolute(model: pin.Model) -> pin.Model:
    """``model`` with each continuous joint (Pinocchio's unbounded revolute joints,
    whose configuration is the angle's cosine and sine) made a revolute joint about
    the same axis with no limits, its angle one number: the same dynamics, and
    ``nq == 7 + n_joints`` as gripwalk's loop and kernel take it. A model without such
    a joint is returned as it is. Placements, inertias, frames (in their order),
    armature, damping, friction and limits are kept.
    """
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    if not any(kind in _UNBOUNDED for kind in kinds):
        return model
    out = pin.Model()
    out.name = model.name
    out.gravity = model.gravity
    lower, upper = [], []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = joint.shortname()
        make = kind in _UNBOUNDED
        if kind == "JointModelRevoluteUnboundedUnaligned":
            new = pin.JointModelRevoluteUnaligned(_local_axis(model, j))
        else:
            new = _UNBOUNDED[kind](joint) if make else joint
        added = out.addJoint(int(model.parents[j]), new, model.jointPlacements[j], model.names[j])
        out.appendBodyToJoint(added, model.inertias[j], pin.SE3.Identity())
        q = slice(joint.idx_q, joint.idx_q + joint.nq)
        if make:
            lower.append([-np.inf])
            upper.append([np.inf])
        else:
            lower.append(model.lowerPositionLimit[q])
            upper.append(model.upperPositionLimit[q])
    for f in range(1, len(model.frames)):  # frame 0 is the universe, in every model
        out.addFrame(pin.Frame(model.frames[f]), False)  # the inertias are the joints'
    out.lowerPositionLimit = np.concatenate(lower)
    out.upperPositionLimit = np.concatenate(upper)
    for name in ("armature", "damping", "friction", "rotorInertia", "rotorGearRatio"):
        if hasattr(model, name):
            setattr(out, name, getattr(model, name).copy())
    for name in (
        "effortLimit",
        "velocityLimit",
        "lowerEffortLimit",
        "upperEffortLimit",
        "lowerVelocityLimit",
        "upperVelocityLimit",
    ):
        if hasattr(model, name):
            setattr(out, name, getattr(model, name).copy())
    return out


def resolve_description(path, legs, robot) -> tuple[Path, LegMapping]:
    """The URDF and the leg mapping that the arguments of :func:`load_robot` ask for
    (``path`` a URDF file or None, ``legs`` a leg mapping file or None, ``robot`` a
    name of :data:`ROBOTS` or None).

    Raises:
        ModelError: an unknown robot, or files that do not exist.
    """
    from gripwalk import registry

    try:
        made = registry.lookup("robot", "paper" if robot is None else robot)()
    except ConfigurationError as exc:
        raise ModelError(str(exc)) from None
    urdf = Path(path) if path is not None else Path(made[0])
    named = made[1]
    if isinstance(named, (str, Path)):  # a registered robot's leg file
        named = read_legs_file(named)
    if isinstance(legs, LegMapping):
        return urdf, legs
    if legs is not None:
        return urdf, read_legs_file(legs)
    if named is not None:
        return urdf, named
    if not urdf.is_file():
        return urdf, convention_mapping()  # load_robot says the file is missing
    beside = find_legs_file(urdf)
    if beside is not None:
        return urdf, read_legs_file(beside)
    return urdf, _unmapped(urdf)


#: The robots by name (a scenario's ``robot``): a function of no argument returning
#: ``(urdf, legs)``, ``legs`` a :class:`~gripwalk.model.legs.LegMapping`, a leg file or None
#: (the URDF's own: :func:`resolve_description`); one's own are added by
#: ``gripwalk.register("robot", name, ...)`` (:mod:`gripwalk.registry`).
ROBOTS = {
    "paper": lambda: (default_urdf_path(), None),
    "solo12": lambda: (solo12_urdf_path(), solo12_mapping()),
}


def _unmapped(urdf: Path) -> LegMapping:
    """The mapping of a URDF without a mapping file: the naming convention where the
    URDF uses its joint names (or cannot be read as XML: the build then says why), else
    the legs found in its kinematic tree (:func:`~gripwalk.model.leg_finder.find_legs`).

    Raises:
        ModelError: the tree is not four legs of two to four joints; or, for a file that
            Pinocchio refuses too, Pinocchio's (urdfdom's) reason.
    """
    try:
        names = joint_names(urdf.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ModelError):
        return convention_mapping()
    convention = convention_mapping()
    if any(name in names for spec in convention.legs for name in spec.joints):
        return convention
    try:
        return find_legs(urdf)
    except ModelError:
        with warnings.catch_warnings():  # a file Pinocchio refuses: its reason, not the tree's
            warnings.simplefilter("ignore")
            _urdf_model(urdf)
        raise


def _find_leg(model: pin.Model, spec: LegSpec, urdf: Path, mapping: LegMapping, ik: str) -> Leg:
    number, names, gripper = spec.number, spec.joints, spec.gripper
    missing = [name for name in names if not model.existJointName(name)]
    if not model.existFrame(gripper):
        missing.append(f"frame {gripper}")
    if missing:
        if mapping.is_convention:
            where = f"leg {number}"
            hint = " (gripwalk needs joints leg{i}_joint1..3 and frames gripper_1..gripper_4)"
        else:
            where = f"leg {number} ({LEG_LABELS[number - 1]})"
            missing = [m if m.startswith("frame ") else f"joint {m}" for m in missing]
            hint = f" ({'' if mapping.source.startswith('found') else 'named in '}{mapping.source})"
        raise ModelError(
            f"robot description {urdf}: {where} is incomplete, missing " + ", ".join(missing) + hint
        )
    joint_ids = tuple(int(model.getJointId(name)) for name in names)
    for name, jid in zip(names, joint_ids, strict=True):
        if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
            raise ModelError(f"robot description {urdf}: joint {name} is not a 1-dof joint")
    gripper_id = frame_id(model, gripper)
    chain = list(model.supports[model.frames[gripper_id].parentJoint])  # root ... frame's joint
    depth = [chain.index(j) if j in chain else -1 for j in joint_ids]
    if min(depth) < 0 or any(a >= b for a, b in zip(depth[:-1], depth[1:], strict=True)):
        raise ModelError(
            f"robot description {urdf}: leg {number}: joints {', '.join(names)} and frame "
            f"{gripper} ({mapping.source}) are not one chain from the body out to the gripper"
        )
    leg_ik = _make_ik(model, spec, joint_ids, gripper_id, urdf, ik)
    return Leg(
        number=number,
        joint_names=tuple(names),
        joint_ids=joint_ids,
        q_index=np.array([model.joints[j].idx_q for j in joint_ids]),
        v_index=np.array([model.joints[j].idx_v for j in joint_ids]),
        gripper_frame=gripper,
        gripper_frame_id=gripper_id,
        ik=leg_ik,
    )


def _make_ik(model, spec: LegSpec, joint_ids, gripper_id, urdf: Path, ik: str) -> LegIK:
    if ik != "numeric":
        try:
            return AnalyticLegIK.from_model(model, spec.number, joint_ids, gripper_id)
        except ModelError as exc:
            if ik == "analytic":
                raise ModelError(f"robot description {urdf}: {exc}") from None
    return NumericLegIK(model, spec.number, joint_ids, gripper_id, seed=spec.seed)


def _check_no_other_joints(model: pin.Model, legs, urdf: Path, mapping: LegMapping) -> None:
    in_legs = {j for leg in legs for j in leg.joint_ids}
    others = [model.names[j] for j in range(2, model.njoints) if j not in in_legs]
    if others:
        raise ModelError(
            f"robot description {urdf}: joints {', '.join(others)} belong to no leg of "
            f"{mapping.source}; gripwalk controls exactly the legs' joints"
        )
