"""A quadruped's legs found from its URDF's kinematic tree alone (no leg mapping file).

:func:`find_legs` reads the URDF's links and joints (the XML: a URDF's tree,
its joint types and its collision geometry, none of which needs a physics
model), and finds:

- the legs: every chain of actuated joints (revolute, continuous, prismatic)
  from the root body out to a link with no actuated joint below it; fixed
  joints anywhere (between the root and the hip, or between the last joint and
  the foot) are part of the rigid bodies they join, as Pinocchio merges them;
- each leg's foot: among the links rigidly attached after the leg's last joint,
  the one named like a foot (``foot``, ``toe``), else one with a contact or
  sphere collision geometry, else a leaf link, the farthest from the last joint
  where several fit; its link name is the gripper frame (Pinocchio keeps a frame
  for every link, fixed-jointed ones too);
- gripwalk's numbering (the paper's Fig. 4): 1 left-front, 2 left-rear,
  3 right-rear, 4 right-front, from the feet's positions about their centre in
  the root body's frame (x forward, y left) with every joint at zero (Pinocchio's
  neutral configuration), or from the hips' (the legs' first joints) when the
  feet do not tell the legs apart.

Supported: four legs of two, three or four joints each (all alike), ending in a
foot. Anything else (one or five joints a leg, three or five legs, a wheel) raises
:class:`~gripwalk.errors.ModelError` with one line naming what was found and
what is allowed.
"""

from __future__ import annotations

import functools
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripwalk.errors import ModelError, read_text
from gripwalk.model.legs import LEG_JOINT_COUNTS, LEG_LABELS, N_LEGS, LegMapping, LegSpec

#: URDF joint types that move a leg (each one degree of freedom).
ACTUATED = ("revolute", "continuous", "prismatic")
#: Link names that say "foot".
FOOT_NAME = re.compile(r"foot|toe", re.IGNORECASE)
#: Distances below this are zero [m] (a foot on a joint's axis, legs side by side).
TOLERANCE = 1e-6


def _counts() -> str:
    """The joints a leg may have, for messages: "2, 3 or 4"."""
    counts = [str(n) for n in LEG_JOINT_COUNTS]
    return ", ".join(counts[:-1]) + " or " + counts[-1]


@dataclass(frozen=True)
class _Joint:
    """One URDF joint: its name, type, parent and child links, origin (4x4, parent
    link frame) and axis (its own frame)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True)
class FoundLeg:
    """A leg as the tree shows it, before numbering.

    Attributes:
        joints: its actuated joints' names, from the body outwards.
        foot: the foot link's name (its gripper frame).
        foot_position: the foot's position in the root body's frame with every
            joint at zero [m] (3,).
        hip_position: the first joint's position in that frame [m] (3,).
    """

    joints: tuple[str, ...]
    foot: str
    foot_position: np.ndarray
    hip_position: np.ndarray


def find_legs(urdf: str | Path) -> LegMapping:
    """The four legs of a quadruped URDF, found from its kinematic tree alone.

    Args:
        urdf: the URDF file.

    Returns:
        A :class:`~gripwalk.model.legs.LegMapping` with the legs in gripwalk's order (1
        left-front, 2 left-rear, 3 right-rear, 4 right-front), each leg's joints
        from the body outwards and its foot link as the gripper frame; its
        ``source`` says "found from the kinematic tree of <file>"; the stance and
        IK choice are the defaults.

    Raises:
        ModelError: the file is missing or not a URDF, or its tree is not four legs
            of two to four joints each ending in a foot (the one-line message names
            what was found and what is allowed).
    """
    path = Path(urdf)
    return _found(str(path), read_text(path, f"robot description {path}", ModelError))


@functools.lru_cache(maxsize=16)
def _found(path: str, text: str) -> LegMapping:
    """:func:`find_legs` of a file's text, kept (a mapping is immutable)."""
    where = f"robot description {path}"
    legs = tree_legs(text, where)
    ordered = number_legs(legs, where)
    specs = tuple(
        LegSpec(number=i, joints=tuple(leg.joints), gripper=leg.foot)
        for i, leg in enumerate(ordered, start=1)
    )
    return LegMapping(
        legs=specs,
        source=f"found from the kinematic tree of {path}",
        urdf=Path(path).name,
        has_stance=False,  # the robot's own: gripwalk.model.sizing
    )


def joint_names(text: str, where: str = "robot description") -> set[str]:
    """The names of a URDF text's joints.

    Raises:
        ModelError: the text is not a URDF's XML.
    """
    return {joint.name for joint in _parse(text, where)[1]}


def tree_legs(text: str, where: str = "robot description") -> list[FoundLeg]:
    """The legs of a URDF's text in the order of the file, each checked to be two to
    four joints ending in a foot, four of them with as many joints each.

    Args:
        text: the URDF's XML.
        where: what the messages name ("robot description FILE").

    Raises:
        ModelError: as :func:`find_legs`.
    """
    links, joints = _parse(text, where)
    below: dict[str, list[_Joint]] = {name: [] for name in links}
    above: dict[str, _Joint] = {}
    for joint in joints:
        for link in (joint.parent, joint.child):
            if link not in links:
                raise ModelError(
                    f"{where}: joint {joint.name} names link {link!r}, which is not in the file"
                )
        if joint.child in above:
            raise ModelError(f"{where}: link {joint.child} is the child of two joints")
        above[joint.child] = joint
        below[joint.parent].append(joint)
    roots = [name for name in links if name not in above]
    if len(roots) != 1:
        raise ModelError(f"{where}: a URDF is one tree with one root link, found roots {roots}")
    for joint in joints:
        if joint.kind not in ACTUATED + ("fixed",):
            raise ModelError(
                f"{where}: joint {joint.name} is {joint.kind}; a leg's joints are "
                f"{', '.join(ACTUATED)} (fixed joints join rigid parts)"
            )
    # every link's pose in the root's frame with the joints at zero, and its chain
    pose = {roots[0]: np.eye(4)}
    chain: dict[str, tuple[_Joint, ...]] = {roots[0]: ()}
    order = [roots[0]]
    for link in order:  # breadth first: parents before children
        for joint in below[link]:
            pose[joint.child] = pose[link] @ joint.origin
            chain[joint.child] = chain[link] + ((joint,) if joint.kind in ACTUATED else ())
            order.append(joint.child)
    if len(order) != len(links):
        lost = sorted(set(links) - set(order))
        raise ModelError(f"{where}: links {', '.join(lost)} are not below the root {roots[0]}")
    moving_below = {name: False for name in links}
    for link in reversed(order):
        for joint in below[link]:
            moving_below[link] |= joint.kind in ACTUATED or moving_below[joint.child]
    ends = [j for j in joints if j.kind in ACTUATED and not moving_below[j.child]]
    legs = []
    for end in ends:
        rigid = _rigid_links(end.child, below)
        foot = _foot(rigid, links, below, pose, pose[end.child][:3, 3])
        joint_frame = pose[end.parent] @ end.origin
        legs.append((chain[end.child], end, foot, joint_frame))
    _check_disjoint(legs, where)
    feet = [foot for _, _, foot, _ in legs]
    if len(legs) != N_LEGS:
        raise ModelError(
            f"{where}: found {len(legs)} leg{'s' if len(legs) != 1 else ''} (chains of actuated "
            f"joints ending in {', '.join(feet) or 'nothing'}); gripwalk supports exactly "
            f"{N_LEGS} legs of {_counts()} joints"
        )
    for _, end, foot, joint_frame in legs:
        _check_foot_moves(end, foot, pose, joint_frame, where)
    counts = [len(leg_chain) for leg_chain, *_ in legs]
    if len(set(counts)) > 1 or counts[0] not in LEG_JOINT_COUNTS:
        shown = "; ".join(f"{foot}: {', '.join(j.name for j in c)}" for c, _, foot, _ in legs)
        kinds = " and ".join(map(str, sorted(set(counts))))
        raise ModelError(
            f"{where}: found {N_LEGS} legs of {kinds} joints ({shown}); gripwalk supports "
            f"four legs of {_counts()} joints each, all alike"
        )
    return [
        FoundLeg(
            joints=tuple(j.name for j in leg_chain),
            foot=foot,
            foot_position=pose[foot][:3, 3].copy(),
            hip_position=(pose[leg_chain[0].parent] @ leg_chain[0].origin)[:3, 3].copy(),
        )
        for leg_chain, _, foot, _ in legs
    ]


def number_legs(legs: list[FoundLeg], where: str = "robot description") -> list[FoundLeg]:
    """Four legs in gripwalk's order: 1 left-front, 2 left-rear, 3 right-rear, 4 right-front.

    The feet's positions about their centre (root body frame, x forward, y left)
    say which legs are left (the two of larger y) and which of each side is in
    front (larger x); where they do not (two feet at the same y or x), the hips'.

    Raises:
        ModelError: neither the feet nor the hips tell the four legs apart.
    """
    for which in ("foot_position", "hip_position"):
        points = np.array([getattr(leg, which)[:2] for leg in legs])
        order = _quadrants(points)
        if order is not None:
            return [legs[i] for i in order]
    shown = ", ".join(
        f"{leg.foot} at ({leg.foot_position[0]:.3g}, {leg.foot_position[1]:.3g})" for leg in legs
    )
    raise ModelError(
        f"{where}: cannot tell the legs apart: {shown} (base frame, x forward, y left); "
        f"gripwalk needs two legs on each side, one ahead of the other "
        f"({', '.join(LEG_LABELS)})"
    )


def _quadrants(points: np.ndarray) -> list[int] | None:
    """Indices of the points that are left-front, left-rear, right-rear, right-front
    about their centre, or None when two of them are not apart."""
    about = points - points.mean(axis=0)
    by_y = np.argsort(-about[:, 1], kind="stable")
    left, right = by_y[:2], by_y[2:]
    if not about[left[1], 1] - about[right[0], 1] > TOLERANCE:
        return None
    out = []
    for side, front_first in ((left, True), (right, False)):
        front, rear = sorted(side, key=lambda i: -about[i, 0])
        if not about[front, 0] - about[rear, 0] > TOLERANCE:
            return None
        out += [int(front), int(rear)] if front_first else [int(rear), int(front)]
    return out


def _rigid_links(link: str, below: dict[str, list[_Joint]]) -> list[str]:
    """``link`` and the links fixed to it (through fixed joints only)."""
    out = [link]
    for name in out:
        out += [j.child for j in below[name] if j.kind == "fixed"]
    return out


def _foot(rigid, links, below, pose, joint_position) -> str:
    """The foot among the rigidly joined links after a leg's last joint."""

    def score(name: str):
        element = links[name]
        contact = any(
            "contact" in (c.get("name") or "").lower() or c.find("geometry/sphere") is not None
            for c in element.findall("collision")
        )
        distance = float(np.linalg.norm(pose[name][:3, 3] - joint_position))
        return (bool(FOOT_NAME.search(name)), contact, not below[name], distance)

    return max(rigid, key=score)


def _check_foot_moves(end: _Joint, foot: str, pose, joint_frame, where: str) -> None:
    """A revolute last joint must move the foot: a foot on its axis is a wheel (a
    continuous joint) or no foot at all."""
    if end.kind == "prismatic":
        return
    offset = pose[foot][:3, 3] - joint_frame[:3, 3]
    axis = joint_frame[:3, :3] @ end.axis
    off_axis = offset - np.dot(offset, axis) * axis
    if np.linalg.norm(off_axis) > TOLERANCE:
        return
    if end.kind == "continuous":
        raise ModelError(
            f"{where}: the leg of {foot} ends in a wheel (continuous joint {end.name} with "
            f"{foot} on its axis); gripwalk supports legs that end in a foot"
        )
    raise ModelError(
        f"{where}: the leg ending at joint {end.name} has no foot: {foot} lies on the joint's "
        "axis; gripwalk needs a foot link after the last joint (named foot or toe, or with a "
        "sphere collision)"
    )


def _check_disjoint(legs, where: str) -> None:
    """No joint in two legs (a leg is one chain from the body to one foot)."""
    feet_of: dict[str, list[str]] = {}
    for leg_chain, _, foot, _ in legs:
        for joint in leg_chain:
            feet_of.setdefault(joint.name, []).append(foot)
    shared = [(name, feet) for name, feet in feet_of.items() if len(feet) > 1]
    if shared:
        name, feet = shared[0]
        raise ModelError(
            f"{where}: joint {name} carries {len(feet)} end links ({', '.join(feet)}); "
            "gripwalk supports legs that are one chain of joints from the body to one foot"
        )


def _parse(text: str, where: str) -> tuple[dict[str, ET.Element], list[_Joint]]:
    """The links (by name) and joints of a URDF's text."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{where}: not a valid URDF ({exc})") from None
    if root.tag != "robot":
        raise ModelError(
            f"{where}: not a valid URDF (its root element is <{root.tag}>, not <robot>)"
        )
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError(f"{where}: a <link> without a name")
        links[name] = link
    joints = []
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        parent, child = joint.find("parent"), joint.find("child")
        if not name or not kind or parent is None or child is None:
            raise ModelError(f"{where}: joint {name!r} needs a name, a type, a parent and a child")
        joints.append(
            _Joint(
                name=name,
                kind=kind,
                parent=parent.get("link", ""),
                child=child.get("link", ""),
                origin=_origin(joint.find("origin"), where, name),
                axis=_axis(joint.find("axis"), where, name),
            )
        )
    return links, joints


def _numbers(element, key: str, default: str, where: str, name: str) -> np.ndarray:
    text = default if element is None else element.get(key, default)
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        values = np.array([])
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise ModelError(f"{where}: joint {name}: {key}={text!r} must be three finite numbers")
    return values


def _origin(element, where: str, name: str) -> np.ndarray:
    """A joint's ``<origin xyz rpy>`` as a 4x4 transform (URDF's fixed-axis roll,
    pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    xyz = _numbers(element, "xyz", "0 0 0", where, name)
    roll, pitch, yaw = _numbers(element, "rpy", "0 0 0", where, name)
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (np.cos, np.sin))
    out = np.eye(4)
    out[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    out[:3, 3] = xyz
    return out


def _axis(element, where: str, name: str) -> np.ndarray:
    """A joint's unit ``<axis xyz>`` (URDF's default: x)."""
    axis = _numbers(element, "xyz", "1 0 0", where, name)
    norm = float(np.linalg.norm(axis))
    return axis / norm if norm > 0 else axis
