"""A Pinocchio model rebuilt in the kernel, and its runs of Euler steps.

:class:`NativeModel` packs a model's joints, bodies and gripper frames into the
kernel's arrays (:data:`JOINT_TYPES`: the joints it knows; :func:`check_model` says
whether it can represent a model), checks the rebuilt kinematics against Pinocchio's,
and runs the kernel's steps (:meth:`NativeModel.run`: the arrays checked once, their
addresses kept). Its kinematics and its own ABA (``aba.hpp``) are callable on their
own, so that tests can hold them to Pinocchio's. What a run puts in it beside the
model (the terrain, the grips, the bodies, the parts, the record) is its base class's,
:class:`~gripwalk.engine.native.scenario.NativeScenario`.
"""

from __future__ import annotations

import ctypes

import numpy as np

from gripwalk.engine.native.arrays import check, doubles, ints, ptr
from gripwalk.engine.native.library import INT_P, NativeError, held_run, load
from gripwalk.engine.native.scenario import NativeScenario

#: Pinocchio joint types the kernel knows, by ``shortname()``.
JOINT_TYPES = {
    "JointModelFreeFlyer": 0,
    "JointModelRX": 1,
    "JointModelRY": 2,
    "JointModelRZ": 3,
    "JointModelRevoluteUnaligned": 4,
    "JointModelPX": 5,
    "JointModelPY": 6,
    "JointModelPZ": 7,
    "JointModelPrismaticUnaligned": 8,
}


def check_model(model) -> None:
    """Raise NativeError unless the kernel can represent ``model``."""
    for j in range(1, model.njoints):
        name = model.joints[j].shortname()
        if name not in JOINT_TYPES:
            raise NativeError(
                f"the native kernel does not support joint {model.names[j]!r} ({name}); "
                f"supported: {', '.join(JOINT_TYPES)}"
            )
    if model.joints[1].shortname() != "JointModelFreeFlyer":
        raise NativeError("the native kernel needs a free-flyer root joint")


class NativeModel(NativeScenario):
    """A Pinocchio model rebuilt in the kernel, with its gripper frames and gravity.

    Args:
        model: a pinocchio.Model whose joints are all in :data:`JOINT_TYPES`.
        frame_ids: the gripper frames, in the order of the forces.
        gravity: (3,) [m/s^2].

    Raises:
        NativeError: unsupported model, or the kernel's kinematics disagree with
            Pinocchio's at the neutral configuration (a conversion error).
    """

    def __init__(self, model, frame_ids, gravity) -> None:
        import pinocchio as pin

        check_model(model)
        lib = load()
        n = model.njoints - 1
        parents, types = ints(np.zeros(n)), ints(np.zeros(n))
        axes, rot, trans = np.zeros((n, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3))
        mass, lever, inertia = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
        for i, j in enumerate(range(1, model.njoints)):
            joint = model.joints[j]
            parents[i] = model.parents[j]
            types[i] = JOINT_TYPES[joint.shortname()]
            if types[i] in (4, 8):
                axes[i] = joint.extract().axis
            placement = model.jointPlacements[j]
            rot[i], trans[i] = placement.rotation, placement.translation
            body = model.inertias[j]
            mass[i], lever[i], inertia[i] = body.mass, body.lever, body.inertia
        frames = [model.frames[f] for f in frame_ids]
        f_parents = ints([f.parentJoint for f in frames])
        f_rot = doubles([f.placement.rotation for f in frames])
        f_trans = doubles([f.placement.translation for f in frames])
        armature, damping = doubles(model.armature), doubles(model.damping)
        damping[:6] = 0.0  # the free flyer is not a joint
        grav = doubles(gravity)
        keep = (parents, types, axes, rot, trans, mass, lever, inertia, armature, damping)
        keep += (f_parents, f_rot, f_trans, grav)
        handle = lib.gw_create(
            n,
            ptr(parents, INT_P),
            ptr(types, INT_P),
            *(ptr(a) for a in keep[2:10]),
            len(frames),
            ptr(f_parents, INT_P),
            ptr(f_rot),
            ptr(f_trans),
            ptr(grav),
        )
        if not handle:
            raise NativeError(f"the native kernel rejected the model: {lib.gw_last_error()!r}")
        self._lib, self._handle = lib, ctypes.c_void_p(handle)
        self.nq, self.nv = lib.gw_nq(self._handle), lib.gw_nv(self._handle)
        self.n_frames = len(frames)
        self._n_joints = n
        self._addresses: dict = {}  # run()'s checked arrays and their addresses
        self._indices_checked = None
        self._recording = False  # set_record was called
        self._stop = ctypes.c_int(0)
        self._stop_ref = ctypes.byref(self._stop)
        self._run = lib.gw_run  # (hold_gil: the same, called with the GIL held)
        if (self.nq, self.nv) != (model.nq, model.nv):
            raise NativeError(f"native model has nq, nv = {self.nq}, {self.nv}")
        # the rebuilt model must place the grippers where Pinocchio does
        data = model.createData()
        q0 = pin.neutral(model)
        rng = np.random.default_rng(0)
        q0[7:] = rng.uniform(-1.0, 1.0, model.nq - 7)
        v0 = rng.uniform(-1.0, 1.0, model.nv)
        pos, vel = self.kinematics(q0, v0)
        pin.computeJointJacobians(model, data, q0)
        for k, f in enumerate(frame_ids):
            ref = pin.updateFramePlacement(model, data, f).translation
            jac = pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:3]
            if not (np.allclose(pos[k], ref, atol=1e-12) and np.allclose(vel[k], jac @ v0)):
                raise NativeError(f"native kinematics of gripper {k + 1} disagree with Pinocchio")

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle is not None and handle.value:
            self._lib.gw_destroy(handle)
            self._handle = None

    def kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gripper positions [m] and linear velocities [m/s], world frame, (n, 3) each."""
        q, v = doubles(q), doubles(v)
        pos, vel = np.zeros((self.n_frames, 3)), np.zeros((self.n_frames, 3))
        if q.shape != (self.nq,) or v.shape != (self.nv,):
            raise NativeError(f"q, v must have {self.nq}, {self.nv} entries")
        if self._lib.gw_kinematics(self._handle, ptr(q), ptr(v), ptr(pos), ptr(vel)) != 0:
            raise NativeError(f"native kinematics failed: {self._lib.gw_last_error()!r}")
        return pos, vel

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, fext=None) -> np.ndarray:
        """The kernel's own ABA (``aba.hpp``): the acceleration (nv,) at (q, v) under ``tau``.

        ``fext`` (n_joints, 6), the universe excluded: each joint's external force in
        its frame about its origin, linear then angular, as ``pinocchio.aba``'s ``fext``
        (default none). It is the step's; this call exists so that tests can hold it to
        ``pinocchio.aba``.
        """
        q, v, tau = doubles(q), doubles(v), doubles(tau)
        n_joints = self._n_joints
        fext = np.zeros((n_joints, 6)) if fext is None else doubles(fext)
        if q.shape != (self.nq,) or v.shape != (self.nv,) or tau.shape != (self.nv,):
            raise NativeError(f"q, v, tau must have {self.nq}, {self.nv}, {self.nv} entries")
        if fext.shape != (n_joints, 6):
            raise NativeError(f"fext must have shape ({n_joints}, 6), not {fext.shape}")
        out = np.zeros(self.nv)
        code = self._lib.gw_aba(self._handle, ptr(q), ptr(v), ptr(tau), ptr(fext), ptr(out))
        if code != 0:
            raise NativeError(f"native ABA failed: {self._lib.gw_last_error()!r}")
        return out

    def time_aba(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, fext=None, calls=2000, batches=7
    ) -> tuple[float, float, float]:
        """What one ABA costs [s] at the arguments of :meth:`aba`, timed in the kernel:
        its own (aba.hpp, as the step runs it) and ``pinocchio::aba`` on the same model,
        each the least over ``batches`` of the mean of ``calls`` calls, in turn; and the
        largest difference of the two accelerations (to rounding)."""
        q, v, tau = doubles(q), doubles(v), doubles(tau)
        fext = np.zeros((self._n_joints, 6)) if fext is None else doubles(fext)
        if q.shape != (self.nq,) or v.shape != (self.nv,) or tau.shape != (self.nv,):
            raise NativeError(f"q, v, tau must have {self.nq}, {self.nv}, {self.nv} entries")
        if fext.shape != (self._n_joints, 6):
            raise NativeError(f"fext must have shape ({self._n_joints}, 6), not {fext.shape}")
        out = np.zeros(3)
        code = self._lib.gw_time_aba(
            self._handle, ptr(q), ptr(v), ptr(tau), ptr(fext), calls, batches, ptr(out)
        )
        if code != 0:
            raise NativeError(f"native ABA failed: {self._lib.gw_last_error()!r}")
        return float(out[0]), float(out[1]), float(out[2])

    def hold_gil(self) -> None:
        """Let :meth:`run` call the kernel with the GIL held: a run with parts written in
        Python (pycall.cpp), each of whose calls would otherwise take the GIL and let it
        go again (most of the engine's share of a call). pycall.cpp lets other threads
        have it once every 5 ms, as CPython's own switch interval does: a run with
        Python parts is bound to the GIL either way."""
        self._run = held_run(self._lib)

    def part_failure(self) -> tuple[int, int, int]:
        """The last failure of a part in :meth:`run` (its stop 4): which function (1 the
        grip, 2 the break rule, 3 the torques, 4 the body law), the code it returned
        (-1: an output not finite) and that output's index."""
        which, code, index = ctypes.c_int(0), ctypes.c_int(0), ctypes.c_int(0)
        self._lib.gw_part_failure(
            self._handle, ctypes.byref(which), ctypes.byref(code), ctypes.byref(index)
        )
        return which.value, code.value, index.value

    def run(
        self,
        n,
        q,
        v,
        phi,
        rate,
        jq,
        jv,
        anchor,
        held,
        gains,
        out,
        gaps,
        com,
        ground=0,
        bodies=None,
        row=0,
        step=0,
        states=None,
    ) -> tuple[int, int]:
        """Advance ``n`` Euler steps from (q, v) (float64 contiguous, updated in place).

        The arrays of rows (phi, rate, out, gaps, com, the bodies' rows) are read and
        written from their row ``row`` on, rows ``row`` .. ``row + n - 1`` for the
        steps (a driver passes its blocks whole, with the segment's first row).

        Args:
            n: steps at most.
            q, v: the state, overwritten by the state after the last step done.
            phi, rate: (>= row + n, n_act) joint targets per step, C-contiguous.
            jq, jv: actuated joints' indices in q and v (intc arrays).
            anchor: (n_frames, 3) rest points; held: (n_frames,) 1.0 or 0.0.
            gains: (K, D, kp, kd, limit or 0, dt, holding_sq, divergence_sq).
            out: (q_out, v_out, positions, forces, torques) arrays of >= row + n rows.
            gaps: (>= row + n, n_frames) each step's gripper depths below the ground
                (:meth:`gripwalk.world.terrain.Terrain.depth_below`; -inf everywhere before
                :meth:`set_ground`).
            com: (>= row + n, 3) each step's centre of mass (at the state before the
                step).
            ground: 0 no ground's push, 1 on the grippers that hold nothing, 2 on
                every gripper (the push of the terrain given to :meth:`set_ground`).
            bodies: None, or the bodies' contact (:meth:`set_bodies`): its state
                ``(anchors (n_spheres, 3) float64, sticking (n_spheres,) bool)``,
                updated in place after each step, and each step's rows ``(total
                force (>= row + n, 3), largest depth (>= row + n,), deepest sphere
                (>= row + n,) int64, touching bodies (>= row + n, n_bodies) bool)``:
                six arrays.
            row: the first row of the arrays of rows for the first step.
            step: the first step's number in the run (for the record of
                :meth:`set_record`).
            states: (n_frames,) int8, the grippers' states (0 holding, 1 swinging, 2
                detached), logged in the record (needed with one).

        Returns:
            (steps done, why it stopped: 0 all done, 1 force above the holding
            force, 2 divergence, 3 the base's (x, y) left the terrain's extent, 4 a
            part of :meth:`set_parts` failed at the step after the last one done:
            :meth:`part_failure` says how).
        """
        n, row = int(n), int(row)
        if n < 0 or row < 0:
            raise NativeError(f"n and row must be >= 0, got n = {n}, row = {row}")
        need = row + n
        at = self._address
        n_act, nf = jv.size if isinstance(jv, np.ndarray) else -1, self.n_frames
        addresses = [
            at("q", q, (self.nq,)),
            at("v", v, (self.nv,)),
            at("phi", phi, (n_act,), rows=need, row=row),
            at("rate", rate, (n_act,), rows=need, row=row),
            at("jq", jq, (n_act,), np.intc),
            at("jv", jv, (n_act,), np.intc),
            at("anchor", anchor, (nf, 3)),
            at("held", held, (nf,)),
        ]
        if jq is not self._indices_checked:  # jq and jv are the run's: checked once
            if not (np.all((jq >= 0) & (jq < self.nq)) and np.all((jv >= 0) & (jv < self.nv))):
                raise NativeError("jq, jv must index q and v")
            self._indices_checked = jq
        shapes = ((self.nq,), (self.nv,), (nf, 3), (nf, 3), (n_act,))
        names = ("q_out", "v_out", "positions", "forces", "torques")
        rows_out = [
            at(name, array, shape, rows=need, row=row)
            for name, array, shape in zip(names, out, shapes, strict=True)
        ]
        rows_out.append(at("gaps", gaps, (nf,), rows=need, row=row))
        rows_out.append(at("com", com, (3,), rows=need, row=row))
        if bodies is None:
            body_args = (0, None, None, None, None, None, None)
        else:
            if not hasattr(self, "n_spheres"):
                raise NativeError("bodies given to run() before set_bodies()")
            anchors, sticking, total, depth, deep, touch = bodies
            body_args = (
                1,
                at("anchors", anchors, (self.n_spheres, 3)),
                at("sticking", sticking, (self.n_spheres,), np.bool_),
                at("body force", total, (3,), rows=need, row=row),
                at("depth", depth, (), rows=need, row=row),
                at("deep", deep, (), np.int64, rows=need, row=row),
                at("touch", touch, (self.n_bodies,), np.bool_, rows=need, row=row),
            )
        states_a = None
        if self._recording or states is not None:  # (a controller of one's own gets them)
            states_a = at("states", states, (nf,), np.int8)
        q_a, v_a, phi_a, rate_a, jq_a, jv_a, anchor_a, held_a = addresses
        done = self._run(
            self._handle,
            n,
            q_a,
            v_a,
            phi_a,
            rate_a,
            n_act,
            jq_a,
            jv_a,
            anchor_a,
            held_a,
            int(ground),
            *gains,
            *rows_out,
            *body_args,
            int(step),
            states_a,
            self._stop_ref,
        )
        if done < 0:
            raise NativeError(f"the native step failed: {self._lib.gw_last_error()!r}")
        return int(done), int(self._stop.value)

    #: At most this many arrays' addresses are kept (:meth:`_address`).
    _ADDRESSES_KEPT = 32

    def _address(self, name, array, shape, dtype=np.float64, rows=None, row=0) -> int:
        """The address of ``array``'s row ``row`` (its start without ``rows``), once
        :func:`~gripwalk.engine.native.arrays.check` has passed it (shape ``shape``, or
        ``(>= rows, *shape)``).

        The check and the address are made once per array object and kept (with the
        array, so that its id is not reused) for the calls after: a run passes the
        same arrays at every segment. Only the number of rows is checked again."""
        seen = self._addresses.get(id(array))
        wanted = (shape, dtype, rows is None)
        if (
            seen is None
            or seen[1] != wanted
            or array.shape != seen[4]  # (its shape or dtype set in place since)
            or array.dtype != seen[5]
        ):
            check(name, array, shape, dtype, rows=rows)
            if len(self._addresses) >= self._ADDRESSES_KEPT:
                self._addresses.clear()
            row_bytes = array.strides[0] if rows is not None else 0
            seen = (array, wanted, array.ctypes.data, row_bytes, array.shape, array.dtype)
            self._addresses[id(array)] = seen
        if rows is not None and array.shape[0] < rows:
            check(name, array, shape, dtype, rows=rows)  # raises: too few rows
        return seen[2] + row * seen[3]
