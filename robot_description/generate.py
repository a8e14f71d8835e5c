"""Generate ``gripwalk_quadruped.urdf`` from one parameter table.

The URDF in this folder is written by this script and must never be edited by
hand: ``python robot_description/generate.py`` rewrites it, and a test checks
that the committed file equals :func:`urdf_text`'s output. Where every number
comes from is documented in ``README.md`` beside this file.

Frames: the base frame sits at the base's geometric centre, x forward, z up.
Leg ``i`` (1 left-front, 2 left-rear, 3 right-rear, 4 right-front, counter-
clockwise seen from above as in the paper's Fig. 4) is attached at a base
corner; its joint 1 turns about the vertical axis, joints 2 and 3 about the
horizontal axis perpendicular to the leg, positive when lifting (axis -y of
the leg frame). Each link extends along its frame's x axis.
"""

from __future__ import annotations

import math
from pathlib import Path

#: The single parameter table of the robot. Lengths in [m], masses in [kg],
#: inertias in [kg m^2] (principal, about the link's centre of mass, in the
#: link frame: x along the link), angles in [deg], efforts in [N m],
#: velocities in [rad/s].
PARAMETERS: dict = {
    "name": "gripwalk_quadruped",
    "total_mass": 1.6,
    "base": {
        "size": (0.108, 0.108, 0.030),
        "inertia_reference": (6.2404e-4, 6.2525e-4, 1.16269e-3),
        "inertia_reference_mass": 0.8502,
    },
    "leg_yaw": (45.0, 135.0, 225.0, 315.0),
    "links": {
        # Masses, centres of mass and the gripper mass (and the joints below): calibrated
        # by calibrate.py --frontier --servo --polish 150 under the paper presets'
        # anchor="foothold" (README.md); inertias: HubRobo's principal inertias scaled
        # by the mass ratio.
        "link1": {
            "length": 0.0296,
            "mass": 0.03,
            "com": (0.0145, 0.0, 0.0085),
            "inertia": (1.362e-07, 5.356e-07, 5.356e-07),
            "radius": 0.012,
        },
        "link2": {
            "length": 0.0572,
            "mass": 0.030107,
            "com": (0.01716, 0.0, 0.0),
            "inertia": (5.896e-06, 1.165e-05, 1.165e-05),
            "radius": 0.010,
        },
        "link3": {
            "length": 0.1260,
            "mass": 0.005,
            "com": (0.05986, 0.0, 0.0),
            "inertia": (9.148e-08, 2.483e-06, 2.483e-06),
            "radius": 0.006,
        },
    },
    "gripper": {"mass": 0.042271, "radius": 0.012},
    "joint_limits": {
        "joint1": (-60.0, 60.0),
        "joint2": (-15.0, 90.0),
        "joint3": (-135.0, 0.0),
    },
    "effort": 1.5,
    "velocity": 6.0,
    # Every leg joint's viscous damping [N m s/rad] (the URDF's <dynamics damping>) and
    # rotor inertia [kg m^2] (legs.toml's armature: a URDF cannot carry it).
    "joints": {"damping": 0.049945, "armature": 0.0029587},
}

URDF_NAME = "gripwalk_quadruped.urdf"


def leg_mass(params: dict = PARAMETERS) -> float:
    """Mass of one leg with its gripper [kg]."""
    return sum(link["mass"] for link in params["links"].values()) + params["gripper"]["mass"]


def base_mass(params: dict = PARAMETERS) -> float:
    """Base mass [kg]: the total mass less four legs."""
    return params["total_mass"] - 4.0 * leg_mass(params)


def base_inertia(params: dict = PARAMETERS) -> tuple[float, float, float]:
    """Principal base inertia [kg m^2]: the reference robot's, scaled by mass."""
    scale = base_mass(params) / params["base"]["inertia_reference_mass"]
    return tuple(scale * value for value in params["base"]["inertia_reference"])


def gripper_inertia(params: dict = PARAMETERS) -> tuple[float, float, float]:
    """Gripper inertia [kg m^2]: a solid sphere of the gripper's mass and radius."""
    value = 0.4 * params["gripper"]["mass"] * params["gripper"]["radius"] ** 2
    return (value, value, value)


def _f(value: float) -> str:
    return f"{value:.10g}"


def _vec(values) -> str:
    return " ".join(_f(v) for v in values)


def _inertial(mass: float, com, inertia) -> str:
    ixx, iyy, izz = inertia
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_vec(com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" '
        f'iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>\n'
        "    </inertial>\n"
    )


def _shape(kind: str, geometry: str, xyz, rpy, material: str | None) -> str:
    mat = f'      <material name="{material}"/>\n' if material else ""
    return (
        f"    <{kind}>\n"
        f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n'
        f"      <geometry>{geometry}</geometry>\n"
        f"{mat}"
        f"    </{kind}>\n"
    )


def _rod(length: float, radius: float, material: str) -> str:
    """Visual and collision cylinder along the link's x axis."""
    geometry = f'<cylinder radius="{_f(radius)}" length="{_f(length)}"/>'
    xyz, rpy = (length / 2.0, 0.0, 0.0), (0.0, math.pi / 2.0, 0.0)
    return _shape("visual", geometry, xyz, rpy, material) + _shape(
        "collision", geometry, xyz, rpy, None
    )


def _joint_hub(radius: float, axis_rpy, material: str) -> str:
    """A short visual cylinder marking a joint's axis."""
    geometry = f'<cylinder radius="{_f(radius * 1.3)}" length="{_f(radius * 2.6)}"/>'
    return _shape("visual", geometry, (0.0, 0.0, 0.0), axis_rpy, material)


def _joint(name, kind, parent, child, xyz, rpy, axis=None, limit=None, damping=0.0) -> str:
    text = f'  <joint name="{name}" type="{kind}">\n'
    text += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    text += f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n'
    if axis is not None:
        text += f'    <axis xyz="{_vec(axis)}"/>\n'
    if limit is not None:
        lower, upper, effort, velocity = limit
        text += (
            f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" '
            f'effort="{_f(effort)}" velocity="{_f(velocity)}"/>\n'
        )
    if damping:
        text += f'    <dynamics damping="{_f(damping)}"/>\n'
    return text + "  </joint>\n"


def urdf_text(params: dict = PARAMETERS) -> str:
    """The URDF of the robot described by ``params``, as text."""
    if base_mass(params) <= 0:
        raise ValueError(
            f"base mass {base_mass(params):.4f} kg is not positive: total_mass "
            f"{params['total_mass']} kg is less than four legs of {leg_mass(params):.4f} kg"
        )
    sx, sy, sz = params["base"]["size"]
    links = params["links"]
    grip = params["gripper"]
    out = [
        '<?xml version="1.0"?>\n',
        "<!-- Generated by robot_description/generate.py from its parameter table. "
        "Do not edit by hand. -->\n",
        f'<robot name="{params["name"]}">\n',
        '  <material name="base_grey"><color rgba="0.55 0.58 0.62 1"/></material>\n',
        '  <material name="link_blue"><color rgba="0.20 0.40 0.80 1"/></material>\n',
        '  <material name="link_orange"><color rgba="0.95 0.55 0.15 1"/></material>\n',
        '  <material name="joint_dark"><color rgba="0.15 0.15 0.18 1"/></material>\n',
        '  <material name="gripper_red"><color rgba="0.85 0.15 0.15 1"/></material>\n',
        '  <link name="base">\n',
        _inertial(base_mass(params), (0.0, 0.0, 0.0), base_inertia(params)),
        _shape("visual", f'<box size="{_vec((sx, sy, sz))}"/>', (0, 0, 0), (0, 0, 0), "base_grey"),
        _shape("collision", f'<box size="{_vec((sx, sy, sz))}"/>', (0, 0, 0), (0, 0, 0), None),
        "  </link>\n",
    ]
    limits = params["joint_limits"]
    effort, velocity = params["effort"], params["velocity"]
    hub_rpy = (math.pi / 2.0, 0.0, 0.0)  # cylinder axis along y (joints 2, 3)
    for leg, yaw_deg in enumerate(params["leg_yaw"], start=1):
        yaw = math.radians(yaw_deg)
        corner = (math.copysign(sx / 2, math.cos(yaw)), math.copysign(sy / 2, math.sin(yaw)), 0.0)
        prefix = f"leg{leg}"
        chain = [
            ("joint1", "base", corner, (0.0, 0.0, yaw), (0, 0, 1), (0, 0, 0)),
            ("joint2", "link1", (links["link1"]["length"], 0, 0), (0, 0, 0), (0, -1, 0), hub_rpy),
            ("joint3", "link2", (links["link2"]["length"], 0, 0), (0, 0, 0), (0, -1, 0), hub_rpy),
        ]
        for index, (jname, parent, xyz, rpy, axis, hub) in enumerate(chain, start=1):
            link_key = f"link{index}"
            link = links[link_key]
            parent_name = parent if parent == "base" else f"{prefix}_{parent}"
            lower, upper = (math.radians(a) for a in limits[jname])
            out.append(
                _joint(
                    f"{prefix}_{jname}",
                    "revolute",
                    parent_name,
                    f"{prefix}_{link_key}",
                    xyz,
                    rpy,
                    axis,
                    (lower, upper, effort, velocity),
                    params["joints"]["damping"],
                )
            )
            material = "link_orange" if index == 3 else "link_blue"
            out.append(f'  <link name="{prefix}_{link_key}">\n')
            out.append(_inertial(link["mass"], link["com"], link["inertia"]))
            out.append(_joint_hub(link["radius"], hub, "joint_dark"))
            out.append(_rod(link["length"], link["radius"], material))
            out.append("  </link>\n")
        gripper = f"gripper_{leg}"
        out.append(
            _joint(
                f"{gripper}_joint",
                "fixed",
                f"{prefix}_link3",
                gripper,
                (links["link3"]["length"], 0, 0),
                (0, 0, 0),
            )
        )
        sphere = f'<sphere radius="{_f(grip["radius"])}"/>'
        out.append(f'  <link name="{gripper}">\n')
        out.append(_inertial(grip["mass"], (0, 0, 0), gripper_inertia(params)))
        out.append(_shape("visual", sphere, (0, 0, 0), (0, 0, 0), "gripper_red"))
        out.append(_shape("collision", sphere, (0, 0, 0), (0, 0, 0), None))
        out.append("  </link>\n")
    out.append("</robot>\n")
    return "".join(out)


def urdf_path() -> Path:
    """Where the committed URDF lives (beside this script)."""
    return Path(__file__).resolve().parent / URDF_NAME


def main() -> None:
    """Rewrite the committed URDF from the parameter table."""
    urdf_path().write_text(urdf_text(), encoding="utf-8")
    print(f"wrote {urdf_path()}")


if __name__ == "__main__":
    main()
