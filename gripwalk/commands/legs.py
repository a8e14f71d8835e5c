"""``gripwalk legs ROBOT.urdf``: the four legs found in a URDF's kinematic tree, as a leg file.

Prints each leg (gripwalk's number and label, its joints from the body outwards,
its foot frame) and writes them as a leg mapping file (:mod:`gripwalk.model.legs`'s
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
    from gripwalk.analysis.outputs import check_output
    from gripwalk.commands.options import written
    from gripwalk.errors import ConfigurationError
    from gripwalk.model.leg_finder import find_legs
    from gripwalk.model.legs import LEG_LABELS, mapping_toml

    urdf = Path(args.urdf)
    if args.output is not None:
        flag, target = "--output", Path(args.output)
    else:
        flag, target = "leg file", urdf.with_name(urdf.stem + ".legs.toml")
    if target.exists() and not args.force:
        raise ConfigurationError(f"{flag} {str(target)!r} exists already; --force overwrites it")
    out = check_output(target, (".toml",), flag, what="leg file")
    mapping = find_legs(urdf)
    print(f"legs found in the kinematic tree of {urdf}:")
    for leg in mapping.legs:
        print(
            f"  {leg.number} {LEG_LABELS[leg.number - 1]:11s}  joints {', '.join(leg.joints)}"
            f"  foot frame {leg.gripper}"
        )
    text = mapping_toml(mapping) + _sized(urdf, mapping)
    print(written(lambda p: Path(p).write_text(text, encoding="utf-8"), out, flag, "leg file"))
    return 0


def _sized(urdf: Path, mapping) -> str:
    """The derived stance and gains (:mod:`gripwalk.model.sizing`) as comments to edit into
    the file: left out, the robot keeps deriving them (its gains then follow the
    scenario's gravity); one line saying why where the robot cannot be sized."""
    import dataclasses
    import warnings

    from gripwalk.errors import GripwalkError
    from gripwalk.model.robot import load_robot

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sizing = load_robot(urdf, mapping).sizing
    except GripwalkError as exc:
        return f"\n# no stance derived: {str(exc).splitlines()[0]}\n"
    from gripwalk.model.legs import mapping_toml as toml

    stance = dataclasses.replace(mapping, has_stance=True, stance=sizing.stance)
    stance_text = toml(stance).split("[stance]", 1)[1].split("[[leg]]", 1)[0].strip()
    lines = [
        "",
        "# The stance and gains gripwalk derives for this robot (gripwalk.model.sizing); uncomment",
        "# to fix them (fixed gains no longer follow the scenario's gravity):",
        f"# stance from the {sizing.stance_source}",
        "# [stance]",
        *(f"# {line}" for line in stance_text.splitlines()),
        f"# gains from the {sizing.gains_source}",
        "# [gains]",
        f"# kp = {sizing.kp:.6g}",
        f"# kd = {sizing.kd:.6g}",
    ]
    return "\n".join(lines) + "\n"
