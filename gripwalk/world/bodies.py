"""Bodies that touch the rock: the base's and the links' contact with the terrain.

The grippers' own contact is the gripper model's (:mod:`gripwalk.world.contact`); this
module pushes every other part of the robot out of the rock. Each collision
geometry of the URDF (Pinocchio's ``GeometryModel``, read through ``coal``) is
sampled by contact spheres fixed to its joint (:func:`contact_spheres`):

- a sphere is itself;
- a capsule is spheres of its radius along its axis, at most a radius apart;
- a cylinder is the capsule inscribed in it (its ends rounded by its radius);
- a box is 26 points (radius 0): its corners, its edges' midpoints, its faces'
  centres;
- a mesh (or convex) is its vertices (at most :data:`MAX_MESH_POINTS`, spread by
  farthest-point sampling), radius 0.

The geometry of the grippers (objects on a gripper's frame) and the samples of a
gripper's own link that lie within ``tip_clearance`` of the gripper point are left
out: standing on the rock is what a gripper does.

**The contact law** (:meth:`BodyContact.forces`), per sphere of centre ``c`` and
radius ``r`` above a ground of height ``h`` and upward unit normal ``n`` at ``c``'s
(x, y): the depth ``d = r - (c_z - h) n_z`` (the distance from the centre to the
tangent plane, less the radius); where ``d > 0`` the contact point ``p = c - r n``
feels

    F_n = max(0, k d - c_d (v_p . n))       (one-sided spring-damper, no pull)
    F_t = -k_t s - c_t v_t,  |F_t| <= mu F_n (Coulomb, clipped: slip)

with ``s`` the tangential displacement of ``p`` from its stick anchor (set where
the contact began) and ``v_t`` the tangential velocity. While ``|F_t| < mu F_n``
the contact sticks (a stiff tangential spring: a body on a slope below the
friction angle stays, with no creep); beyond, it slides and the anchor follows so
that the spring carries exactly ``mu F_n``. This stick-slip (bristle) model is
chosen over a regularised Coulomb law because the latter creeps at any load (its
viscous branch must be soft enough for the explicit step, ``mu F_n / v_s <~ m /
dt``, which at 0.2 ms under Earth gravity makes ``v_s`` about 2 mm/s) and over a
complementarity solver because it needs no iteration per step and keeps the step's
cost independent of the number of contacts. The anchors are the state of the
contact; a stepper commits them after each step (their first stage's values).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gripwalk.errors import ModelError, check_fields
from gripwalk.lazy import lazy_module
from gripwalk.world.friction import coulomb_friction

pin = lazy_module("pinocchio")

#: At most this many vertices of a mesh become contact points.
MAX_MESH_POINTS = 64
#: [m] without a gripper sphere in the URDF, a gripper's own link's samples this close to
#: the gripper point are the gripper's (Solo12's foot, about 1.6 cm, is in its leg mesh).
FOOT_CLEARANCE = 0.02


@dataclass(frozen=True)
class ContactSpheres:
    """Contact spheres fixed to the joints of a model.

    Attributes:
        joints: (n,) the Pinocchio joint each sphere moves with.
        centers: (n, 3) the spheres' centres in their joint's frame [m].
        radii: (n,) their radii [m] (0 for points).
        bodies: (n,) the index of the sphere's body in :attr:`names`.
        names: the bodies' names (the URDF links' collision objects).
    """

    joints: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    bodies: np.ndarray
    names: tuple[str, ...]
    #: per joint used: the joint, and the largest |centre| + radius of its spheres [m]
    reach: dict[int, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.radii.size)

    def world(self, data: pin.Data) -> np.ndarray:
        """The spheres' centres in the world frame (n, 3) [m] at ``data``'s placements."""
        out = np.empty((len(self), 3))
        for joint in np.unique(self.joints).tolist():
            placement = data.oMi[joint]
            rows = self.joints == joint
            out[rows] = self.centers[rows] @ placement.rotation.T + placement.translation
        return out


def sphere_depths(centers: np.ndarray, radii: np.ndarray, terrain) -> tuple[np.ndarray, np.ndarray]:
    """How deep spheres of ``centers`` (m, 3) [m] and ``radii`` (m,) are in the rock
    (m,) [m] (> 0 inside; along the ground's normal under each centre), and those
    normals (m, 3): the depth of :class:`BodyTouch`'s contacts."""
    height, normal = terrain.surface(centers[:, 0], centers[:, 1])
    return radii - (centers[:, 2] - height) * normal[:, 2], normal


def deepest_sphere(spheres: ContactSpheres, model: pin.Model, q: np.ndarray, terrain):
    """``(depth [m], body name)`` of the sphere deepest in the rock at configuration
    ``q`` (depth <= 0: none touches), for the checks before a run."""
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    depth, _ = sphere_depths(spheres.world(data), spheres.radii, terrain)
    i = int(np.argmax(depth))
    return float(depth[i]), spheres.names[int(spheres.bodies[i])]


def _farthest_points(points: np.ndarray, count: int) -> np.ndarray:
    """``count`` of ``points`` (m, 3) spread by farthest-point sampling (deterministic:
    it starts at the point farthest from the centroid)."""
    if len(points) <= count:
        return points
    chosen = [int(np.argmax(np.linalg.norm(points - points.mean(axis=0), axis=1)))]
    distance = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(count - 1):
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(points - points[chosen[-1]], axis=1))
    return points[chosen]


def _samples(geometry, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Local sample centres (m, 3) and radii (m,) of one coal geometry."""
    kind = type(geometry).__name__
    if kind == "Sphere":
        return np.zeros((1, 3)), np.array([geometry.radius])
    if kind in ("Capsule", "Cylinder"):
        radius, half = float(geometry.radius), float(geometry.halfLength)
        if kind == "Cylinder":
            half = max(half - radius, 0.0)  # the inscribed capsule
        count = int(np.ceil(2.0 * half / radius)) + 1 if half > 0.0 else 1
        z = np.linspace(-half, half, count)
        return np.column_stack((np.zeros(count), np.zeros(count), z)), np.full(count, radius)
    if kind == "Box":
        half = np.asarray(geometry.halfSide, dtype=float)
        grid = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)])
        grid = grid[np.any(grid != 0, axis=1)]  # the 26 points of the surface
        return grid * half, np.zeros(len(grid))
    vertices = None
    for getter in ("vertices", "points"):
        if hasattr(geometry, getter):
            try:
                vertices = np.asarray(getattr(geometry, getter)(), dtype=float).reshape(-1, 3)
            except (TypeError, ValueError):
                vertices = None
            if vertices is not None and len(vertices):
                break
    if vertices is None or not len(vertices):
        raise ModelError(
            f"collision geometry {name!r} is a {kind}, which body contact cannot sample "
            "(spheres, capsules, cylinders, boxes and meshes can)"
        )
    points = _farthest_points(vertices, MAX_MESH_POINTS)
    return points, np.zeros(len(points))


def contact_spheres(
    model: pin.Model,
    geometry: pin.GeometryModel,
    gripper_frames: tuple[int, ...] = (),
    tip_clearance: float = 0.0,
) -> ContactSpheres:
    """The contact spheres of a model's collision geometry (module doc).

    Args:
        model: the Pinocchio model the geometry belongs to.
        geometry: its collision ``GeometryModel``.
        gripper_frames: frame ids of the grippers: their geometry is left out, and so
            are the spheres of their joint within ``tip_clearance`` of them.
        tip_clearance: [m] how far from a gripper point its own link's spheres are left
            out (the sphere's surface, not its centre, counts).
    """
    grippers = {int(f) for f in gripper_frames}
    tips: dict[int, list[np.ndarray]] = {}
    for frame_id in grippers:
        frame = model.frames[frame_id]
        tips.setdefault(int(frame.parentJoint), []).append(np.array(frame.placement.translation))
    joints, centers, radii, bodies, names = [], [], [], [], []
    for obj in geometry.geometryObjects:
        if int(obj.parentFrame) in grippers:
            continue
        local, radius = _samples(obj.geometry, obj.name)
        local = local @ np.asarray(obj.placement.rotation).T + obj.placement.translation
        keep = np.ones(len(radius), dtype=bool)
        for tip in tips.get(int(obj.parentJoint), []):
            keep &= np.linalg.norm(local - tip, axis=1) - radius >= tip_clearance
        if not keep.any():
            continue
        names.append(obj.name)
        joints.extend([int(obj.parentJoint)] * int(keep.sum()))
        centers.append(local[keep])
        radii.append(radius[keep])
        bodies.extend([len(names) - 1] * int(keep.sum()))
    if not names:
        empty = np.zeros((0, 3))
        return ContactSpheres(np.zeros(0, int), empty, np.zeros(0), np.zeros(0, int), ())
    joint_array, center_array, radius_array = (
        np.array(joints, dtype=int),
        np.concatenate(centers),
        np.concatenate(radii),
    )
    reach = {
        int(j): float(
            np.max(
                np.linalg.norm(center_array[joint_array == j], axis=1)
                + radius_array[joint_array == j]
            )
        )
        for j in np.unique(joint_array)
    }
    return ContactSpheres(
        joint_array, center_array, radius_array, np.array(bodies, dtype=int), tuple(names), reach
    )


#: robot_spheres' answers by (URDF, its modification time, gripper frames, clearance):
#: reading a robot's collision meshes costs a fifth of a second, a sweep reads them once.
_SPHERES: dict[tuple, ContactSpheres] = {}


def robot_spheres(robot, tip_clearance: float | None = None) -> ContactSpheres:
    """The contact spheres of a :class:`gripwalk.model.robot.Robot`, from its URDF's
    collision geometry; ``tip_clearance`` (default: the radius of the gripper's own
    collision sphere, else the reach of its own mesh, at least :data:`FOOT_CLEARANCE`:
    a foot that is part of its lower leg's mesh, as Solo12's, or a lower leg reaching
    down beside a foot's mesh, as Go2's, is left to the gripper model that way;
    :func:`_gripper_clearance`). Cached per URDF
    file (and its modification time), gripper frames and clearance."""
    urdf = Path(robot.urdf_path)
    try:
        stamp = urdf.stat().st_mtime_ns
    except OSError:
        stamp = None
    key = (str(urdf), stamp, tuple(robot.gripper_frame_ids), tip_clearance, robot.model.nq)
    if stamp is not None and key in _SPHERES:
        return _SPHERES[key]
    spheres = _read_spheres(robot, urdf, tip_clearance)
    if stamp is not None:
        if len(_SPHERES) >= 16:
            _SPHERES.pop(next(iter(_SPHERES)))
        _SPHERES[key] = spheres
    return spheres


def _read_spheres(robot, urdf: Path, tip_clearance: float | None) -> ContactSpheres:
    dirs = [str(folder) for folder in list(urdf.parents)[:6]]  # where package:// may point
    try:
        geometry = pin.buildGeomFromUrdf(robot.model, str(urdf), pin.COLLISION, package_dirs=dirs)
    except (RuntimeError, ValueError) as error:
        raise ModelError(f"robot description {urdf}: its collision geometry: {error}") from None
    frames = tuple(robot.gripper_frame_ids)
    if tip_clearance is None:
        tip_clearance = _gripper_clearance(robot.model, geometry, frames)
    return contact_spheres(robot.model, geometry, frames, tip_clearance)


def _gripper_clearance(model: pin.Model, geometry: pin.GeometryModel, frames) -> float:
    """The default ``tip_clearance`` of :func:`robot_spheres`: the radius of the
    grippers' own collision sphere (Go1's foot); else, for a gripper whose own geometry
    is a mesh (Go2's foot shell, whose lower leg's mesh reaches down beside it), the
    farthest point of that mesh from the gripper point, at least
    :data:`FOOT_CLEARANCE`; else :data:`FOOT_CLEARANCE`."""
    own = [obj for obj in geometry.geometryObjects if int(obj.parentFrame) in frames]
    spheres = [float(obj.geometry.radius) for obj in own if type(obj.geometry).__name__ == "Sphere"]
    if spheres:
        return max(spheres)
    extent = FOOT_CLEARANCE
    for obj in own:
        if type(obj.geometry).__name__ != "BVHModelOBBRSS":  # a mesh
            continue
        local, radius = _samples(obj.geometry, obj.name)
        local = local @ np.asarray(obj.placement.rotation).T + obj.placement.translation
        tip = np.asarray(model.frames[int(obj.parentFrame)].placement.translation)
        extent = max(extent, float(np.max(np.linalg.norm(local - tip, axis=1) + radius)))
    return extent


@dataclass(frozen=True)
class BodyContact:
    """The terrain's push and friction on the robot's bodies (module doc).

    The stick spring and damper have the normal ones' gains (``k_t = k``, ``c_t =
    c_d``).

    Attributes:
        body_stiffness: k, the stiffness of each contact sphere [N/m].
        body_damping: c_d, its damping [N s/m].
        body_friction: mu, the Coulomb friction coefficient (0: frictionless).
    """

    body_stiffness: float = 5.0e4
    body_damping: float = 50.0
    body_friction: float = 0.8

    def __post_init__(self) -> None:
        check_fields(
            self,
            (
                ("body_stiffness", "N/m", True),
                ("body_damping", "N s/m", False),
                ("body_friction", "", False),
            ),
        )

    def forces(
        self,
        points: np.ndarray,
        velocities: np.ndarray,
        depth: np.ndarray,
        normals: np.ndarray,
        anchors: np.ndarray,
        sticking: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The contact forces on touching spheres, and their anchors after this state.

        Args:
            points: (m, 3) the contact points ``p = c - r n`` [m], world frame.
            velocities: (m, 3) their velocities [m/s].
            depth: (m,) how deep each sphere is in the rock [m] (> 0).
            normals: (m, 3) the upward unit normals of the ground there.
            anchors: (m, 3) the stick anchors [m] (ignored where not ``sticking``).
            sticking: (m,) whether each sphere was already in contact (has an anchor).

        Returns:
            ``(forces (m, 3) [N], anchors (m, 3) [m])``: the anchors to keep if this
            state is the step's.
        """
        speed_n = np.einsum("ij,ij->i", velocities, normals)
        push = np.maximum(self.body_stiffness * depth - self.body_damping * speed_n, 0.0)
        if self.body_friction == 0.0:
            return push[:, None] * normals, np.where(sticking[:, None], anchors, points)
        tangential, anchors = coulomb_friction(
            points,
            velocities,
            normals,
            push,
            anchors,
            sticking,
            self.body_stiffness,
            self.body_damping,
            self.body_friction,
        )
        return push[:, None] * normals + tangential, anchors


def own_body_law(law: object) -> bool:
    """Whether a body-contact law's ``forces`` is its own (not
    :meth:`BodyContact.forces`): its outputs are then checked at every call."""
    return not isinstance(law, BodyContact) or type(law).forces is not BodyContact.forces


def wrong_body_forces(value: object, rows: int) -> str | None:
    """What is wrong with a body law's output, which must be a pair ``(forces,
    anchors)`` of finite float arrays of shape (rows, 3) (None: nothing); a non-finite
    value is named by its index in the two flattened one after the other, as the
    native kernel names it."""
    if not isinstance(value, tuple) or len(value) != 2:
        return f"returned {type(value).__name__}, not a pair (forces, anchors)"
    for name, array in zip(("forces", "anchors"), value, strict=True):
        if np.shape(array) != (rows, 3):
            return f"returned {name} of shape {np.shape(array)}, not {(rows, 3)}"
    finite = np.isfinite(np.concatenate([np.ravel(value[0]), np.ravel(value[1])]))
    if not finite.all():
        return f"returned a non-finite value (output {int(np.argmin(finite))})"
    return None


class BodyLawOutputError(Exception):
    """A body law of one's own returned a wrong output (the message says how)."""


class BodyTouch:
    """The body contact of one run: the spheres, their anchors, the per-stage force.

    Args:
        law: the contact law (a :class:`BodyContact`, or any object with its
            ``forces`` method: its outputs are then checked at every call, and a wrong
            one raises :class:`BodyLawOutputError`).
        spheres: the robot's contact spheres.
        terrain: the ground.
    """

    def __init__(self, law: BodyContact, spheres: ContactSpheres, terrain) -> None:
        self.law, self.spheres, self.terrain = law, spheres, terrain
        self.own = own_body_law(law)
        n = len(spheres)
        self.anchors = np.zeros((n, 3))
        self.sticking = np.zeros(n, dtype=bool)
        self.top = terrain.top
        self._joints = sorted(spheres.reach)
        self._rows = {j: np.flatnonzero(spheres.joints == j) for j in self._joints}
        # filled by :meth:`generalised`: the stage's touching spheres, new anchors, force
        self.touching = np.zeros(n, dtype=bool)
        self.new_anchors = self.anchors
        self.total = np.zeros(3)
        self.deepest = 0.0
        self.deepest_sphere = -1

    def generalised(self, model: pin.Model, data: pin.Data, v: np.ndarray) -> np.ndarray | None:
        """The generalised force (nv,) of the body contacts at the state whose joint
        placements and Jacobians ``data`` holds (``computeJointJacobians``) and whose
        velocity is ``v``; None when no body touches. Also sets :attr:`touching`,
        :attr:`new_anchors`, :attr:`total` (the world force on the robot [N]) and
        :attr:`deepest` (the largest depth [m])."""
        sp, top = self.spheres, self.top
        placements = [data.oMi[joint] for joint in self._joints]
        chosen = [
            (joint, placement)
            for joint, placement in zip(self._joints, placements, strict=True)
            if placement.translation[2] - sp.reach[joint] < top
        ]
        self.touching = np.zeros(len(sp), dtype=bool)
        self.total = np.zeros(3)
        self.deepest, self.deepest_sphere = 0.0, -1
        self.new_anchors = self.anchors
        if not chosen:
            return None
        rows = np.concatenate([self._rows[joint] for joint, _ in chosen])
        counts = [self._rows[joint].size for joint, _ in chosen]
        rotation = np.repeat(np.array([p.rotation for _, p in chosen]), counts, axis=0)
        origin = np.repeat(np.array([p.translation for _, p in chosen]), counts, axis=0)
        centers = np.einsum("nij,nj->ni", rotation, sp.centers[rows]) + origin
        radii = sp.radii[rows]
        near = centers[:, 2] - radii < self.terrain.ceiling(centers[:, 0], centers[:, 1])
        if not near.any():
            return None
        rows, centers, radii, origin = rows[near], centers[near], radii[near], origin[near]
        depth, normal = sphere_depths(centers, radii, self.terrain)
        inside = depth > 0.0
        if not inside.any():
            return None
        rows, centers, radii, origin = rows[inside], centers[inside], radii[inside], origin[inside]
        depth, normal = depth[inside], normal[inside]
        points = centers - radii[:, None] * normal
        jacobians = np.empty((rows.size, 3, model.nv))
        for i, (joint, point, o) in enumerate(
            zip(sp.joints[rows].tolist(), points, origin, strict=True)
        ):
            j = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
            jacobians[i] = j[:3] - _skew(point - o) @ j[3:]
        velocities = jacobians @ v
        out = self.law.forces(
            points, velocities, depth, normal, self.anchors[rows], self.sticking[rows]
        )
        if self.own:
            why = wrong_body_forces(out, rows.size)
            if why is not None:
                raise BodyLawOutputError(why)
            out = tuple(np.asarray(a, dtype=np.float64) for a in out)
        forces, anchors = out
        self.touching[rows] = True
        new = self.anchors.copy()
        new[rows] = anchors
        self.new_anchors = new
        self.total = forces.sum(axis=0)
        self.deepest = float(depth.max())
        self.deepest_sphere = int(rows[np.argmax(depth)])
        return np.einsum("nij,ni->j", jacobians, forces)

    def stage(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
        """What the last :meth:`generalised` found, to keep if it was a step's first
        stage: ``(touching spheres, their anchors, the total force [N], the largest
        depth [m], the sphere that deepest or -1)``."""
        return self.touching, self.new_anchors, self.total, self.deepest, self.deepest_sphere

    def commit(self, touching: np.ndarray, anchors: np.ndarray) -> None:
        """Keep a step's contact state: its touching spheres and their anchors."""
        self.sticking = touching
        self.anchors = anchors


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
