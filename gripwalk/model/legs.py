"""The leg mapping: which joints form each leg, which frame is its gripper, the stance.

A URDF says nothing about legs. gripwalk reads them from a small mapping,
either a TOML file beside the URDF (``--legs FILE``; found automatically as
``<urdf stem>.legs.toml`` or ``legs.toml`` in the URDF's folder) or, when there is
none, the naming convention of the paper's robot (joints ``leg{i}_joint{1,2,3}``,
gripper frames ``gripper_{i}``). The paper's robot uses the same mechanism
(``robot_description/legs.toml``). The file::

    urdf = "gripwalk_quadruped.urdf"  # optional: the URDF it belongs to (file name)
    ik = "auto"                       # "auto", "analytic" or "numeric"
    armature = 0.0                    # optional: rotor inertia of every leg joint
                                      # [kg m^2] (a URDF cannot carry it; its joints'
                                      # <dynamics damping> is read from the URDF)

    [gains]                           # optional: the PD gains of Eq. (5)
    kp = 3.0                          # [N m/rad]
    kd = 0.02                         # [N m s/rad]

    [stance]                          # optional: the nominal stance
    base_height = 0.08                # base height above the ground [m]
    gripper_distance = 0.19           # gripper distance from the CoM projection [m]
    gripper_directions_deg = [45, 135, 225, 315]
    # or, instead of distance and directions, per-leg horizontal offsets of the
    # grippers from the CoM projection, base axes [m]:
    # foot_offsets = [[0.19, 0.15], [-0.19, 0.15], [-0.19, -0.15], [0.19, -0.15]]

    [[leg]]                           # four tables, in gripwalk's order:
    joints = ["leg1_joint1", "leg1_joint2", "leg1_joint3"]  # body outwards
    gripper = "gripper_1"             # the gripper (contact point) frame
    seed = [0.0, 0.75, -2.0]          # optional: numeric IK initial guess [rad]

Legs are listed in gripwalk's numbering (the paper's Fig. 4): 1 left-front,
2 left-rear, 3 right-rear, 4 right-front. Without ``[stance]`` or ``[gains]``, the
robot's own are derived (:mod:`gripwalk.model.sizing`: its SRDF's standing posture, or its
legs' geometry and inertia). Every mistake raises
:class:`~gripwalk.errors.ModelError` naming the file and the key.
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gripwalk.errors import ConfigurationError, ModelError, read_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

N_LEGS = 4
#: Joints a leg may have: two (hip and knee flexion, feet in the legs' planes: Solo8),
#: three (hip abduction, hip flexion, knee: the paper robot, Go1, ANYmal, Solo12) or
#: four (one more, an ankle: its posture nearest the standing one, numeric_ik).
LEG_JOINT_COUNTS = (2, 3, 4)


def hip_flexion(n_joints: int) -> int:
    """The index (0-based, body outwards) of the hip flexion joint of a leg of
    ``n_joints``: the first of two (no abduction), else the second."""
    return 0 if n_joints == 2 else 1


#: Names of gripwalk's legs 1 to 4 (the paper's Fig. 4).
LEG_LABELS = ("left-front", "left-rear", "right-rear", "right-front")
IK_CHOICES = ("auto", "analytic", "numeric")
CONVENTION = "the naming convention leg{i}_joint1..3 / gripper_{i}"

#: The paper's nominal stance (Section 5.1).
PAPER_BASE_HEIGHT = 0.08
PAPER_GRIPPER_DISTANCE = 0.19
PAPER_GRIPPER_DIRECTIONS_DEG = (45.0, 135.0, 225.0, 315.0)
#: The paper's PD gains (Section 5.1).
PAPER_KP, PAPER_KD = 3.0, 0.02


@dataclass(frozen=True)
class NominalStance:
    """Where a robot stands: base height and the grippers around the CoM projection.

    Either ``gripper_directions_deg`` (the grippers ``gripper_distance`` away
    along these directions, the paper's diagonals) or ``foot_offsets`` (one
    horizontal offset per leg) places the grippers.

    Attributes:
        base_height: base height above the ground [m].
        gripper_distance: gripper distance from the CoM projection [m]; with
            ``foot_offsets``, their mean length.
        gripper_directions_deg: directions of the grippers, counter-clockwise
            from the base's x axis [deg] (4), or None.
        foot_offsets: (4, 2) horizontal gripper offsets from the CoM projection,
            base axes [m], or None.
    """

    base_height: float = PAPER_BASE_HEIGHT
    gripper_distance: float = PAPER_GRIPPER_DISTANCE
    gripper_directions_deg: tuple[float, ...] | None = PAPER_GRIPPER_DIRECTIONS_DEG
    foot_offsets: tuple[tuple[float, float], ...] | None = None

    def gripper_offsets(self, gripper_distance: float | None = None) -> np.ndarray:
        """Horizontal gripper offsets from the CoM projection (4, 2) [m].

        Args:
            gripper_distance: distance from the CoM projection [m]; with foot
                offsets, the offsets are scaled so that their mean length is
                this. The nominal distance if None.
        """
        distance = self.gripper_distance if gripper_distance is None else float(gripper_distance)
        if self.foot_offsets is not None:
            offsets = np.array(self.foot_offsets, dtype=float)
            return offsets * (distance / self.gripper_distance)
        angles = np.radians(np.asarray(self.gripper_directions_deg, dtype=float))
        return distance * np.stack((np.cos(angles), np.sin(angles)), axis=1)


@dataclass(frozen=True)
class LegSpec:
    """One leg of a mapping.

    Attributes:
        number: gripwalk's leg number (1 left-front ... 4 right-front).
        joints: the leg's joint names (two to four: :data:`LEG_JOINT_COUNTS`), from
            the body outwards.
        gripper: the gripper frame's name.
        seed: initial guess of the numeric IK [rad] (one a joint), or None.
    """

    number: int
    joints: tuple[str, ...]
    gripper: str
    seed: tuple[float, ...] | None = None


@dataclass(frozen=True)
class LegMapping:
    """A robot's legs and nominal stance.

    Attributes:
        legs: the four legs, index 0 is leg 1.
        stance: the nominal stance.
        ik: "auto" (analytic where the leg's layout allows, numeric else),
            "analytic" or "numeric".
        source: where the mapping comes from (a file, or the naming convention).
        urdf: the URDF file name the mapping is meant for, or None.
        armature: rotor inertia of every leg joint [kg m^2] (Pinocchio's
            ``model.armature``; a geared servo's reflected rotor inertia).
        has_stance: whether the mapping gives the stance (its ``[stance]``, or the
            paper robot's naming convention); else :mod:`gripwalk.model.sizing` derives it.
        kp, kd: the PD gains of its ``[gains]`` [N m/rad], [N m s/rad], or None
            (:mod:`gripwalk.model.sizing` derives them).
    """

    legs: tuple[LegSpec, ...]
    stance: NominalStance = NominalStance()
    ik: str = "auto"
    source: str = CONVENTION
    urdf: str | None = None
    armature: float = 0.0
    has_stance: bool = True
    kp: float | None = None
    kd: float | None = None

    @property
    def is_convention(self) -> bool:
        """Whether the mapping is the naming convention (no file)."""
        return self.source == CONVENTION


def convention_mapping() -> LegMapping:
    """The paper robot's naming convention: ``leg{i}_joint{1,2,3}`` and ``gripper_{i}``."""
    legs = tuple(
        LegSpec(i, (f"leg{i}_joint1", f"leg{i}_joint2", f"leg{i}_joint3"), f"gripper_{i}")
        for i in range(1, N_LEGS + 1)
    )
    return LegMapping(legs=legs, kp=PAPER_KP, kd=PAPER_KD)


def find_legs_file(urdf: str | Path) -> Path | None:
    """The mapping file beside a URDF: ``<stem>.legs.toml``, or ``legs.toml`` meant for it.

    A ``legs.toml`` whose ``urdf`` key names another file is not used.
    """
    urdf = Path(urdf)
    own = urdf.with_name(urdf.stem + ".legs.toml")
    if own.is_file():
        return own
    shared = urdf.with_name("legs.toml")
    if shared.is_file():
        try:
            meant = _urdf_key(shared.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            return shared  # read_legs_file reports the problem
        if meant is None or meant == urdf.name:
            return shared
    return None


@functools.lru_cache(maxsize=32)
def _urdf_key(text: str) -> Any:
    """The ``urdf`` key of a mapping file's text (None without one), parsed once per
    text (every load of a robot looks at the file beside its URDF)."""
    return tomllib.loads(text).get("urdf")


def read_legs_file(path: str | Path) -> LegMapping:
    """Read a leg mapping TOML file.

    Raises:
        ModelError: missing or unreadable file, bad TOML, or a bad key (the
            message names the file and the key).
    """
    source = f"leg mapping {Path(path)}"
    return parse_legs(read_text(path, source, ModelError), source)


def parse_legs(text: str, source: str = "leg mapping") -> LegMapping:
    """Parse the text of a leg mapping file (``source`` names it in messages).

    A mapping is immutable (frozen, of tuples): the mapping of a text is parsed once
    and kept for the next time (every load of a robot reads its mapping file).
    """
    return _parse_legs(text, source)


@functools.lru_cache(maxsize=32)
def _parse_legs(text: str, source: str) -> LegMapping:
    try:
        values = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: not valid TOML ({exc})") from None
    return mapping_from_dict(values, source)


def mapping_from_dict(values: dict[str, Any], source: str = "leg mapping") -> LegMapping:
    """Build a mapping from the plain values of a mapping file."""

    def fail(message: str) -> ModelError:
        return ModelError(f"{source}: {message}")

    unknown = sorted(set(values) - {"urdf", "ik", "armature", "gains", "stance", "leg"})
    if unknown:
        raise fail(
            f"unknown key {unknown[0]!r}; known keys: urdf, ik, armature, gains, stance, leg"
        )
    urdf = values.get("urdf")
    if urdf is not None and not isinstance(urdf, str):
        raise fail(f"key 'urdf' must be a file name, got {urdf!r}")
    ik = values.get("ik", "auto")
    if ik not in IK_CHOICES:
        raise fail(f"key 'ik' must be one of {', '.join(map(repr, IK_CHOICES))}, got {ik!r}")
    tables = values.get("leg")
    if not isinstance(tables, list) or len(tables) != N_LEGS:
        count = len(tables) if isinstance(tables, list) else 0
        raise fail(
            f"needs exactly {N_LEGS} [[leg]] tables (legs 1 left-front, 2 left-rear, "
            f"3 right-rear, 4 right-front), got {count}"
        )
    legs = tuple(_leg(table, number, fail) for number, table in enumerate(tables, start=1))
    counts = [len(leg.joints) for leg in legs]
    if len(set(counts)) > 1:
        raise fail(
            f"the legs have {', '.join(map(str, counts))} joints; gripwalk's four legs have "
            "as many joints each"
        )
    names = [name for leg in legs for name in leg.joints]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise fail(f"joint {repeated[0]!r} belongs to more than one leg")
    grippers = [leg.gripper for leg in legs]
    if len(set(grippers)) != N_LEGS:
        raise fail(f"the four legs need four different gripper frames, got {grippers}")
    armature = values.get("armature", 0.0)
    if not (_numbers([armature], 1) and armature >= 0):
        raise fail(f"key 'armature' must be a finite number >= 0 [kg m^2], got {armature!r}")
    stance = _stance(values.get("stance", {}), fail)
    kp, kd = _gains(values.get("gains"), fail)
    return LegMapping(
        legs=legs,
        stance=stance,
        ik=ik,
        source=source,
        urdf=urdf,
        armature=float(armature),
        has_stance="stance" in values,
        kp=kp,
        kd=kd,
    )


def _gains(table: Any, fail) -> tuple[float | None, float | None]:
    if table is None:
        return None, None
    if not isinstance(table, dict) or set(table) != {"kp", "kd"}:
        raise fail(f"'gains' must be a table of kp and kd [N m/rad, N m s/rad], got {table!r}")
    for key in ("kp", "kd"):
        if not (_numbers([table[key]], 1) and table[key] >= 0):
            raise fail(f"gains: {key!r} must be a finite number >= 0, got {table[key]!r}")
    return float(table["kp"]), float(table["kd"])


def mapping_toml(mapping: LegMapping) -> str:
    """A mapping as the text of a mapping file (the format above), which
    :func:`parse_legs` reads back to an equal mapping (all but its ``source``).

    Every key with its value: ``urdf`` (when the mapping has one), ``ik``,
    ``armature``, the ``[gains]`` and the ``[stance]`` where it gives them, and the four
    ``[[leg]]`` tables with their ``name`` (the leg's label) and ``seed`` where given.
    The first line is a comment naming ``mapping.source``.
    """
    lines = ["# " + " ".join(mapping.source.splitlines())]
    if mapping.urdf is not None:
        lines.append(f"urdf = {_toml_string(mapping.urdf)}")
    lines += [f"ik = {_toml_string(mapping.ik)}", f"armature = {mapping.armature!r}"]
    if mapping.kp is not None:
        lines += ["", "[gains]", f"kp = {mapping.kp!r}", f"kd = {mapping.kd!r}"]
    stance = mapping.stance
    if mapping.has_stance:
        lines += ["", "[stance]", f"base_height = {stance.base_height!r}"]
        if stance.foot_offsets is not None:
            pairs = ", ".join(f"[{x!r}, {y!r}]" for x, y in stance.foot_offsets)
            lines.append(f"foot_offsets = [{pairs}]")
        else:
            directions = ", ".join(repr(d) for d in stance.gripper_directions_deg)
            lines += [
                f"gripper_distance = {stance.gripper_distance!r}",
                f"gripper_directions_deg = [{directions}]",
            ]
    for leg in mapping.legs:
        lines += [
            "",
            "[[leg]]",
            f"name = {_toml_string(LEG_LABELS[leg.number - 1])}",
            f"joints = [{', '.join(_toml_string(j) for j in leg.joints)}]",
            f"gripper = {_toml_string(leg.gripper)}",
        ]
        if leg.seed is not None:
            lines.append(f"seed = [{', '.join(repr(float(a)) for a in leg.seed)}]")
    return "\n".join(lines) + "\n"


def _toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for char in text:
        if char in '"\\':
            out.append("\\" + char)
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _leg(table: Any, number: int, fail) -> LegSpec:
    where = f"leg {number} ({LEG_LABELS[number - 1]})"
    if not isinstance(table, dict):
        raise fail(f"{where} must be a table, got {table!r}")
    unknown = sorted(set(table) - {"joints", "gripper", "seed", "name"})
    if unknown:
        raise fail(f"{where}: unknown key {unknown[0]!r}; known keys: joints, gripper, seed, name")
    joints = table.get("joints")
    if (
        not isinstance(joints, list)
        or len(joints) not in LEG_JOINT_COUNTS
        or not all(isinstance(j, str) and j for j in joints)
    ):
        raise fail(f"{where}: 'joints' must be two, three or four joint names, got {joints!r}")
    gripper = table.get("gripper")
    if not isinstance(gripper, str) or not gripper:
        raise fail(f"{where}: 'gripper' must be a frame name, got {gripper!r}")
    seed = table.get("seed")
    if seed is not None:
        if not _numbers(seed, len(joints)):
            raise fail(
                f"{where}: 'seed' must be {len(joints)} finite angles [rad] (one a joint), "
                f"got {seed!r}"
            )
        seed = tuple(float(a) for a in seed)
    return LegSpec(number=number, joints=tuple(joints), gripper=gripper, seed=seed)


def _stance(table: Any, fail) -> NominalStance:
    if not isinstance(table, dict):
        raise fail(f"'stance' must be a table, got {table!r}")
    known = {"base_height", "gripper_distance", "gripper_directions_deg", "foot_offsets"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise fail(f"stance: unknown key {unknown[0]!r}; known keys: " + ", ".join(sorted(known)))
    height = table.get("base_height", PAPER_BASE_HEIGHT)
    if not _positive(height):
        raise fail(f"stance: 'base_height' must be a finite number > 0 [m], got {height!r}")
    offsets = table.get("foot_offsets")
    if offsets is not None:
        for key in ("gripper_distance", "gripper_directions_deg"):
            if key in table:
                raise fail(f"stance: give either 'foot_offsets' or {key!r}, not both")
        if (
            not isinstance(offsets, list)
            or len(offsets) != N_LEGS
            or not all(_numbers(o, 2) for o in offsets)
        ):
            raise fail(f"stance: 'foot_offsets' must be {N_LEGS} pairs [x, y] [m], got {offsets!r}")
        pairs = tuple((float(x), float(y)) for x, y in offsets)
        mean = float(np.mean(np.hypot(*np.array(pairs).T)))
        if not mean > 0.0:
            raise fail("stance: 'foot_offsets' must not all be zero")
        return NominalStance(
            base_height=float(height),
            gripper_distance=mean,
            gripper_directions_deg=None,
            foot_offsets=pairs,
        )
    distance = table.get("gripper_distance", PAPER_GRIPPER_DISTANCE)
    if not _positive(distance):
        raise fail(f"stance: 'gripper_distance' must be a finite number > 0 [m], got {distance!r}")
    directions = table.get("gripper_directions_deg", list(PAPER_GRIPPER_DIRECTIONS_DEG))
    if not _numbers(directions, N_LEGS):
        raise fail(
            f"stance: 'gripper_directions_deg' must be {N_LEGS} angles [deg], got {directions!r}"
        )
    return NominalStance(
        base_height=float(height),
        gripper_distance=float(distance),
        gripper_directions_deg=tuple(float(d) for d in directions),
    )


def _numbers(value: Any, count: int) -> bool:
    return (
        isinstance(value, (list, tuple))
        and len(value) == count
        and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
    )


def _positive(value: Any) -> bool:
    return _numbers([value], 1) and value > 0


# --- Solo12 (example-robot-data) ---------------------------------------------------

#: Solo12's mapping (example-robot-data's ``solo12.urdf``), the same format as a file.
#: Feet under the hips (HAA at x = +-0.1946 m; feet at y = +-0.14745 m with the
#: abduction joints at zero) and the base 0.22 m up: the knees bent by about 93 deg,
#: the middle of the legs' workspace (the legs reach 0.32 m). Seeds: the knee
#: branch of example-robot-data's standing posture ``q0``.
SOLO12_LEGS_TOML = """\
urdf = "solo12.urdf"
ik = "auto"

[stance]
base_height = 0.22
foot_offsets = [[0.1946, 0.14745], [-0.1946, 0.14745], [-0.1946, -0.14745], [0.1946, -0.14745]]

[[leg]]
name = "left-front"
joints = ["FL_HAA", "FL_HFE", "FL_KFE"]
gripper = "FL_FOOT"
seed = [0.0, 0.8, -1.6]

[[leg]]
name = "left-rear"
joints = ["HL_HAA", "HL_HFE", "HL_KFE"]
gripper = "HL_FOOT"
seed = [0.0, -0.8, 1.6]

[[leg]]
name = "right-rear"
joints = ["HR_HAA", "HR_HFE", "HR_KFE"]
gripper = "HR_FOOT"
seed = [0.0, -0.8, 1.6]

[[leg]]
name = "right-front"
joints = ["FR_HAA", "FR_HFE", "FR_KFE"]
gripper = "FR_FOOT"
seed = [0.0, 0.8, -1.6]
"""


def solo12_urdf_path() -> Path:
    """Path of Solo12's URDF in example-robot-data.

    Raises:
        ModelError: example-robot-data is not installed or lacks the file.
    """
    try:
        import example_robot_data as erd
        from example_robot_data.robots_loader import Solo12Loader
    except ImportError as exc:
        raise ModelError(f"robot 'solo12' needs example-robot-data ({exc})") from None
    subpath = f"{Solo12Loader.path}/{Solo12Loader.urdf_subpath}/{Solo12Loader.urdf_filename}"
    try:
        path = (Path(erd.getModelPath(subpath)) / subpath).resolve()
    except OSError:
        raise ModelError(f"robot 'solo12': example-robot-data has no {subpath}") from None
    if not path.is_file():
        raise ModelError(f"robot 'solo12': {path}: no such file")
    return path


def solo12_mapping() -> LegMapping:
    """Solo12's leg mapping (gripwalk's legs 1..4 = FL, HL, HR, FR)."""
    return parse_legs(SOLO12_LEGS_TOML, source="leg mapping solo12 (gripwalk.model.legs)")


def check_robot_entry(name: str, entry: Any, source: str = "") -> Any:
    """A robot of one's own (``gripwalk.register("robot", name, entry)``): a URDF path,
    a ``(urdf, legs)`` pair (``legs`` a leg file, a :class:`~gripwalk.model.legs.LegMapping`
    or None) or a function returning one; kept as such a function (files resolved).

    Raises:
        ConfigurationError: another kind of entry, or a file that does not exist (for a
            function: when the robot is loaded, with what the function raised).
    """
    if not callable(entry):
        return _robot_files(name, entry)

    def made():
        try:
            value = entry()
        except Exception as exc:  # a user's code: its error in one line
            raise ConfigurationError(
                f"robot {name!r}: its function raised {type(exc).__name__}: {exc}"
            ) from None
        return _robot_files(name, value)()

    return made


def _robot_files(name: str, entry: Any) -> Any:
    """``entry`` (a URDF path or a ``(urdf, legs)`` pair) checked, as a function of no
    argument returning ``(urdf, legs)`` resolved."""
    import os

    if isinstance(entry, (str, os.PathLike)):
        urdf, legs = entry, None
    elif isinstance(entry, tuple) and len(entry) == 2:
        urdf, legs = entry
    else:
        raise ConfigurationError(
            f"robot {name!r} must be a URDF path, a (urdf, legs) pair or a function "
            f"returning one, got {type(entry).__name__}"
        )
    path = Path(urdf).expanduser().resolve()
    if not path.is_file():
        raise ConfigurationError(f"robot {name!r}: {urdf}: no such URDF file")
    if isinstance(legs, (str, os.PathLike)):
        given, legs = legs, Path(legs).expanduser().resolve()
        if not legs.is_file():
            raise ConfigurationError(f"robot {name!r}: {given}: no such leg file")
    return lambda: (path, legs)
