"""The PD torque law of the paper's Eq. (5).

    tau = k_p (phi_des - phi) + k_d (phidot_des - phidot)

with optional symmetric torque limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gripwalk.errors import check_number, check_optional_number


@dataclass(frozen=True)
class PDController:
    """Joint-space PD control (Eq. 5).

    Attributes:
        kp: proportional gain [N m/rad] (paper: 3).
        kd: derivative gain [N m s/rad] (paper: 0.02).
        torque_limit: |tau| is clipped to this [N m]; no limit if None.
    """

    kp: float = 3.0
    kd: float = 0.02
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        # every rule of these parameters, for the scenario too (it builds this part)
        object.__setattr__(self, "kp", check_number("kp", self.kp, "N m/rad", minimum=0.0))
        object.__setattr__(self, "kd", check_number("kd", self.kd, "N m s/rad", minimum=0.0))
        limit = check_optional_number(
            "torque_limit", self.torque_limit, "N m", minimum=0.0, strict=True
        )
        object.__setattr__(self, "torque_limit", limit)

    def torques(
        self,
        t: float,
        angles: np.ndarray,
        rates: np.ndarray,
        angles_desired: np.ndarray,
        rates_desired: np.ndarray,
        gripper_state: Sequence[int],
    ) -> np.ndarray:
        """The actuated joints' torques [N m] at one step: Eq. (5), clipped to the limit.

        This is the controller protocol, the one method the simulation loop calls each
        step; a controller of one's own implements it (subclassing PDController or not).

        Args:
            t: time [s].
            angles, rates: the joints' angles [rad] and rates [rad/s], (n,).
            angles_desired, rates_desired: the plan's joint targets at ``t``, (n,).
            gripper_state: each gripper's :class:`~gripwalk.world.contact.GripperState` value.
        """
        tau = self.kp * (angles_desired - angles) + self.kd * (rates_desired - rates)
        if self.torque_limit is not None:
            tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        return tau
