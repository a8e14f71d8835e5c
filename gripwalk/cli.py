"""The ``gripwalk`` command.

Exit codes: 0 success; 2 a usage or configuration error (one line, no
traceback); 1 a simulation failure.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from gripwalk.errors import GripwalkError, SimulationDivergedError


def _cmd_info(args: argparse.Namespace) -> int:
    from gripwalk.robot import load_robot

    robot = load_robot(args.urdf)
    stance = robot.stance()
    print(f"robot        {robot.name}  ({robot.urdf_path})")
    print(f"model        nq = {robot.model.nq}, nv = {robot.model.nv}, "
          f"{robot.model.njoints - 2} leg joints, free-flyer root")
    print(f"total mass   {robot.mass:.4f} kg")
    for leg in robot.legs:
        l1, l2, l3 = leg.ik.lengths
        angles = np.degrees(stance.q[leg.q_index])
        print(
            f"leg {leg.number}        links {l1:.4f} {l2:.4f} {l3:.4f} m, "
            f"gripper frame {leg.gripper_frame}, nominal angles "
            + " ".join(f"{a:7.2f}" for a in angles) + " deg"
        )
    base = stance.base_position_world
    print(f"stance       base at z = {base[2]:.3f} m; grippers at")
    for leg, p in zip(robot.legs, stance.gripper_positions_world, strict=True):
        print(f"             {leg.number}: ({p[0]: .4f}, {p[1]: .4f}, {p[2]: .4f}) m, "
              f"{np.hypot(*(p[:2] - base[:2])):.4f} m from the base axis")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gripwalk`` command."""
    parser = argparse.ArgumentParser(
        prog="gripwalk",
        description="Simulate ground-gripping legged robots walking on small bodies.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    info = sub.add_parser("info", help="summarise the robot model and its nominal stance")
    info.add_argument("--urdf", default=None, help="a URDF file (default: the paper's quadruped)")
    info.set_defaults(func=_cmd_info)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except SimulationDivergedError as exc:
        print(f"gripwalk: simulation failed: {exc}", file=sys.stderr)
        return 1
    except GripwalkError as exc:
        print(f"gripwalk: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gripwalk: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
