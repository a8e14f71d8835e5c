"""Grippers by name: the presets of grippers with published holding figures (their
holding force, detachment rule, envelope and ground), and the check of a preset of
one's own (``gripwalk.register("gripper", name, {...})``, :mod:`gripwalk.registry`).
A scenario takes one with :meth:`Scenario.with_gripper
<gripwalk.scenario.Scenario.with_gripper>`, a TOML file with ``gripper = "spine"``, the
command line with ``--gripper spine``.
"""

from __future__ import annotations

from gripwalk.errors import ConfigurationError
from gripwalk.world.contact import ContactModel

#: The rock's push on a gripper of the presets but the paper's: stiff enough that the
#: paper robot's weight under Earth gravity (about 5.5 N a gripper) presses a gripper
#: 0.1 mm in, damped near critically for the gripper's 42 g (an assumption: rock is
#: far stiffer still; the explicit step at 0.2 ms bounds how stiff it can be), and it
#: pushes held grippers too.
PHYSICAL_GROUND: dict[str, object] = {
    "ground_stiffness": 5.0e4,
    "ground_damping": 50.0,
    "ground_under_grip": True,
}

#: The fields a gripper preset (:data:`GRIPPER_PRESETS`, or one registered) may set;
#: those it does not set go back to their defaults in ``Scenario.with_gripper``.
GRIPPER_FIELDS = (
    "holding_force",
    "detachment",
    "pull_off",
    "shear",
    "compression",
    "ground_stiffness",
    "ground_damping",
    "ground_under_grip",
)

#: Grippers with published holding figures: the ContactModel parameters of each, and
#: where they come from (an assumption is said as one); one's own are added by
#: ``gripwalk.register("gripper", name, {...})`` (:mod:`gripwalk.registry`).
GRIPPER_PRESETS: dict[str, tuple[dict[str, object], str]] = {
    "paper": (
        {"holding_force": 5.9, "detachment": "norm"},
        "Ribeiro et al., Sec. 4: 5.9 N, the smallest holding force of their passive "
        "spine gripper over all pulling directions, applied in every direction",
    ),
    "climblab": (
        {"holding_force": 5.9, "detachment": "pulling", **PHYSICAL_GROUND},
        "ClimbLab's rule (Uno, Ribeiro et al., CLAWAR 2021): |F| above the grip force "
        "while the force pulls the gripper off the surface; the paper's 5.9 N",
    ),
    "hubrobo-v2.2": (
        {"holding_force": 3.2, "detachment": "pulling", **PHYSICAL_GROUND},
        "ClimbLab's HubRobo v2.2 gripper: grip force 3.2 N, with ClimbLab's pulling "
        "rule; its dependence on direction is not published (assumed the same in every "
        "pulling direction)",
    ),
    "hubrobo-v3.2": (
        {"holding_force": 9.0, "detachment": "pulling", **PHYSICAL_GROUND},
        "ClimbLab's HubRobo v3.2 gripper: grip force 9 N, with ClimbLab's pulling rule "
        "(direction dependence not published, assumed uniform)",
    ),
    "spine": (
        {
            "holding_force": 5.9,
            "detachment": "envelope",
            "pull_off": 5.9,
            "shear": 12.0,
            **PHYSICAL_GROUND,
        },
        "a spine gripper's envelope: the paper's 5.9 N in pull-off (its smallest over all "
        "pulling directions), 12 N in shear and no compression limit; the shear limit is "
        "an assumption (spine grippers hold about twice as much in shear as in pull-off), "
        "not a measurement",
    ),
}


def check_gripper_entry(
    name: str, values: object, source: str = ""
) -> tuple[dict[str, object], str]:
    """A gripper preset of one's own (``gripwalk.register("gripper", name, values)``):
    ``values`` a dict of :class:`ContactModel` parameters that build one; kept with
    ``source`` as :data:`GRIPPER_PRESETS` keeps its own.

    Raises:
        ConfigurationError: not a dict, an unknown parameter, or a value the model
            refuses (its message).
    """
    if not isinstance(values, dict):
        raise ConfigurationError(
            f"gripper {name!r} must be a dict of the gripper's parameters, got "
            f"{type(values).__name__}"
        )
    unknown = sorted(set(values) - set(GRIPPER_FIELDS))
    if unknown:
        raise ConfigurationError(
            f"gripper {name!r}: {unknown[0]!r} is not a gripper preset's parameter; a preset "
            f"sets {', '.join(GRIPPER_FIELDS)} (the grasp spring and the anchor rule are the "
            "scenario's)"
        )
    try:
        ContactModel(**values)
    except ConfigurationError as exc:
        raise ConfigurationError(f"gripper {name!r}: {exc}") from None
    return dict(values), source


def gripper_preset(name: str) -> dict[str, object]:
    """The ContactModel (and Scenario) parameters of a gripper of
    :data:`GRIPPER_PRESETS`.

    Raises:
        ConfigurationError: an unknown name (the message lists the known ones).
    """
    from gripwalk import registry

    return dict(registry.lookup("gripper", name)[0])
