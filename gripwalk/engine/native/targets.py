"""A walk plan's joint targets in the kernel (``targets.cpp``): :class:`NativePlan`.

The base and swing paths, the footholds and the legs' analytic or numeric IK of a
:class:`~gripwalk.plan.crawl.WalkPlan` and its robot, copied into the kernel, give the
joint targets of blocks of steps (as ``WalkPlan.joint_targets`` does, to rounding),
so that the driver's plan blocks do not run numpy, and the planned positions at the
logged times.
"""

from __future__ import annotations

import ctypes

import numpy as np

from gripwalk.engine.native.arrays import doubles, ints, ptr
from gripwalk.engine.native.library import INT_P, NativeError, load


class NativePlan:
    """A :class:`~gripwalk.plan.crawl.WalkPlan` and its robot's leg IK in the kernel: the
    joint targets of blocks of steps, as ``plan.joint_targets`` gives them (to
    rounding), in compiled code that releases the GIL.

    Build it with :meth:`of`, which returns None for what the kernel does not
    mirror (a plan that is not a WalkPlan or overrides its targets, a path that is
    not a :class:`~gripwalk.plan.trajectory.Path`, overlapping swings of one leg, a leg
    IK that is neither :class:`~gripwalk.model.kinematics.AnalyticLegIK` nor a
    :class:`~gripwalk.model.numeric_ik.NumericLegIK` of two or three joints with its
    numpy chain geometry: a leg of four joints is solved in numpy).
    """

    def __init__(self, lib: ctypes.CDLL, handle: int, n_act: int, n_legs: int = 4) -> None:
        self._lib, self._handle, self.n_act = lib, ctypes.c_void_p(handle), n_act
        self.n_legs = n_legs

    @classmethod
    def of(cls, plan, robot) -> NativePlan | None:
        """The plan in the kernel, or None when the kernel does not support it.

        Raises:
            NativeError: the kernel is not built or does not load.
        """
        from gripwalk.model import numeric_ik
        from gripwalk.model.kinematics import AnalyticLegIK
        from gripwalk.model.numeric_ik import NumericLegIK
        from gripwalk.plan.crawl import WalkPlan
        from gripwalk.plan.trajectory import Path as TimePath

        methods = ("joint_targets", "gripper_targets", "base_targets")
        if not isinstance(plan, WalkPlan) or any(
            getattr(type(plan), m) is not getattr(WalkPlan, m) for m in methods
        ):
            return None
        n_legs = len(robot.legs)
        paths = [plan.base, *(s.path for s in plan.swings)]
        if any(type(p) is not TimePath or p.dimension != 3 for p in paths):
            return None
        footholds = doubles(plan.footholds_world)
        if footholds.ndim != 3 or footholds.shape[1:] != (n_legs, 3):
            return None
        legs = ints([s.leg - 1 for s in plan.swings])
        if np.any((legs < 0) | (legs >= n_legs)):
            return None
        for k in range(n_legs):  # each leg's swings in order, one at a time
            times = np.array([(s.t_start, s.t_end) for s in plan.swings if s.leg == k + 1])
            if times.size and (
                np.any(times[:, 1] < times[:, 0])
                or np.any(times[1:, 0] < times[:-1, 1])
                or len(times) >= footholds.shape[0]
            ):
                return None
        iks = [leg.ik for leg in robot.legs]
        for ik in iks:
            if type(ik) is AnalyticLegIK:
                continue
            if type(ik) is not NumericLegIK or ik.geometry is None or ik.n_joints not in (2, 3):
                return None
        n_act = sum(3 if type(ik) is AnalyticLegIK else ik.n_joints for ik in iks)
        if len(robot.joint_v_index) != n_act:
            return None
        lib = load()

        def flat(path):
            segments = path.segments
            t0s = doubles([s.t0 for s in segments])
            coef = doubles(path.coefficients)
            ends = doubles([*path.start, *path.end, path.t0, path.tf])
            return t0s, coef, ends

        base_t0s, base_coef, base_ends = flat(plan.base)
        swing_parts = [flat(s.path) for s in plan.swings]
        counts = ints([len(s.path) for s in plan.swings])
        swing_t0s = doubles(np.concatenate([p[0] for p in swing_parts] or [np.zeros(0)]))
        swing_coef = doubles(np.concatenate([np.ravel(p[1]) for p in swing_parts] or [np.zeros(0)]))
        path_rows = ints([path.degree + 1 for path in paths])
        swing_ends = doubles([p[2] for p in swing_parts] or np.zeros((0, 8)))
        swing_times = doubles([(s.t_start, s.t_end) for s in plan.swings] or np.zeros((0, 2)))
        handle = lib.gw_plan_create(
            n_legs,
            len(plan.base),
            ptr(base_t0s),
            ptr(base_coef),
            ptr(base_ends),
            len(plan.swings),
            ptr(legs, INT_P),
            ptr(swing_times),
            ptr(counts, INT_P),
            ptr(swing_t0s),
            ptr(swing_coef),
            ptr(swing_ends),
            footholds.shape[0],
            ptr(footholds),
            ptr(path_rows, INT_P),
        )
        if not handle:
            return None  # a plan it does not take (gw_plan_last_error says why)
        out = cls(lib, handle, n_act, n_legs)
        for k, ik in enumerate(iks):
            if type(ik) is AnalyticLegIK:
                hip, lengths = doubles(ik.hip_position_base), doubles(ik.lengths)
                code = lib.gw_plan_set_analytic(
                    out._handle, k, ptr(hip), float(ik.hip_yaw), ptr(lengths)
                )
            else:
                g = ik.geometry
                maps = np.zeros((ik.n_joints, 27))
                for j, m in enumerate(g.maps):
                    maps[j, : m.size] = np.ravel(m)
                arrays = (
                    maps,
                    doubles(g.axes_parent),
                    doubles(g.translations),
                    doubles(g.tip),
                    doubles(ik.lower),
                    doubles(ik.upper),
                    doubles(ik.seed),
                )
                revolute = ints(g.revolute)
                constants = doubles(
                    [
                        numeric_ik._DAMPING_FLOOR,
                        numeric_ik._MAX_STEP,
                        numeric_ik._LIMIT_SLACK,
                        numeric_ik._EXTRAPOLATE_BELOW,
                    ]
                )
                code = lib.gw_plan_set_numeric(
                    out._handle,
                    k,
                    ik.n_joints,
                    *(ptr(a) for a in arrays[:3]),
                    ptr(revolute, INT_P),
                    *(ptr(a) for a in arrays[3:]),
                    float(ik.tolerance),
                    int(ik.max_iterations),
                    ptr(constants),
                )
            if code != 0:
                raise NativeError(f"the native kernel rejected leg {k + 1}'s IK")
        return out

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle is not None and handle.value:
            self._lib.gw_plan_destroy(handle)
            self._handle = None

    def joint_targets(self, k: int, rows: int, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Joint angles [rad] and rates [rad/s] (rows, n_act), C-contiguous float64, at
        the times ``(k + i) dt`` [s] for i < rows; None when a target is out of reach
        or a numeric solve does not converge (the Python reference then says which).
        """
        angles, rates = np.empty((rows, self.n_act)), np.empty((rows, self.n_act))
        failed = ints([0, 0])
        code = self._lib.gw_plan_targets(
            self._handle,
            int(k),
            int(rows),
            float(dt),
            ptr(angles),
            ptr(rates),
            ptr(failed, INT_P),
            None,
        )
        if code < 0:
            raise NativeError(f"the native targets failed: {self._lib.gw_plan_last_error()!r}")
        return None if code else (angles, rates)

    def reaches(self, times: np.ndarray) -> bool:
        """Whether every leg reaches its target at ``times`` (N,) [s] (:meth:`targets_at`)."""
        return self.targets_at(times) is not None

    def targets_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The joint angles [rad] and rates [rad/s] (N, n_act) at ``times`` (N,) [s],
        solved in their order as ``plan.joint_targets(robot, times)`` solves them (the
        numeric legs warm-started along them); None where one is out of reach or a solve
        does not converge (the Python reference then says which)."""
        times = doubles(times)
        if times.ndim != 1:
            raise NativeError(f"times must be one-dimensional, got shape {times.shape}")
        rows = times.size
        angles, rates = np.empty((rows, self.n_act)), np.empty((rows, self.n_act))
        failed = ints([0, 0])
        code = self._lib.gw_plan_targets(
            self._handle, 0, rows, 0.0, ptr(angles), ptr(rates), ptr(failed, INT_P), ptr(times)
        )
        if code < 0:
            raise NativeError(f"the native targets failed: {self._lib.gw_plan_last_error()!r}")
        return None if code else (angles, rates)

    def positions(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The planned base positions (N, 3) and gripper positions (N, n_legs, 3) [m] at
        ``times`` (N,) [s], in any order: ``plan.base_targets(times)[0]`` and
        ``plan.gripper_targets(times)[0]`` (to rounding)."""
        times = doubles(times)
        if times.ndim != 1:
            raise NativeError(f"times must be one-dimensional, got shape {times.shape}")
        n = times.size
        base, grippers = np.empty((n, 3)), np.empty((n, self.n_legs, 3))
        self._lib.gw_plan_positions(self._handle, n, ptr(times), ptr(base), ptr(grippers))
        return base, grippers
