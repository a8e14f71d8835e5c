"""The PD torque law of the paper's Eq. (5).

tau = k_p (phi_des - phi) + k_d (phidot_des - phidot)
"""

from __future__ import annotations

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.engine.control import PDController


def eq5(pd, angles_desired, angles, rates_desired, rates):
    """The controller's torques (the method the loop calls) for these targets and state."""
    return pd.torques(
        0.0,
        np.asarray(angles, dtype=float),
        np.asarray(rates, dtype=float),
        np.asarray(angles_desired, dtype=float),
        np.asarray(rates_desired, dtype=float),
        [1, 1, 1, 1],
    )


def test_paper_gains_are_the_defaults():
    pd = PDController()
    assert (pd.kp, pd.kd, pd.torque_limit) == (3.0, 0.02, None)


def test_eq5_on_hand_computed_numbers():
    pd = PDController(kp=3.0, kd=0.02)
    tau = eq5(
        pd,
        angles_desired=np.array([0.5, -0.2, 0.0]),
        angles=np.array([0.1, 0.3, 0.0]),
        rates_desired=np.array([1.0, 0.0, -0.5]),
        rates=np.array([0.5, 2.0, 0.5]),
    )
    # 3 * 0.4 + 0.02 * 0.5 = 1.21; 3 * (-0.5) + 0.02 * (-2) = -1.54; 0 + 0.02 * (-1) = -0.02
    np.testing.assert_allclose(tau, [1.21, -1.54, -0.02], rtol=0, atol=1e-15)


def test_eq5_is_linear_in_each_gain():
    rng = np.random.default_rng(5)
    phi_des, phi, rate_des, rate = rng.normal(size=(4, 12))
    only_p = eq5(PDController(kp=2.5, kd=0.0), phi_des, phi, rate_des, rate)
    only_d = eq5(PDController(kp=0.0, kd=0.7), phi_des, phi, rate_des, rate)
    both = eq5(PDController(kp=2.5, kd=0.7), phi_des, phi, rate_des, rate)
    np.testing.assert_allclose(only_p, 2.5 * (phi_des - phi), rtol=1e-15)
    np.testing.assert_allclose(only_d, 0.7 * (rate_des - rate), rtol=1e-15)
    np.testing.assert_allclose(both, only_p + only_d, rtol=1e-14)


def test_no_torque_on_target():
    tau = eq5(PDController(), np.ones(12), np.ones(12), np.full(12, 0.3), np.full(12, 0.3))
    np.testing.assert_array_equal(tau, np.zeros(12))


def test_torque_limit_clips_symmetrically():
    pd = PDController(kp=3.0, kd=0.02, torque_limit=1.0)
    tau = eq5(
        pd,
        np.array([0.5, -0.2, 0.1]),
        np.array([0.1, 0.3, 0.0]),
        np.array([1.0, 0.0, 0.0]),
        np.array([0.5, 2.0, 0.0]),
    )
    # unclipped: 1.21, -1.54, 0.3
    np.testing.assert_allclose(tau, [1.0, -1.0, 0.3], rtol=0, atol=1e-15)


def test_torque_limit_on_scalars():
    pd = PDController(kp=10.0, kd=0.0, torque_limit=0.5)
    assert float(eq5(pd, 1.0, 0.0, 0.0, 0.0)) == 0.5
    assert float(eq5(pd, 0.0, 1.0, 0.0, 0.0)) == -0.5


def test_torque_does_not_modify_its_inputs():
    desired = np.array([2.0, -2.0])
    actual = np.zeros(2)
    eq5(PDController(torque_limit=0.1), desired, actual, np.zeros(2), np.zeros(2))
    np.testing.assert_array_equal(desired, [2.0, -2.0])
    np.testing.assert_array_equal(actual, [0.0, 0.0])


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("kp", -1.0),
        ("kp", float("nan")),
        ("kp", float("inf")),
        ("kp", "3"),
        ("kp", True),
        ("kd", -0.02),
        ("kd", None),
        ("torque_limit", 0.0),
        ("torque_limit", -1.0),
        ("torque_limit", float("inf")),
        ("torque_limit", "1"),
    ],
)
def test_invalid_gains_name_the_parameter(name, value):
    with pytest.raises(gw.ConfigurationError, match=rf"^{name} must be .*got {value!r}"):
        PDController(**{name: value})
