"""``gripwalk legs ROBOT.urdf``: the four legs found in a URDF's kinematic tree, as a leg file.

Prints each leg (gripwalk's number and label, its joints from the body outwards,
its foot frame) and writes them as a leg mapping file (:mod:`gripwalk.legs`'s
format, read back by ``--legs FILE``) to ``-o FILE``, or to ``<urdf stem>.legs.toml``
beside the URDF, where :func:`gripwalk.load_robot` finds it by itself. An existing
file is kept unless ``--force`` is given.
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "legs"
HELP = "find a URDF's four legs in its kinematic tree and write them as a leg file"
ORDER = 85


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("urdf", metavar="ROBOT.urdf", help="the robot's URDF file")
    parser.add_argument(
        "--output",
        "-o",
        default=None,
        metavar="FILE",
        help="the leg file to write (.toml; default: <urdf stem>.legs.toml beside the URDF)",
    )
    parser.add_argument(
        "--force", action="store_true", help="overwrite the leg file if it exists already"
    )


def run(args: argparse.Namespace) -> int:
    from gripwalk.commands.options import written
    from gripwalk.errors import ConfigurationError
    from gripwalk.leg_finder import find_legs
    from gripwalk.legs import LEG_LABELS, mapping_toml
    from gripwalk.outputs import check_output

    urdf = Path(args.urdf)
    if args.output is not None:
        flag, target = "--output", Path(args.output)
    else:
        flag, target = "leg file", urdf.with_name(urdf.stem + ".legs.toml")
    if target.exists() and not args.force:
        raise ConfigurationError(f"{flag} {str(target)!r} exists already; --force overwrites it")
    out = check_output(target, (".toml",), flag, what="leg file")
    mapping = find_legs(urdf)
    text = mapping_toml(mapping)
    print(f"legs found in the kinematic tree of {urdf}:")
    for leg in mapping.legs:
        print(
            f"  {leg.number} {LEG_LABELS[leg.number - 1]:11s}  joints {', '.join(leg.joints)}"
            f"  foot frame {leg.gripper}"
        )
    print(written(lambda p: Path(p).write_text(text, encoding="utf-8"), out, flag, "leg file"))
    return 0
