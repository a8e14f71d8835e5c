"""What a run puts in the kernel beside its model: the terrain, the grips, the parts, the record.

:class:`NativeScenario`, the base class of
:class:`~gripwalk.engine.native.model.NativeModel`, holds its methods that give the
kernel a run's scenario, before :meth:`~gripwalk.engine.native.model.NativeModel.run`:
the ground and its push (:meth:`~NativeScenario.set_ground`), the rock's friction on
the free grippers (:meth:`~NativeScenario.set_feet`), the rule by which a grip breaks
(:meth:`~NativeScenario.set_grip`), the bodies' contact spheres and law
(:meth:`~NativeScenario.set_bodies`), the parts of one's own
(:meth:`~NativeScenario.set_parts`, :meth:`~NativeScenario.set_body_law`) and the
run's record (:meth:`~NativeScenario.set_record`, with the record's dtypes
:data:`GRIP_STATS` and :data:`DEPTH_STATS`).
"""

from __future__ import annotations

import ctypes

import numpy as np

from gripwalk.engine.native.arrays import check, doubles, ints, ptr
from gripwalk.engine.native.library import DOUBLE_P, INT_P, UBYTE_P, NativeError

#: One gripper's statistics in a run's record (:meth:`NativeModel.set_record`; the
#: layout of ``record::GripStats`` in record.hpp): the sum and the largest of its
#: ``|F|`` [N] and the step of the largest, its largest grip use while it holds, the
#: step of it and the force [N] and anchor normal there.
GRIP_STATS = np.dtype(
    [
        ("force_sum", np.float64),
        ("force_max", np.float64),
        ("force_step", np.int64),
        ("use_max", np.float64),
        ("use_step", np.int64),
        ("use_force", np.float64, (3,)),
        ("use_normal", np.float64, (3,)),
    ],
    align=True,
)
#: The deepest any part went below the rock in a run's record (``record::DepthStats``):
#: the depth [m], its step, the part (gripper i, or n_frames + s for the bodies' sphere s).
DEPTH_STATS = np.dtype([("depth", np.float64), ("step", np.int64), ("part", np.int64)], align=True)

#: The built-in body law's gains the kernel takes (gripwalk.world.bodies.BodyContact's).
BODY_LAW_GAINS = ("body_stiffness", "body_damping", "body_friction")


class NativeScenario:
    """The scenario's half of :class:`~gripwalk.engine.native.model.NativeModel`: the
    methods that give the kernel's model a run's terrain, grips, bodies, parts and
    record. It is a base class of ``NativeModel``, whose constructor makes the kernel's
    model (its handle, library and sizes, which these methods use): not made alone."""

    _lib: ctypes.CDLL
    _handle: ctypes.c_void_p
    nq: int
    nv: int
    n_frames: int

    def set_ground(self, terrain, stiffness: float, damping: float) -> None:
        """The terrain (a :class:`gripwalk.world.terrain.Terrain`): how far the grippers are
        below it (:meth:`run`'s ``gaps``), the bodies' ground, and the surface that
        pushes the grippers, in :meth:`run` with ``ground`` 1 or 2, with the push's
        ``stiffness`` [N/m] and ``damping`` [N s/m]."""
        tx, ty, coef = (doubles(a) for a in terrain.spline)
        extent = doubles(terrain.extent)
        hull = doubles(terrain.hull_top)
        if hull.shape != (tx.size - 7, ty.size - 7):
            raise NativeError("the terrain's hull-top table does not match its spline")
        levels = [doubles(a) for a in terrain.hull_levels]
        shapes = ints([a.shape for a in levels])
        pointers = (DOUBLE_P * max(len(levels), 1))(*(ptr(a) for a in levels))
        # the kernel reads coef, hull and the levels in place
        self._ground = (tx, ty, coef, extent, hull, levels, shapes, pointers)
        code = self._lib.gw_set_ground(
            self._handle,
            tx.size,
            ptr(tx),
            ty.size,
            ptr(ty),
            ptr(coef),
            ptr(extent),
            ptr(hull),
            float(terrain.top),
            float(stiffness),
            float(damping),
            len(levels),
            ptr(shapes, INT_P),
            pointers,
        )
        if code != 0:
            raise NativeError(
                f"the native kernel rejected the terrain: {self._lib.gw_last_error()!r}"
            )

    def set_feet(self, friction: float, feet=None) -> None:
        """The rock's friction ``mu`` on the grippers that hold nothing where the ground
        pushes them, in :meth:`run` (0: none), with ``feet`` (a
        :class:`gripwalk.world.contact.FootContacts`) whose stick anchors and sticking the
        kernel reads and updates in place after each step (its arrays must outlive the
        kernel's use)."""
        if friction > 0.0:
            if feet is None:
                raise NativeError("the rock's friction on the grippers needs their FootContacts")
            anchors, sticking = feet.anchors, feet.sticking
            if not (
                anchors.dtype == np.float64
                and anchors.flags.c_contiguous
                and anchors.shape == (self.n_frames, 3)
                and sticking.dtype == np.bool_
                and sticking.flags.c_contiguous
                and sticking.shape == (self.n_frames,)
            ):
                raise NativeError("FootContacts' arrays must be (n, 3) float64 and (n,) bool")
            self._feet = feet  # the kernel holds its arrays
            code = self._lib.gw_set_feet(
                self._handle, float(friction), ptr(anchors), ptr(sticking, UBYTE_P)
            )
        else:
            self._feet = None
            code = self._lib.gw_set_feet(self._handle, 0.0, None, None)
        if code != 0:
            raise NativeError(f"gw_set_feet failed: {self._lib.gw_last_error()!r}")

    def set_grip(
        self,
        rule: str,
        limits=(0.0, 0.0, None),
        normals=None,
        holding_force: float = 1.0,
        friction: float = 0.0,
    ) -> None:
        """When a held grip may break (:meth:`run` stops there): ``rule`` "norm" (its
        ``|F|`` above the safe radius), "pulling" (that, and the force pulls it off its
        anchor's upward unit normal) or "envelope" (its use of the envelope of
        ``limits`` = (pull-off, shear, compression or None) [N] above 1). ``normals``
        (n_frames, 3) float64, the anchors' normals, is read at every step: the caller
        keeps it alive and updates it in place. ``holding_force`` [N] is the grip use's
        scale under "norm" and "pulling" (the record's, :meth:`set_record`). ``friction``
        (mu) is the rock's under the envelope: the shear a grip's push holds
        (``ContactModel.ground_friction``)."""
        code = {"norm": 0, "pulling": 1, "envelope": 2}[rule]
        pull_off, shear, compression = limits
        if code:
            check("normals", normals, (self.n_frames, 3))
            self._normals = normals  # the kernel reads it: keep it alive
        code = self._lib.gw_set_grip(
            self._handle,
            code,
            float(holding_force),
            float(pull_off),
            float(shear),
            0.0 if compression is None else float(compression),
            float(friction),
            ptr(normals) if code else None,
        )
        if code != 0:
            raise NativeError(f"the native kernel rejected the grip: {self._lib.gw_last_error()!r}")

    #: The log's arrays that :meth:`set_record` takes, with each row's shape and dtype
    #: (n: the frames, a: the actuated joints).
    LOG_ARRAYS = (
        ("time", (), np.float64),
        ("q", ("nq",), np.float64),
        ("v", ("nv",), np.float64),
        ("q_desired", ("a",), np.float64),
        ("v_desired", ("a",), np.float64),
        ("gripper_position", ("n", 3), np.float64),
        ("gripper_force", ("n", 3), np.float64),
        ("gripper_state", ("n",), np.int8),
        ("torque", ("a",), np.float64),
        ("grip_use", ("n",), np.float64),
        ("body_force", (3,), np.float64),
        ("com", (3,), np.float64),
    )

    def set_record(self, every: int, count, grips, depth, log) -> None:
        """Keep a run's record from the next :meth:`run` on (record.hpp): each step's
        statistics into ``grips`` ((n_frames,) of :data:`GRIP_STATS`) and ``depth``
        (() of :data:`DEPTH_STATS`), and a log row for each step whose number is a
        multiple of ``every``: ``log`` maps each name of :data:`LOG_ARRAYS` to an array
        of ``capacity`` rows (the same for all), ``count`` ((1,) int64) the rows written
        so far. The kernel writes all of them in place: the caller keeps them alive.
        :meth:`run` then takes each segment's first step number and the grippers'
        states (``step``, ``states``)."""
        every = int(every)
        if every < 1:
            raise NativeError(f"every must be >= 1, got {every}")
        check("count", count, (1,), np.int64)
        check("grips", grips, (self.n_frames,), GRIP_STATS)
        check("depth", depth, (), DEPTH_STATS)
        names = [name for name, _, _ in self.LOG_ARRAYS]
        if sorted(log) != sorted(names):  # a log array the kernel would not write
            raise NativeError(f"log must have the arrays {', '.join(names)}; got {', '.join(log)}")
        capacity = log["time"].shape[0] if isinstance(log.get("time"), np.ndarray) else -1
        n_act = log["q_desired"].shape[-1] if isinstance(log.get("q_desired"), np.ndarray) else -1
        sizes = {"nq": self.nq, "nv": self.nv, "n": self.n_frames, "a": n_act}
        arrays = []
        for name, row, dtype in self.LOG_ARRAYS:
            shape = tuple(sizes.get(d, d) for d in row)
            check(f"log[{name!r}]", log.get(name), (capacity, *shape), dtype)
            arrays.append(log[name])
        self._record = (count, grips, depth, arrays)  # the kernel writes them: keep them
        pointers = [a.ctypes.data for a in (count, *arrays)]
        code = self._lib.gw_set_record(
            self._handle, every, capacity, *pointers, grips.ctypes.data, depth.ctypes.data
        )
        if code != 0:
            raise NativeError(
                f"the native kernel rejected the record: {self._lib.gw_last_error()!r}"
            )
        self._recording = True

    def set_parts(
        self,
        grip_kind: int,
        grip,
        breaks,
        torques,
        positions,
        velocities,
        forces,
        total,
        normals,
        broken,
        angles,
        rates,
        out_torques,
    ) -> None:
        """The parts of one's own that :meth:`run` calls at every step
        (:mod:`gripwalk.engine.native.parts`, which makes them): ``grip``, ``breaks`` and
        ``torques`` are each ``(C function address or None, context address or None)``;
        ``grip_kind`` 0 (the built-in Eq. (2)), 1 (``grip`` gives Eq. (2)'s force) or 2
        (the whole force). The arrays (float64, ``broken`` uint8, C-contiguous) are the
        functions' inputs and outputs: each gripper's position, velocity, the grip's
        force and the step's total force (n_frames, 3), the anchors' normals (n_frames,
        3), broken (n_frames,), the joints' angles, rates and torques (n_act,). They
        must outlive the run (the caller keeps them)."""
        nf = self.n_frames
        checks = (
            ("positions", positions, (nf, 3), np.float64),
            ("velocities", velocities, (nf, 3), np.float64),
            ("forces", forces, (nf, 3), np.float64),
            ("total", total, (nf, 3), np.float64),
            ("normals", normals, (nf, 3), np.float64),
            ("broken", broken, (nf,), np.uint8),
        )
        for name, array, shape, dtype in checks:
            check(name, array, shape, dtype)
        n_act = int(np.size(out_torques))
        for name, array in (("angles", angles), ("rates", rates), ("out_torques", out_torques)):
            check(name, array, (n_act,))
        arrays = [a.ctypes.data for _, a, _, _ in checks[:4]]
        arrays += [normals.ctypes.data, broken.ctypes.data]
        arrays += [angles.ctypes.data, rates.ctypes.data, out_torques.ctypes.data]
        code = self._lib.gw_set_parts(
            self._handle,
            int(grip_kind),
            *grip,
            *breaks,
            *torques,
            n_act,
            *arrays,
        )
        if code != 0:
            raise NativeError(
                f"the native kernel rejected the parts: {self._lib.gw_last_error()!r}"
            )

    def set_body_law(self, law, arrays) -> None:
        """A body-contact law of one's own (after :meth:`set_parts`, which clears it):
        ``law`` is ``(C function address, context address or None)`` of the kernel's
        BodiesFn, ``arrays`` its arrays (a dict): ``points``, ``velocities``,
        ``normals``, ``anchors``, ``forces``, ``new_anchors`` (rows, 3) float64,
        ``depth`` (rows,) float64, ``sticking`` (rows,) bool, with as many rows as the
        robot has contact spheres (the first rows of a step's call are its touching
        spheres). The caller keeps them for the run."""
        rows = int(np.shape(arrays["depth"])[0])
        order = ("points", "velocities", "depth", "normals", "anchors")
        for name in (*order, "forces", "new_anchors"):
            check(name, arrays[name], (rows, 3) if name != "depth" else (rows,))
        check("sticking", arrays["sticking"], (rows,), np.bool_)
        pointers = [arrays[name].ctypes.data for name in order]
        pointers.append(arrays["sticking"].ctypes.data)
        pointers += [arrays["forces"].ctypes.data, arrays["new_anchors"].ctypes.data]
        code = self._lib.gw_set_body_law(self._handle, *law, rows, *pointers)
        if code != 0:
            raise NativeError(
                f"the native kernel rejected the body law: {self._lib.gw_last_error()!r}"
            )

    def set_bodies(self, spheres, law, terrain) -> None:
        """The bodies' contact spheres (a :class:`gripwalk.world.bodies.ContactSpheres` of
        this model) and their law (:class:`gripwalk.world.bodies.BodyContact`) on ``terrain``
        (which :meth:`set_ground` must have been given), for :meth:`run` with
        ``bodies``."""
        used = sorted(spheres.reach)
        arrays = (
            ints(spheres.joints),
            doubles(spheres.centers).reshape(-1, 3),
            doubles(spheres.radii),
            ints(spheres.bodies),
            ints(used),
            doubles([spheres.reach[j] for j in used]),
        )
        joints, centers, radii, bodies, used_a, reach = arrays
        self._bodies = arrays  # kept alive beside the kernel's copy
        self.n_spheres, self.n_bodies = len(spheres), len(spheres.names)
        code = self._lib.gw_set_bodies(
            self._handle,
            self.n_spheres,
            ptr(joints, INT_P),
            ptr(centers),
            ptr(radii),
            ptr(bodies, INT_P),
            self.n_bodies,
            len(used),
            ptr(used_a, INT_P),
            ptr(reach),
            # (a law of one's own, which set_body_law gives the loop, needs none of them)
            *(float(getattr(law, name, 0.0)) for name in BODY_LAW_GAINS),
        )
        if code != 0:
            raise NativeError(
                f"the native kernel rejected the bodies: {self._lib.gw_last_error()!r}"
            )
