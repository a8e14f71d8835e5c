"""Compiled parts of one's own (gripwalk.engine.compiled): a numba-compiled grip_force and
torques called by the kernel with no Python, held to the same part run on the Python
stepper (its njit function) and to the same formula written in numpy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from test_native_parts import FAST, FORCE_TOLERANCE, SLOW, gripper_like

from gripwalk.engine.assembly import make_controller
from gripwalk.engine.compiled import compiled_grip_force
from gripwalk.engine.own_parts import (
    CompiledDampedPD,
    CompiledStiffening,
    DampedPD,
    StiffeningSpring,
)
from gripwalk.engine.simulation import simulate
from gripwalk.errors import ConfigurationError, PartError
from gripwalk.world.contact import ContactModel

pytest.importorskip("numba", reason="the 'compiled' extra (make install has it)")


@dataclass(frozen=True)
class CompiledNaN(ContactModel):
    @compiled_grip_force(params=("stiffness",))
    def grip_force(params, positions, velocities, anchors, out):  # noqa: N805
        for i in range(positions.shape[0]):
            for a in range(3):
                out[i, a] = -params[0] * (positions[i, a] - anchors[i, a])
        if positions[0, 2] > -1e9:
            out[1, 2] = np.nan


def test_a_compiled_method_is_the_formula_when_called(kernel):
    rng = np.random.default_rng(1)
    p, v, a = rng.normal(scale=1e-3, size=(3, 4, 3))
    compiled = gripper_like(CompiledStiffening, SLOW)
    plain = gripper_like(StiffeningSpring, SLOW)
    np.testing.assert_allclose(
        compiled.grip_force(p, v, a), plain.grip_force(p, v, a), rtol=1e-14, atol=1e-16
    )


@pytest.mark.parametrize("scenario", [SLOW, FAST], ids=["T=2", "T=1"])
def test_a_compiled_gripper_law_runs_in_the_kernel_as_on_the_python_stepper(
    kernel, robot, scenario
):
    runs = {
        backend: simulate(
            scenario,
            robot=robot,
            backend=backend,
            gripper=gripper_like(CompiledStiffening, scenario),
        )
        for backend in ("python", "native")
    }
    assert runs["native"].backend == "native"
    gap = np.abs(runs["native"].gripper_force - runs["python"].gripper_force).max()
    assert gap <= FORCE_TOLERANCE, gap
    numpy_law = simulate(
        scenario, robot=robot, backend="native", gripper=gripper_like(StiffeningSpring, scenario)
    )
    assert np.abs(numpy_law.gripper_force - runs["native"].gripper_force).max() <= 1e-9
    assert runs["native"].summary()["detached"] == numpy_law.summary()["detached"]


def test_a_compiled_controller_runs_in_the_kernel_as_on_the_python_stepper(kernel, robot):
    pd = make_controller(FAST)
    runs = {
        backend: simulate(
            FAST, robot=robot, backend=backend, controller=CompiledDampedPD.wrapping(pd, 0.01)
        )
        for backend in ("python", "native")
    }
    gap = np.abs(runs["native"].gripper_force - runs["python"].gripper_force).max()
    assert gap <= FORCE_TOLERANCE, gap
    # and the same law as a wrapped PD in plain Python
    wrapped = simulate(FAST, robot=robot, backend="native", controller=DampedPD(pd, 0.01))
    assert np.abs(wrapped.gripper_force - runs["native"].gripper_force).max() <= 1e-9


def test_a_compiled_part_that_returns_nan_stops_the_run_naming_it(kernel, robot):
    scenario = SLOW.replace(settle_time=0.0)
    with pytest.raises(
        PartError,
        match=r"^gripper CompiledNaN.grip_force returned a "
        r"non-finite value \(output 5\) at step 0 \(t = 0.00000 s\)",
    ):
        simulate(
            scenario, robot=robot, backend="native", gripper=gripper_like(CompiledNaN, scenario)
        )


def test_a_compiled_method_must_be_the_method_it_compiles():
    # Python 3.11 wraps an error of __set_name__ in a RuntimeError (3.12 does not)
    with pytest.raises((ConfigurationError, RuntimeError)) as caught:

        class Wrong(ContactModel):
            @compiled_grip_force()
            def forces(params, positions, velocities, anchors, out):  # noqa: N805
                pass

    error = caught.value if isinstance(caught.value, ConfigurationError) else caught.value.__cause__
    assert isinstance(error, ConfigurationError)
    assert str(error) == "Wrong.forces: a compiled grip_force must be the part's grip_force method"


def test_its_params_must_be_the_parts_numbers():
    @dataclass(frozen=True)
    class Missing(ContactModel):
        @compiled_grip_force(params=("stiffness", "no_such"))
        def grip_force(params, positions, velocities, anchors, out):  # noqa: N805
            pass

    with pytest.raises(ConfigurationError, match=r"params \('stiffness', 'no_such'\)"):
        Missing().grip_force(np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3)))
