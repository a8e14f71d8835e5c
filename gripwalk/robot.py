"""Loading a robot: a URDF in Pinocchio with a free-flyer root, its legs and grippers.

The URDF is the single source of truth. :func:`load_robot` builds the Pinocchio
model (root joint: free flyer, so ``nq == 7 + n_joints`` and ``nv == 6 + n_joints``),
finds the four legs by naming convention (``leg{i}_joint{1,2,3}`` and the gripper
frame ``gripper_{i}``, legs numbered as in the paper's Fig. 4) and computes the
paper's nominal stance.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from gripwalk.errors import ModelError
from gripwalk.kinematics import AnalyticLegIK

N_LEGS = 4
URDF_NAME = "gripwalk_quadruped.urdf"

#: Nominal stance of the paper (Section 5.1): base height above the ground [m]
#: and horizontal distance of each gripper from the projection of the centre
#: of mass [m]; grippers diametrically opposed along the legs' diagonals.
NOMINAL_BASE_HEIGHT = 0.08
NOMINAL_GRIPPER_DISTANCE = 0.19
NOMINAL_GRIPPER_DIRECTIONS_DEG = (45.0, 135.0, 225.0, 315.0)


def description_dir() -> Path:
    """The folder holding the robot description (installed package data or source tree)."""
    try:
        folder = resources.files("gripwalk.robot_description")
        path = Path(str(folder))
        if (path / URDF_NAME).is_file():
            return path
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parent.parent / "robot_description"


def default_urdf_path() -> Path:
    """Path of the paper's quadruped URDF."""
    return description_dir() / URDF_NAME


@dataclass(frozen=True)
class Leg:
    """One leg: its joints, where they sit in q and v, and its gripper frame.

    Attributes:
        number: leg number as in the paper's Fig. 4 (1 left-front ... 4 right-front).
        joint_names: the leg's three joint names, from the body outwards.
        joint_ids: their Pinocchio joint ids.
        q_index: indices of the leg's joint angles in the configuration q.
        v_index: indices of the leg's joint velocities in the velocity v.
        gripper_frame: name of the gripper frame.
        gripper_frame_id: its Pinocchio frame id.
        ik: the leg's analytic inverse kinematics.
    """

    number: int
    joint_names: tuple[str, str, str]
    joint_ids: tuple[int, int, int]
    q_index: np.ndarray
    v_index: np.ndarray
    gripper_frame: str
    gripper_frame_id: int
    ik: AnalyticLegIK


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
    """

    model: pin.Model
    data: pin.Data
    legs: tuple[Leg, ...]
    urdf_path: Path
    name: str = field(default="")

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def joint_q_index(self) -> np.ndarray:
        """Indices of all leg joint angles in q, leg by leg (12,)."""
        return np.concatenate([leg.q_index for leg in self.legs])

    @property
    def joint_v_index(self) -> np.ndarray:
        """Indices of all leg joint velocities in v, leg by leg (12,)."""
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

    def stance(
        self,
        height_fn=None,
        base_xy: tuple[float, float] = (0.0, 0.0),
        base_height: float = NOMINAL_BASE_HEIGHT,
        gripper_distance: float = NOMINAL_GRIPPER_DISTANCE,
        iterations: int = 4,
    ) -> Stance:
        """The paper's nominal stance (Section 5.1) on a terrain.

        The base is level, ``base_height`` above the ground below its centre; the
        grippers lie on the ground, ``gripper_distance`` from the projection of the
        whole robot's centre of mass, along the diagonals (diametrically opposed).
        The centre of mass depends on the legs' posture, so the placement is
        refined by fixed-point iteration.

        Args:
            height_fn: ground height [m] as a function of (x, y) [m]; flat z = 0 if None.
            base_xy: horizontal position of the base centre [m].
            base_height: base height above the ground [m].
            gripper_distance: horizontal distance of each gripper from the CoM projection [m].
            iterations: fixed-point iterations for the CoM projection.
        """
        ground = height_fn if height_fn is not None else (lambda x, y: 0.0)
        base = np.array([base_xy[0], base_xy[1], 0.0])
        base[2] = float(ground(base[0], base[1])) + base_height
        angles = np.radians(NOMINAL_GRIPPER_DIRECTIONS_DEG)
        directions = np.stack((np.cos(angles), np.sin(angles)), axis=1)
        com_xy = base[:2].copy()
        data = self.model.createData()
        for _ in range(max(1, iterations)):
            grippers = np.zeros((N_LEGS, 3))
            grippers[:, :2] = com_xy + gripper_distance * directions
            grippers[:, 2] = [float(ground(x, y)) for x, y in grippers[:, :2]]
            q = self.configuration(base, grippers)
            com = pin.centerOfMass(self.model, data, q)
            com_xy = np.array(com[:2])
        return Stance(q=q, gripper_positions_world=grippers, base_position_world=base)


def load_robot(path: str | Path | None = None) -> Robot:
    """Load a quadruped URDF into Pinocchio with a free-flyer root.

    Args:
        path: a URDF file; the paper's quadruped (``robot_description/``) if None.

    Raises:
        ModelError: the file is missing or malformed, or lacks the four legs and
            gripper frames gripwalk needs. The message names the file.
    """
    urdf = Path(path) if path is not None else default_urdf_path()
    if not urdf.is_file():
        raise ModelError(f"robot description {urdf}: no such file")
    try:
        model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"robot description {urdf}: not a valid URDF ({first})") from None
    legs = tuple(_find_leg(model, number, urdf) for number in range(1, N_LEGS + 1))
    return Robot(model=model, data=model.createData(), legs=legs, urdf_path=urdf, name=model.name)


def _find_leg(model: pin.Model, number: int, urdf: Path) -> Leg:
    names = tuple(f"leg{number}_joint{k}" for k in (1, 2, 3))
    missing = [name for name in names if not model.existJointName(name)]
    gripper = f"gripper_{number}"
    if not model.existFrame(gripper):
        missing.append(f"frame {gripper}")
    if missing:
        raise ModelError(
            f"robot description {urdf}: leg {number} is incomplete, missing "
            + ", ".join(missing)
            + " (gripwalk needs joints leg{i}_joint1..3 and frames gripper_1..gripper_4)"
        )
    joint_ids = tuple(int(model.getJointId(name)) for name in names)
    for name, jid in zip(names, joint_ids, strict=True):
        if model.joints[jid].nq != 1:
            raise ModelError(f"robot description {urdf}: joint {name} is not a 1-dof joint")
    frame_id = int(model.getFrameId(gripper))
    ik = AnalyticLegIK.from_model(model, number, joint_ids, frame_id)
    return Leg(
        number=number,
        joint_names=names,
        joint_ids=joint_ids,
        q_index=np.array([model.joints[j].idx_q for j in joint_ids]),
        v_index=np.array([model.joints[j].idx_v for j in joint_ids]),
        gripper_frame=gripper,
        gripper_frame_id=frame_id,
        ik=ik,
    )
