"""The rock's stick-slip Coulomb friction on the points it pushes: the bodies' contact
spheres (:mod:`gripwalk.world.bodies`) and the grippers (:mod:`gripwalk.world.contact`),
and the grippers' stick anchors over a run (:class:`FootContacts`).
"""

from __future__ import annotations

import numpy as np


def coulomb_friction(
    points: np.ndarray,
    velocities: np.ndarray,
    normals: np.ndarray,
    push: np.ndarray,
    anchors: np.ndarray,
    sticking: np.ndarray,
    stiffness: float,
    damping: float,
    friction: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The rock's stick-slip (bristle) Coulomb friction on touching points, and their
    stick anchors after this state (the bodies' and the grippers' law:
    :mod:`gripwalk.world.bodies`, :mod:`gripwalk.world.contact`).

    ``F_t = -k s - c v_t`` with ``s`` the tangential offset of a point from its anchor
    (the point itself where a contact begins) and ``v_t`` its tangential velocity,
    clipped at ``mu F_n``; where it is clipped (a slide) the anchor follows so that the
    spring alone carries ``mu F_n``.

    Args:
        points: (m, 3) the contact points [m], world frame.
        velocities: (m, 3) their velocities [m/s].
        normals: (m, 3) the upward unit normals of the ground there.
        push: (m,) the normal force F_n [N] (>= 0).
        anchors: (m, 3) the stick anchors [m] (read where ``sticking``).
        sticking: (m,) whether each point was already in contact.
        stiffness, damping: k [N/m] and c [N s/m] of the tangential spring-damper.
        friction: mu (> 0).

    Returns:
        ``(tangential forces (m, 3) [N], anchors (m, 3) [m])``.
    """
    anchors = np.where(sticking[:, None], anchors, points)
    speed_n = np.einsum("ij,ij->i", velocities, normals)
    offset = points - anchors
    offset -= np.einsum("ij,ij->i", offset, normals)[:, None] * normals
    slide = velocities - speed_n[:, None] * normals
    tangential = -stiffness * offset - damping * slide
    size = np.sqrt(np.einsum("ij,ij->i", tangential, tangential))
    limit = friction * push
    slip = size > limit
    if slip.any():
        scale = np.where(slip, limit / np.where(size > 0.0, size, 1.0), 1.0)
        tangential = tangential * scale[:, None]
        # the anchor follows a sliding contact: the spring alone carries mu F_n
        follow = points + tangential / stiffness if stiffness > 0.0 else points
        anchors = np.where(slip[:, None], follow, anchors)
    return tangential, anchors


class FootContacts:
    """The grippers' stick anchors on the rock over a run (the ground's friction,
    module doc): a run's state, which :meth:`ContactModel.add_ground_push` reads and
    stages and a stepper commits after each step (its first stage's values).

    Args:
        n: the number of grippers.
    """

    def __init__(self, n: int) -> None:
        self.anchors = np.zeros((n, 3))
        self.sticking = np.zeros(n, dtype=bool)
        self.staged = (self.sticking, self.anchors)

    def stage(self, touching: np.ndarray, anchors: np.ndarray) -> None:
        """What a force evaluation found: the grippers the rock's friction acts on, and
        every gripper's anchor after it."""
        self.staged = (touching, anchors)

    def commit(self, staged: tuple[np.ndarray, np.ndarray]) -> None:
        """Keep a step's state (a :attr:`staged` pair), in place (a compiled stepper
        holds these arrays)."""
        self.sticking[:] = staged[0]
        self.anchors[:] = staged[1]
