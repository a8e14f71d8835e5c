"""Pacing a viewer to simulated time, and the live callback of a simulation.

:class:`LiveCallback` is the ``callback(t, q, gripper_force)`` of
:func:`gripwalk.engine.simulation.simulate` that streams a run to a
:class:`~gripwalk.viz.meshcat_viewer.Viewer`; :class:`Pacer` sleeps so that
simulated time is shown at a real-time factor; :func:`frame_indices` picks the
logged samples of a replay at a frame rate.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from gripwalk.analysis.stability import Margins, support_margins
from gripwalk.model.robot import N_LEGS
from gripwalk.world.contact import GripperState

if TYPE_CHECKING:  # pragma: no cover
    from gripwalk.viz.meshcat_viewer import Viewer

__all__ = ["LiveCallback"]


def frame_indices(times: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the logged samples nearest to a 1 / fps grid over the run."""
    from gripwalk.errors import require

    require(np.isfinite(fps) and fps > 0, f"fps must be a number > 0 [1/s], got {fps!r}")
    times = np.asarray(times, dtype=float)
    if times.size == 0:
        return np.zeros(0, dtype=int)
    grid = np.arange(times[0], times[-1] + 0.5 / fps, 1.0 / fps)
    indices = np.clip(np.searchsorted(times, grid), 0, times.size - 1)
    before = np.clip(indices - 1, 0, times.size - 1)
    nearer = np.abs(times[before] - grid) < np.abs(times[indices] - grid)
    indices = np.where(nearer, before, indices)
    indices = np.unique(np.append(indices, times.size - 1))
    return indices


def check_realtime(realtime: float) -> None:
    """Raise a :class:`~gripwalk.errors.ConfigurationError` unless ``realtime`` (a
    real-time factor: 1 real time, 0 as fast as it runs) is a number >= 0."""
    from gripwalk.errors import require

    require(
        np.isfinite(realtime) and realtime >= 0,
        f"realtime must be a number >= 0 (a real-time factor; 0 for as fast as it runs), "
        f"got {realtime!r}",
    )


class Pacer:
    """Sleeps so that simulated time t is shown at wall time start + t / realtime."""

    def __init__(self, realtime: float, clock: Callable[[], float] = time.perf_counter) -> None:
        self.realtime = float(realtime)
        self.clock = clock
        self.origin: float | None = None

    def __call__(self, t: float) -> float:
        """Wait until simulated time t is due; returns the seconds slept."""
        if self.realtime <= 0:
            return 0.0
        now = self.clock()
        if self.origin is None:
            self.origin = now - t / self.realtime
            return 0.0
        delay = self.origin + t / self.realtime - now
        if delay > 0:
            time.sleep(delay)
            return delay
        return 0.0


class LiveCallback:
    """The ``callback(t, q, gripper_force)`` that streams a simulation to a :class:`Viewer`.

    The simulation's callback carries no gripper states; they are inferred: a
    gripper inside one of the plan's swing windows swings, else it is attached,
    or detached when its force is exactly zero (a detached gripper has none).

    Each frame also shows the support polygon of the attached grippers and, given
    the scenario, its weakest edge coloured by the gravito-inertial acceleration
    margin (:meth:`margins`): :func:`gripwalk.analysis.stability.support_margins` of the
    robot's CoM (``pinocchio.centerOfMass`` on the viewer's model at q), the
    grippers' positions, the inferred states, the scenario's gravity, the robot's
    mass and the gripper model's pull-off limit (``gripper.limits()[0]``) as each
    grip's holding force. The callback carries no accelerations, so the CoM's
    acceleration is taken as 0: the live margin is the quasi-static one (a
    result's logged ``acceleration_margin``, shown in replays, has the CoM's
    acceleration from the logged forces).

    Args:
        viewer: the viewer.
        plan: the walk plan (for the states); all attached if None.
        realtime: real-time factor (1: simulated seconds take wall-clock seconds;
            0: as fast as the simulation runs).
        scenario: the simulated scenario (gravity, and its gripper model unless
            ``gripper`` is given); no margins (no weakest edge) if None.
        gripper: the gripper model (:class:`~gripwalk.world.contact.ContactModel`); the
            scenario's if None.

    Attributes:
        frames: how many frames were shown.
        last_margins: the margins of the last frame shown (None without a scenario).
    """

    def __init__(
        self, viewer: Viewer, plan=None, realtime: float = 1.0, scenario=None, gripper=None
    ) -> None:
        check_realtime(realtime)
        self.viewer = viewer
        self.realtime = float(realtime)
        self.frames = 0
        self.last_margins: Margins | None = None
        self._pace = Pacer(realtime)
        self._windows = [[] for _ in range(N_LEGS)]
        if plan is not None:
            for swing in plan.swings:
                self._windows[swing.leg - 1].append((swing.t_start, swing.t_end))
        self._stability = None
        if scenario is not None:
            if gripper is None:
                from gripwalk.engine.assembly import make_gripper

                gripper = make_gripper(scenario)
            limits = getattr(gripper, "limits", None)
            holding = limits()[0] if limits is not None else gripper.holding_force
            model = viewer.model
            mass = float(sum(inertia.mass for inertia in model.inertias))
            gravity = np.asarray(scenario.gravity_terrain, dtype=float)
            self._stability = (model.createData(), mass, gravity, float(holding))

    def margins(self, q: np.ndarray, states) -> Margins | None:
        """The stability margins of the stance at q with the gripper states (class
        doc; the CoM's acceleration taken as 0), None without a scenario."""
        if self._stability is None:
            return None
        data, mass, gravity, holding = self._stability
        model = self.viewer.model
        com = pin.centerOfMass(model, data, np.asarray(q, dtype=float))  # and the placements
        pin.updateFramePlacements(model, data)
        grippers = np.array([data.oMf[f].translation for f in self.viewer._gripper_frames])
        grasping = [s == GripperState.ATTACHED for s in states]
        return support_margins(com, grippers, grasping, mass, gravity, holding)

    def states(self, t: float, gripper_force: np.ndarray) -> list[GripperState]:
        """The inferred gripper states at time t [s]."""
        norms = np.linalg.norm(np.asarray(gripper_force, dtype=float), axis=1)
        out = []
        for k in range(N_LEGS):
            if any(t0 <= t < t1 for t0, t1 in self._windows[k]):
                out.append(GripperState.SWING)
            elif norms[k] == 0.0 and self._windows[k]:
                out.append(GripperState.DETACHED)
            else:
                out.append(GripperState.ATTACHED)
        return out

    def __call__(self, t: float, q: np.ndarray, gripper_force: np.ndarray) -> None:
        states = self.states(t, gripper_force)
        self.last_margins = self.margins(q, states)
        self.viewer.display(q, gripper_force, states, self.last_margins)
        self.frames += 1
        self._pace(t)
