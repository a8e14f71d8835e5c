"""The parts' protocols (gripwalk.protocols): the built-in parts implement them, they
hold every method the loop and the studies call, and a gripper's breaking rule and its
grip use agree."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import gripwalk as gw
from gripwalk import protocols
from gripwalk.errors import ConfigurationError
from gripwalk.world.contact import ContactModel

PACKAGE = Path(gw.__file__).resolve().parent


def _members(protocol) -> set[str]:
    return {name for name in vars(protocol) if not name.startswith("_")} | set(
        getattr(protocol, "__annotations__", {})
    )


def test_the_built_in_parts_implement_their_protocols(robot):
    from gripwalk.engine.assembly import make_controller, make_planner
    from gripwalk.model.dynamics import STEPPERS
    from gripwalk.plan.swings import SWING_PATHS
    from gripwalk.world.bodies import BodyContact

    sc = gw.Scenario.paper_comparison_2()
    assert isinstance(ContactModel.from_scenario(sc), protocols.GripLaw)
    assert isinstance(make_controller(sc, robot), protocols.Controller)
    assert isinstance(make_planner(sc, robot), protocols.Planner)
    assert isinstance(BodyContact(), protocols.BodyContactLaw)
    assert all(isinstance(step, protocols.Integrator) for step in STEPPERS.values())
    assert all(isinstance(path, protocols.SwingPath) for path in SWING_PATHS.values())


def test_the_gripper_protocol_holds_every_method_the_package_calls():
    """Every ``gripper.NAME(`` that the loop, the steppers and the studies call on a
    run's gripper model is a method of the protocol (a new call is written down)."""
    called = set()
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        called |= set(re.findall(r"\b(?:r\.|run\.|world\.)?gripper\.(\w+)\(", text))
    called -= {"part"}  # (Scenario.part(...) of a gripper class, not a run's model)
    missing = called - _members(protocols.Gripper) - _members(protocols.GripLaw)
    assert not missing, f"called on a gripper but not in gripwalk.protocols.Gripper: {missing}"


@dataclass(frozen=True)
class Slippery(ContactModel):
    """Lets go on any shear above 1 N: its own rule, and the use that goes with it."""

    def grip_use(self, forces_world, normals_world):
        f = np.asarray(forces_world)
        push = np.einsum("...i,...i->...", f, normals_world)
        return np.linalg.norm(f - push[..., None] * normals_world, axis=-1) / 1.0

    def breaks(self, forces_world, normals_world, held=None):
        broken = self.grip_use(forces_world, normals_world) > 1.0
        return broken if held is None else broken & (np.asarray(held) != 0)


def test_a_breaking_rule_without_its_grip_use_is_refused_at_construction():
    @dataclass(frozen=True)
    class OnlyBreaks(ContactModel):
        def breaks(self, forces_world, normals_world, held=None):
            return np.zeros(np.shape(forces_world)[:-1], dtype=bool)

    with pytest.raises(ConfigurationError) as caught:
        OnlyBreaks()
    message = str(caught.value)
    assert message.startswith("gripper model OnlyBreaks has its own breaks but ContactModel's")
    assert "grip_use = ContactModel.grip_use_from_breaks" in message
    Slippery()  # its own pair

    @dataclass(frozen=True)
    class Subclassed(Slippery):  # a subclass of a model with both: both inherited
        stiffness: float = 800.0

    assert Subclassed().stiffness == 800.0

    @dataclass(frozen=True)
    class NewBreaksOnly(Slippery):
        def breaks(self, forces_world, normals_world, held=None):
            return super().breaks(forces_world, normals_world, held)

    with pytest.raises(ConfigurationError, match="NewBreaksOnly has its own breaks"):
        NewBreaksOnly()


@pytest.mark.parametrize(
    "model",
    [
        ContactModel(),
        ContactModel(detachment="pulling"),
        ContactModel(detachment="envelope", pull_off=3.0, shear=8.0),
        ContactModel(detachment="envelope", pull_off=3.0, shear=8.0, compression=20.0),
        Slippery(),
    ],
    ids=["norm", "pulling", "envelope", "envelope with compression", "own"],
)
def test_the_grip_use_derived_from_breaks_is_the_closed_form(model):
    """grip_use_from_breaks (a bisection on breaks alone) against each rule's closed
    form, on random forces and tilted normals: to 1e-9."""
    rng = np.random.default_rng(3)
    forces = rng.normal(scale=6.0, size=(50, 4, 3))
    normals = rng.normal(size=(50, 4, 3)) * 0.3 + [0.0, 0.0, 1.0]
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    derived = model.grip_use_from_breaks(forces, normals)
    assert np.allclose(derived, model.grip_use(forces, normals), rtol=1e-9, atol=1e-12)
    assert np.array_equal(derived > 1.0, model.breaks(forces, normals))


def test_from_scenario_drops_none_of_the_scenarios_values():
    sc = gw.Scenario.paper_comparison_2().replace(stiffness=800.0, holding_force=4.0)
    made = Slippery.from_scenario(sc, damping=2.0)
    assert (made.stiffness, made.holding_force, made.anchor) == (800.0, 4.0, "foothold")
    assert made.damping == 2.0 and made.ground_friction == sc.ground_friction == 0.0


def test_a_part_made_by_hand_that_drops_the_scenarios_values_is_said(robot):
    """A gripper made with the class's defaults on a preset (its anchor is the
    foothold): one line naming each value that differs; from_scenario is silent."""
    import warnings

    from gripwalk.engine.assembly import build_world
    from gripwalk.engine.control import PDController
    from gripwalk.errors import GripwalkWarning

    sc = gw.Scenario.paper_comparison_2().replace(kp=3.0, kd=0.02)
    with pytest.warns(GripwalkWarning) as said:
        build_world(sc, robot, gripper=Slippery(), controller=PDController(kp=5.0, kd=0.02))
    lines = [str(w.message) for w in said]
    assert any(
        line.startswith("Slippery given by hand has anchor = 'gripper' (scenario: 'foothold')")
        and "ground_friction = 0.8 (scenario: 0.0)" in line
        and "Slippery.from_scenario(sc)" in line
        for line in lines
    ), lines
    assert any("PDController given by hand has kp = 5.0 (scenario: 3.0)" in x for x in lines)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_world(sc, robot, gripper=Slippery.from_scenario(sc), controller=sc.part(PDController))
