"""Robustness: the walk must fit on the terrain, bad initial states, determinism."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.engine.simulation import simulate
from gripwalk.scenario import Scenario

SHORT = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=5e-4, settle_time=0.0)

DIGEST = """
import hashlib, numpy as np
from gripwalk.scenario import Scenario
from gripwalk.engine.simulation import simulate
sc = Scenario.paper_comparison_2(period=1.0).replace(cycles=1, dt=5e-4, settle_time=0.0)
r = simulate(sc)
h = hashlib.sha256()
for a in (r.q, r.v, r.gripper_force, r.torque):
    h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""


def _digest(result) -> str:
    h = hashlib.sha256()
    for array in (result.q, result.v, result.gripper_force, result.torque):
        h.update(np.ascontiguousarray(array).tobytes())
    return h.hexdigest()


def test_same_scenario_is_bit_identical_in_this_and_other_processes():
    here = _digest(simulate(SHORT))
    assert here == _digest(simulate(SHORT))
    others = [
        subprocess.run(
            [sys.executable, "-c", DIGEST], capture_output=True, text=True, check=True
        ).stdout.strip()
        for _ in range(2)
    ]
    assert others == [here, here]


def test_walk_that_does_not_fit_on_the_terrain_is_refused():
    """A terrain size of one's own is kept, and a walk that does not fit on it refused
    (at the default size the terrain grows to fit: gripwalk.engine.assembly.fit_terrain)."""
    with pytest.raises(
        gw.ConfigurationError,
        match=r"terrain_size \(1\.3, 1\.3\) m is too "
        r"small for the walk: it needs x in \[-0\.210, 1\.210\] m",
    ):
        simulate(Scenario(cycles=20, terrain_size=(1.3, 1.3)))


def test_small_terrain_is_refused_naming_the_parameter():
    with pytest.raises(gw.ConfigurationError, match="terrain_size .* too small"):
        simulate(SHORT.replace(terrain_size=(0.3, 0.3)))


@pytest.mark.parametrize("bad", [np.full(18, np.nan), np.zeros(17), [0.0] * 17 + [np.inf]])
def test_non_finite_or_misshapen_initial_velocity_is_refused(bad):
    with pytest.raises(gw.ConfigurationError, match="initial_velocity must be 18 finite numbers"):
        simulate(SHORT, initial_velocity=bad)


def test_initial_velocity_is_used():
    v0 = np.zeros(18)
    v0[2] = 0.01  # the base starts rising at 1 cm/s: the springs must pull it back
    result = simulate(SHORT.replace(settle_time=0.0), initial_velocity=v0)
    np.testing.assert_allclose(result.v[0], v0)
    at_rest = simulate(SHORT.replace(settle_time=0.0))
    early = (result.time > 0.0) & (result.time <= 0.005)
    # grippers 2-4 hold (gripper 1 lifts off at t = 0): the springs pull the rising base down
    assert np.all(result.gripper_force[early, 1:, 2] < -0.005)
    assert np.all(np.abs(at_rest.gripper_force[early, 1:, 2]) < 3e-3)


def test_diverged_run_keeps_what_was_simulated(tmp_path):
    with pytest.raises(
        gw.SimulationDivergedError, match=r"diverged at t = .* smaller time step"
    ) as info:
        simulate(SHORT.replace(kp=1e5, dt=2e-3))
    partial = info.value.result
    assert isinstance(partial, gw.SimulationResult)
    assert partial.time.size >= 1
    saved = partial.save(tmp_path / "partial.npz")
    assert gw.SimulationResult.load(saved).time.size == partial.time.size
