"""The compiled semi-implicit Euler step (issue 8): ``step.cpp`` through ctypes.

The kernel is the Euler stepper of the built-in parts in C++ on Pinocchio's
headers (header-only, no Python headers, no pybind11): per step the gripper
kinematics, Eq. (2) forces and the ground's push (on the free grippers, or on every
one with ``ground_under_grip``), the grippers' depths below the ground and the
centre of mass, the bodies' contact with the rock (:mod:`gripwalk.world.bodies`, with its
stick anchors), PD torques, ABA (``aba.hpp``: the kernel's own articulated-body
algorithm for a free-flying root and revolute joints, in the world convention about
the root, held to ``pinocchio.aba``; the forces enter it as external forces on
their bodies, its first pass giving the kinematics) and the integration, and the
run's record (``record.hpp``: each step's force statistics, grip use and their
peaks, the deepest point below the rock, the log rows on the log interval).
:class:`gripwalk.engine.native.stepper.NativeStepper` runs it as a stepper of the one loop
(:mod:`gripwalk.engine.driver`), which keeps what happens at events (the schedule, the
detachments, the collision and contact events, the goal, the final sample).
``targets.cpp`` (plain C++, linked into the same library) computes a walk plan's
joint targets (:class:`NativePlan`: the base and swing paths, the footholds, the
legs' analytic or numeric IK and the rates, as ``WalkPlan.joint_targets`` does), so
that the driver's plan blocks do not run numpy, and the planned positions at the
logged times;
``margins.cpp`` (plain C++ too) the stability margins of a run's logged samples
(:func:`margin_series`, as :func:`gripwalk.analysis.stability.margin_series` does), which the
driver computes after the loop.

It is compiled once per source, Pinocchio version and compiler into a cache
folder (``$GRIPWALK_NATIVE_CACHE``, else ``$XDG_CACHE_HOME/gripwalk`` or
``~/.cache/gripwalk``): on first use (:func:`ensure`, which ``simulate`` calls;
one line on stderr says so, and a lock makes concurrent processes and threads
compile it once), or beforehand by :func:`build` or ``python -m gripwalk.engine.native
build`` (``make install`` runs it). ``GRIPWALK_NATIVE_BUILD=0`` keeps it from
compiling on first use. :func:`available` only says whether a built kernel loads
(it never compiles).

Why on first use and not at install time: the kernel is a plain shared library
loaded by ctypes (no Python headers), compiled against the headers of the
Pinocchio that is installed where it runs, so the wheel stays pure Python
(``py3-none-any``, one wheel for every platform and Python), ``pip install``
never fails for want of a compiler (the Python loop is the fallback), and a
Pinocchio upgrade after the install gets a matching kernel by itself (the cache
key has its version). An install-time extension would be compiled in pip's
isolated build environment against whatever Pinocchio pip downloads there, not
the one installed beside it, and would make a compiler a requirement of every
install.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripwalk.analysis.stability import series_arguments
from gripwalk.errors import GripwalkError

SOURCE = Path(__file__).with_name("step.cpp")
#: The joint targets of a walk plan (:class:`NativePlan`), linked into the same library.
TARGETS_SOURCE = Path(__file__).with_name("targets.cpp")
#: The stability margins of logged samples (:func:`margin_series`), in the same library.
MARGINS_SOURCE = Path(__file__).with_name("margins.cpp")
#: The calls of a Python part of one's own from the loop (through CPython's stable C
#: API), in the same library.
PYCALL_SOURCE = Path(__file__).with_name("pycall.cpp")
#: Every source of the kernel, compiled in one command (the cache key hashes them all).
SOURCES = (SOURCE, TARGETS_SOURCE, MARGINS_SOURCE, PYCALL_SOURCE)
#: The headers the sources include (hashed into the cache key with them).
HEADERS = (Path(__file__).with_name("aba.hpp"), Path(__file__).with_name("record.hpp"))
#: Must match ``gw_abi_version`` in step.cpp.
ABI_VERSION = 16
#: Must match ``gw_targets_version`` in targets.cpp.
TARGETS_VERSION = 4
#: Must match ``gw_margins_version`` in margins.cpp.
MARGINS_VERSION = 2
#: The command that builds the kernel (named in error messages).
BUILD_COMMAND = "python -m gripwalk.engine.native build"
#: The environment variable that, set to 0 (or no, false, off), keeps :func:`ensure`
#: from compiling the kernel on first use.
BUILD_ENV = "GRIPWALK_NATIVE_BUILD"

#: Compiler flags. No -march=native (the kernel must match the Python loop
#: bit for bit where it can, and run on any machine sharing the cache; measured, it
#: was no faster here); no floating-point contraction (numpy does not fuse a * b +
#: c); no errno from the math functions (sqrt inlined; the results are the same);
#: hidden symbols
#: (only the C API is exported, so the header-only Pinocchio here and the
#: libpinocchio of the Python bindings never bind to each other).
CXXFLAGS = (
    "-std=c++17",
    "-O3",
    "-DNDEBUG",
    "-fPIC",
    "-shared",
    "-ffp-contract=off",
    "-fno-math-errno",
    "-fvisibility=hidden",
    "-fvisibility-inlines-hidden",
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
)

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


class NativeError(GripwalkError):
    """The native kernel cannot be built, loaded or used for this model."""


@dataclass(frozen=True)
class BuildInfo:
    """What :func:`build` did."""

    path: Path
    compiled: bool
    seconds: float
    command: tuple[str, ...]


# --- locating the toolchain ----------------------------------------------------------
def cache_dir() -> Path:
    """The folder holding built kernels."""
    env = os.environ.get("GRIPWALK_NATIVE_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "gripwalk"


def _compiler() -> str | None:
    return _find_compiler(os.environ.get("CXX"), os.environ.get("PATH"))


@functools.lru_cache(maxsize=8)
def _find_compiler(cxx: str | None, _path: str | None) -> str | None:
    """The first C++ compiler on the PATH (looked up once per $CXX and $PATH: a run
    asks for the kernel's path several times)."""
    for name in (cxx, "c++", "g++", "clang++"):
        if name and shutil.which(name):
            return name
    return None


@functools.lru_cache(maxsize=8)
def _compiler_version(cxx: str) -> str:
    try:
        out = subprocess.run([cxx, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.splitlines()[0] if out.stdout else "unknown"


def python_include() -> Path | None:
    """The folder of this Python's ``Python.h`` (for pycall.cpp), or None if it has none
    (the kernel is then built without Python parts in its loop)."""
    import sysconfig

    for key in ("include", "platinclude"):
        folder = sysconfig.get_paths().get(key)
        if folder and (Path(folder) / "Python.h").is_file():
            return Path(folder)
    return None


def include_dirs() -> list[Path]:
    """Pinocchio's and Eigen's header folders (the ``pin`` wheel's cmeel prefix and
    ``cmeel-eigen``'s, else the system's Eigen), and Python's (:func:`python_include`)."""
    found: list[Path] = []
    roots: list[Path] = []
    try:
        import pinocchio

        # .../cmeel.prefix/lib/pythonX.Y/site-packages/pinocchio/__init__.py
        roots.append(Path(pinocchio.__file__).resolve().parents[4])
    except ImportError:  # pragma: no cover
        pass
    roots += [Path(p) / "cmeel.prefix" for p in sys.path if p]
    for root in roots:
        inc = root / "include"
        if (inc / "pinocchio" / "multibody.hpp").is_file() and inc not in found:
            found.append(inc)
            break
    for root in [*roots, Path(sys.prefix), Path("/usr"), Path("/usr/local")]:
        inc = root / "include" / "eigen3"
        if (inc / "Eigen" / "Core").is_file():
            found.append(inc)
            break
    python = python_include()
    if python is not None:
        found.append(python)
    return found


def _pin_version() -> str:
    import pinocchio

    return pinocchio.__version__


def _command(cxx: str, out: Path) -> list[str]:
    incs = include_dirs()
    return [cxx, *CXXFLAGS, *(f"-I{p}" for p in incs), *map(str, SOURCES), "-o", str(out)]


def library_path() -> Path | None:
    """Where the kernel for this source, Pinocchio and compiler lives (None: no compiler)."""
    cxx = _compiler()
    if cxx is None:
        return None
    mtimes = tuple(source.stat().st_mtime_ns for source in SOURCES + HEADERS)
    return cache_dir() / f"native-{_key(cxx, mtimes)}.so"


@functools.lru_cache(maxsize=8)
def _key(cxx: str, _mtimes: tuple[int, ...]) -> str:
    """The kernel's cache key: sources, Pinocchio version, compiler, flags, platform."""
    key = hashlib.sha256()
    for source in SOURCES + HEADERS:
        key.update(source.name.encode())
        key.update(source.read_bytes())
    key.update(_pin_version().encode())
    key.update(_compiler_version(cxx).encode())
    key.update(" ".join(CXXFLAGS).encode())
    key.update(sys.platform.encode())
    # with or without Python parts (pycall.cpp's stable ABI serves any Python >= 3.11)
    key.update(b"python" if python_include() is not None else b"no python")
    return key.hexdigest()[:16]


# --- build and load ----------------------------------------------------------------
def build(force: bool = False, verbose: bool = False) -> BuildInfo:
    """Compile the kernel into :func:`cache_dir` unless it is there already.

    Raises:
        NativeError: no C++ compiler, headers missing, or the compiler failed
            (its output is in the message).
    """
    cxx = _compiler()
    if cxx is None:
        raise NativeError("no C++ compiler found (set CXX, or install g++)")
    incs = include_dirs()
    if not any((p / "pinocchio").is_dir() for p in incs):
        raise NativeError("Pinocchio's headers were not found (is the 'pin' wheel installed?)")
    if not any((p / "Eigen").is_dir() for p in incs):
        raise NativeError("Eigen's headers were not found: pip install cmeel-eigen")
    path = library_path()
    assert path is not None
    cmd = tuple(_command(cxx, path))
    if path.is_file() and not force:
        return BuildInfo(path, False, 0.0, cmd)
    path.parent.mkdir(parents=True, exist_ok=True)
    # compile to a temporary name in the same folder, then rename (atomic)
    fd, tmp_name = tempfile.mkstemp(prefix=path.stem + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        full = _command(cxx, tmp)
        if verbose:
            print(" ".join(full), flush=True)
        start = time.perf_counter()
        proc = subprocess.run(full, capture_output=True, text=True)
        seconds = time.perf_counter() - start
        if proc.returncode != 0:
            tail = "\n".join((proc.stderr or proc.stdout).splitlines()[-30:])
            raise NativeError(
                f"compiling {' and '.join(s.name for s in SOURCES)} failed ({cxx}, exit status "
                f"{proc.returncode}):\n{tail}"
            )
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _LIB.clear()
    _FAILED.pop(path, None)
    return BuildInfo(path, True, seconds, cmd)


_LIB: dict[Path, ctypes.CDLL] = {}

_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)
_L = ctypes.POINTER(ctypes.c_longlong)
_B = ctypes.POINTER(ctypes.c_ubyte)


def _declare(lib: ctypes.CDLL) -> None:
    lib.gw_abi_version.restype = ctypes.c_int
    lib.gw_last_error.restype = ctypes.c_char_p
    lib.gw_create.restype = ctypes.c_void_p
    lib.gw_create.argtypes = [ctypes.c_int, _I, _I, _D, _D, _D, _D, _D, _D, _D, _D]
    lib.gw_create.argtypes += [ctypes.c_int, _I, _D, _D, _D]
    lib.gw_destroy.argtypes = [ctypes.c_void_p]
    lib.gw_nq.argtypes = lib.gw_nv.argtypes = [ctypes.c_void_p]
    lib.gw_kinematics.restype = ctypes.c_int
    lib.gw_kinematics.argtypes = [ctypes.c_void_p, _D, _D, _D, _D]
    lib.gw_aba.restype = ctypes.c_int
    lib.gw_aba.argtypes = [ctypes.c_void_p, _D, _D, _D, _D, _D]
    lib.gw_time_aba.restype = ctypes.c_int
    lib.gw_time_aba.argtypes = [ctypes.c_void_p, _D, _D, _D, _D, ctypes.c_int, ctypes.c_int, _D]
    c_double, c_int = ctypes.c_double, ctypes.c_int
    lib.gw_set_ground.restype = c_int
    lib.gw_set_ground.argtypes = [ctypes.c_void_p, c_int, _D, c_int, _D, _D, _D, _D]
    lib.gw_set_ground.argtypes += [c_double] * 3 + [c_int, _I, ctypes.POINTER(_D)]
    lib.gw_set_bodies.restype = c_int
    lib.gw_set_bodies.argtypes = [ctypes.c_void_p, c_int, _I, _D, _D, _I, c_int, c_int, _I, _D]
    lib.gw_set_bodies.argtypes += [c_double] * 3
    lib.gw_set_feet.restype = c_int
    lib.gw_set_feet.argtypes = [ctypes.c_void_p, c_double, _D, _B]
    lib.gw_set_grip.restype = c_int
    lib.gw_set_grip.argtypes = [ctypes.c_void_p, c_int] + [c_double] * 4 + [_D]
    lib.gw_set_record.restype = c_int
    lib.gw_set_record.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_longlong]
    lib.gw_set_record.argtypes += [ctypes.c_void_p] * 15
    lib.gw_set_parts.restype = c_int
    lib.gw_set_parts.argtypes = [ctypes.c_void_p, c_int] + [ctypes.c_void_p] * 6 + [c_int]
    lib.gw_set_parts.argtypes += [ctypes.c_void_p] * 9
    lib.gw_set_body_law.restype = c_int
    lib.gw_set_body_law.argtypes = [ctypes.c_void_p] * 3 + [c_int] + [ctypes.c_void_p] * 8
    # pycall.cpp: Python parts' calls
    lib.gw_py_available.restype = c_int
    if lib.gw_py_available():
        obj = ctypes.py_object
        lib.gw_py_part.restype = ctypes.c_void_p
        lib.gw_py_part.argtypes = [obj, obj, obj, c_int, ctypes.c_void_p, c_int]
        lib.gw_py_part.argtypes += [ctypes.c_longlong] * 2 + [c_int, obj, obj, obj]
        lib.gw_py_part.argtypes += [ctypes.c_void_p] * 3
        lib.gw_py_part_free.restype = None
        lib.gw_py_part_free.argtypes = [ctypes.c_void_p]
        lib.gw_py_part_time.restype = None
        lib.gw_py_part_time.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.gw_part_failure.restype = None
    lib.gw_part_failure.argtypes = [ctypes.c_void_p, _I, _I, _I]
    lib.gw_run.restype = c_int
    # gw_run's arrays go as addresses (NativeModel.run checks them): no ctypes object
    # per array and call
    address = ctypes.c_void_p
    lib.gw_run.argtypes = [address, c_int] + [address] * 4 + [c_int] + [address] * 4 + [c_int]
    lib.gw_run.argtypes += [c_double] * 8 + [address] * 7
    lib.gw_run.argtypes += [c_int] + [address] * 6 + [ctypes.c_longlong, address, _I]
    # targets.cpp: the joint targets of a walk plan
    lib.gw_targets_version.restype = c_int
    lib.gw_plan_last_error.restype = ctypes.c_char_p
    lib.gw_plan_create.restype = ctypes.c_void_p
    lib.gw_plan_create.argtypes = [c_int, c_int, _D, _D, _D, c_int, _I, _D, _I, _D, _D, _D]
    lib.gw_plan_create.argtypes += [c_int, _D, _I]
    lib.gw_plan_destroy.argtypes = [ctypes.c_void_p]
    lib.gw_plan_set_analytic.restype = c_int
    lib.gw_plan_set_analytic.argtypes = [ctypes.c_void_p, c_int, _D, c_double, _D]
    lib.gw_plan_set_numeric.restype = c_int
    lib.gw_plan_set_numeric.argtypes = [ctypes.c_void_p, c_int, _D, _D, _D, _I, _D, _D, _D, _D]
    lib.gw_plan_set_numeric.argtypes += [c_double, c_int, _D]
    lib.gw_plan_targets.restype = c_int
    lib.gw_plan_targets.argtypes = [ctypes.c_void_p, ctypes.c_longlong, c_int, c_double, _D, _D]
    lib.gw_plan_targets.argtypes += [_I]
    lib.gw_plan_positions.restype = None
    lib.gw_plan_positions.argtypes = [ctypes.c_void_p, ctypes.c_longlong, _D, _D, _D]
    # margins.cpp: the stability margins of logged samples
    lib.gw_margins_version.restype = c_int
    lib.gw_margins.restype = c_int
    lib.gw_margins.argtypes = [ctypes.c_longlong, c_int, _D, _D, _B, c_double, _D, _D, _D]
    lib.gw_margins.argtypes += [_D, _D, _L]


def load() -> ctypes.CDLL:
    """The built kernel (loaded once per process).

    Raises:
        NativeError: it is not built for this source, Pinocchio and compiler, or
            does not load.
    """
    path = library_path()
    if path is None or not path.is_file():
        raise NativeError(f"the native kernel is not built; run `{BUILD_COMMAND}`")
    if path not in _LIB:
        try:
            lib = ctypes.CDLL(str(path))
            _declare(lib)
        except (OSError, AttributeError) as exc:
            raise NativeError(f"the native kernel {path} does not load: {exc}") from exc
        versions = (lib.gw_abi_version(), lib.gw_targets_version(), lib.gw_margins_version())
        if versions != (ABI_VERSION, TARGETS_VERSION, MARGINS_VERSION):
            raise NativeError(f"the native kernel {path} is stale; run `{BUILD_COMMAND}`")
        _LIB[path] = lib
    return _LIB[path]


#: The kernels' gw_run called with the GIL held (a ctypes.PyDLL of the same library), by
#: library path: a run with Python parts (:meth:`NativeModel.hold_gil`).
_HELD_RUN: dict[str, object] = {}


def _held_run(lib: ctypes.CDLL):
    """``lib``'s gw_run, called with the GIL held and Python's error indicator checked
    after (pycall.cpp never leaves one set)."""
    if lib._name not in _HELD_RUN:
        function = ctypes.PyDLL(lib._name).gw_run
        function.restype, function.argtypes = lib.gw_run.restype, lib.gw_run.argtypes
        _HELD_RUN[lib._name] = function
    return _HELD_RUN[lib._name]


def available() -> bool:
    """True when the kernel is built and loads (never compiles)."""
    try:
        load()
    except NativeError:
        return False
    return True


#: Why the kernel could not be built, by library path (a build is tried once per process).
_FAILED: dict[Path, str] = {}
_ENSURE_LOCK = threading.Lock()


def auto_build() -> bool:
    """Whether :func:`ensure` may compile the kernel (``$GRIPWALK_NATIVE_BUILD`` is not 0)."""
    return os.environ.get(BUILD_ENV, "1").strip().lower() not in ("0", "no", "false", "off")


def ensure() -> ctypes.CDLL:
    """The kernel, compiled into :func:`cache_dir` first if it is not there.

    The first compile prints one line on stderr (it takes 1-2 minutes; later runs
    load the cached library). Threads of this process and other processes sharing
    the cache compile it once: the others wait for it (a file lock in the cache
    folder). A failed build is not tried again in this process.

    Raises:
        NativeError: no compiler or headers, the compiler failed, ``$GRIPWALK_NATIVE_BUILD``
            is 0 and the kernel is not built, or it does not load.
    """
    with _ENSURE_LOCK:
        path = library_path()
        if path is None:
            raise NativeError("no C++ compiler found (set CXX, or install g++)")
        if path in _FAILED:
            raise NativeError(_FAILED[path])
        if not path.is_file():
            if not auto_build():
                raise NativeError(
                    f"the native kernel is not built and {BUILD_ENV}=0 keeps it from being "
                    f"compiled on first use; run `{BUILD_COMMAND}`"
                )
            print(
                f"gripwalk: compiling the native kernel once (1-2 minutes) into {path.parent}",
                file=sys.stderr,
                flush=True,
            )
            try:
                with _build_lock(path):
                    build()  # nothing to do when another process built it meanwhile
            except OSError as exc:  # a cache folder that cannot be written
                _FAILED[path] = (
                    f"the kernel cache {path.parent} cannot be written ({exc}); set "
                    "GRIPWALK_NATIVE_CACHE to a writable folder"
                )
                raise NativeError(_FAILED[path]) from None
            except NativeError as exc:
                _FAILED[path] = str(exc)
                raise
        return load()


def _build_lock(path: Path):
    """An inter-process lock for compiling ``path`` (beside it in the cache folder)."""
    from filelock import FileLock

    path.parent.mkdir(parents=True, exist_ok=True)
    return FileLock(str(path.with_name(f".{path.name}.lock")))


# --- a model in the kernel ---------------------------------------------------------
def _ptr(array: np.ndarray, kind=_D):
    return array.ctypes.data_as(kind)


def _doubles(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.float64)


def _ints(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.intc)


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


class NativeModel:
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
        parents, types = _ints(np.zeros(n)), _ints(np.zeros(n))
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
        f_parents = _ints([f.parentJoint for f in frames])
        f_rot = _doubles([f.placement.rotation for f in frames])
        f_trans = _doubles([f.placement.translation for f in frames])
        armature, damping = _doubles(model.armature), _doubles(model.damping)
        damping[:6] = 0.0  # the free flyer is not a joint
        grav = _doubles(gravity)
        keep = (parents, types, axes, rot, trans, mass, lever, inertia, armature, damping)
        keep += (f_parents, f_rot, f_trans, grav)
        handle = lib.gw_create(
            n,
            _ptr(parents, _I),
            _ptr(types, _I),
            *(_ptr(a) for a in keep[2:10]),
            len(frames),
            _ptr(f_parents, _I),
            _ptr(f_rot),
            _ptr(f_trans),
            _ptr(grav),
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
        q, v = _doubles(q), _doubles(v)
        pos, vel = np.zeros((self.n_frames, 3)), np.zeros((self.n_frames, 3))
        if q.shape != (self.nq,) or v.shape != (self.nv,):
            raise NativeError(f"q, v must have {self.nq}, {self.nv} entries")
        if self._lib.gw_kinematics(self._handle, _ptr(q), _ptr(v), _ptr(pos), _ptr(vel)) != 0:
            raise NativeError(f"native kinematics failed: {self._lib.gw_last_error()!r}")
        return pos, vel

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, fext=None) -> np.ndarray:
        """The kernel's own ABA (``aba.hpp``): the acceleration (nv,) at (q, v) under ``tau``.

        ``fext`` (n_joints, 6), the universe excluded: each joint's external force in
        its frame about its origin, linear then angular, as ``pinocchio.aba``'s ``fext``
        (default none). It is the step's; this call exists so that tests can hold it to
        ``pinocchio.aba``.
        """
        q, v, tau = _doubles(q), _doubles(v), _doubles(tau)
        n_joints = self._n_joints
        fext = np.zeros((n_joints, 6)) if fext is None else _doubles(fext)
        if q.shape != (self.nq,) or v.shape != (self.nv,) or tau.shape != (self.nv,):
            raise NativeError(f"q, v, tau must have {self.nq}, {self.nv}, {self.nv} entries")
        if fext.shape != (n_joints, 6):
            raise NativeError(f"fext must have shape ({n_joints}, 6), not {fext.shape}")
        out = np.zeros(self.nv)
        code = self._lib.gw_aba(self._handle, _ptr(q), _ptr(v), _ptr(tau), _ptr(fext), _ptr(out))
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
        q, v, tau = _doubles(q), _doubles(v), _doubles(tau)
        fext = np.zeros((self._n_joints, 6)) if fext is None else _doubles(fext)
        if q.shape != (self.nq,) or v.shape != (self.nv,) or tau.shape != (self.nv,):
            raise NativeError(f"q, v, tau must have {self.nq}, {self.nv}, {self.nv} entries")
        if fext.shape != (self._n_joints, 6):
            raise NativeError(f"fext must have shape ({self._n_joints}, 6), not {fext.shape}")
        out = np.zeros(3)
        code = self._lib.gw_time_aba(
            self._handle, _ptr(q), _ptr(v), _ptr(tau), _ptr(fext), calls, batches, _ptr(out)
        )
        if code != 0:
            raise NativeError(f"native ABA failed: {self._lib.gw_last_error()!r}")
        return float(out[0]), float(out[1]), float(out[2])

    def set_ground(self, terrain, stiffness: float, damping: float) -> None:
        """The terrain (a :class:`gripwalk.world.terrain.Terrain`): how far the grippers are
        below it (:meth:`run`'s ``gaps``), the bodies' ground, and the surface that
        pushes the grippers, in :meth:`run` with ``ground`` 1 or 2, with the push's
        ``stiffness`` [N/m] and ``damping`` [N s/m]."""
        tx, ty, coef = (_doubles(a) for a in terrain.spline)
        extent = _doubles(terrain.extent)
        hull = _doubles(terrain.hull_top)
        if hull.shape != (tx.size - 7, ty.size - 7):
            raise NativeError("the terrain's hull-top table does not match its spline")
        levels = [_doubles(a) for a in terrain.hull_levels]
        shapes = _ints([a.shape for a in levels])
        pointers = (_D * max(len(levels), 1))(*(_ptr(a) for a in levels))
        # the kernel reads coef, hull and the levels in place
        self._ground = (tx, ty, coef, extent, hull, levels, shapes, pointers)
        code = self._lib.gw_set_ground(
            self._handle,
            tx.size,
            _ptr(tx),
            ty.size,
            _ptr(ty),
            _ptr(coef),
            _ptr(extent),
            _ptr(hull),
            float(terrain.top),
            float(stiffness),
            float(damping),
            len(levels),
            _ptr(shapes, _I),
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
                self._handle, float(friction), _ptr(anchors), _ptr(sticking, _B)
            )
        else:
            self._feet = None
            code = self._lib.gw_set_feet(self._handle, 0.0, None, None)
        if code != 0:
            raise NativeError(f"gw_set_feet failed: {self._lib.gw_last_error()!r}")

    def set_grip(
        self, rule: str, limits=(0.0, 0.0, None), normals=None, holding_force: float = 1.0
    ) -> None:
        """When a held grip may break (:meth:`run` stops there): ``rule`` "norm" (its
        ``|F|`` above the safe radius), "pulling" (that, and the force pulls it off its
        anchor's upward unit normal) or "envelope" (its use of the envelope of
        ``limits`` = (pull-off, shear, compression or None) [N] above 1). ``normals``
        (n_frames, 3) float64, the anchors' normals, is read at every step: the caller
        keeps it alive and updates it in place. ``holding_force`` [N] is the grip use's
        scale under "norm" and "pulling" (the record's, :meth:`set_record`)."""
        code = {"norm": 0, "pulling": 1, "envelope": 2}[rule]
        pull_off, shear, compression = limits
        if code:
            _check("normals", normals, (self.n_frames, 3))
            self._normals = normals  # the kernel reads it: keep it alive
        code = self._lib.gw_set_grip(
            self._handle,
            code,
            float(holding_force),
            float(pull_off),
            float(shear),
            0.0 if compression is None else float(compression),
            _ptr(normals) if code else None,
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
        _check("count", count, (1,), np.int64)
        _check("grips", grips, (self.n_frames,), GRIP_STATS)
        _check("depth", depth, (), DEPTH_STATS)
        names = [name for name, _, _ in self.LOG_ARRAYS]
        if sorted(log) != sorted(names):  # a log array the kernel would not write
            raise NativeError(f"log must have the arrays {', '.join(names)}; got {', '.join(log)}")
        capacity = log["time"].shape[0] if isinstance(log.get("time"), np.ndarray) else -1
        n_act = log["q_desired"].shape[-1] if isinstance(log.get("q_desired"), np.ndarray) else -1
        sizes = {"nq": self.nq, "nv": self.nv, "n": self.n_frames, "a": n_act}
        arrays = []
        for name, row, dtype in self.LOG_ARRAYS:
            shape = tuple(sizes.get(d, d) for d in row)
            _check(f"log[{name!r}]", log.get(name), (capacity, *shape), dtype)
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
            _check(name, array, shape, dtype)
        n_act = int(np.size(out_torques))
        for name, array in (("angles", angles), ("rates", rates), ("out_torques", out_torques)):
            _check(name, array, (n_act,))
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
            _check(name, arrays[name], (rows, 3) if name != "depth" else (rows,))
        _check("sticking", arrays["sticking"], (rows,), np.bool_)
        pointers = [arrays[name].ctypes.data for name in order]
        pointers.append(arrays["sticking"].ctypes.data)
        pointers += [arrays["forces"].ctypes.data, arrays["new_anchors"].ctypes.data]
        code = self._lib.gw_set_body_law(self._handle, *law, rows, *pointers)
        if code != 0:
            raise NativeError(
                f"the native kernel rejected the body law: {self._lib.gw_last_error()!r}"
            )

    def hold_gil(self) -> None:
        """Let :meth:`run` call the kernel with the GIL held: a run with parts written in
        Python (pycall.cpp), each of whose calls would otherwise take the GIL and let it
        go again (most of the engine's share of a call). pycall.cpp lets other threads
        have it once every 5 ms, as CPython's own switch interval does: a run with
        Python parts is bound to the GIL either way."""
        self._run = _held_run(self._lib)

    def part_failure(self) -> tuple[int, int, int]:
        """The last failure of a part in :meth:`run` (its stop 4): which function (1 the
        grip, 2 the break rule, 3 the torques, 4 the body law), the code it returned
        (-1: an output not finite) and that output's index."""
        which, code, index = ctypes.c_int(0), ctypes.c_int(0), ctypes.c_int(0)
        self._lib.gw_part_failure(
            self._handle, ctypes.byref(which), ctypes.byref(code), ctypes.byref(index)
        )
        return which.value, code.value, index.value

    def set_bodies(self, spheres, law, terrain) -> None:
        """The bodies' contact spheres (a :class:`gripwalk.world.bodies.ContactSpheres` of
        this model) and their law (:class:`gripwalk.world.bodies.BodyContact`) on ``terrain``
        (which :meth:`set_ground` must have been given), for :meth:`run` with
        ``bodies``."""
        used = sorted(spheres.reach)
        arrays = (
            _ints(spheres.joints),
            _doubles(spheres.centers).reshape(-1, 3),
            _doubles(spheres.radii),
            _ints(spheres.bodies),
            _ints(used),
            _doubles([spheres.reach[j] for j in used]),
        )
        joints, centers, radii, bodies, used_a, reach = arrays
        self._bodies = arrays  # kept alive beside the kernel's copy
        self.n_spheres, self.n_bodies = len(spheres), len(spheres.names)
        code = self._lib.gw_set_bodies(
            self._handle,
            self.n_spheres,
            _ptr(joints, _I),
            _ptr(centers),
            _ptr(radii),
            _ptr(bodies, _I),
            self.n_bodies,
            len(used),
            _ptr(used_a, _I),
            _ptr(reach),
            # (a law of one's own, which set_body_law gives the loop, needs none of them)
            *(float(getattr(law, name, 0.0)) for name in BODY_LAW_GAINS),
        )
        if code != 0:
            raise NativeError(
                f"the native kernel rejected the bodies: {self._lib.gw_last_error()!r}"
            )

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
        :func:`_check` has passed it (shape ``shape``, or ``(>= rows, *shape)``).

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
            _check(name, array, shape, dtype, rows=rows)
            if len(self._addresses) >= self._ADDRESSES_KEPT:
                self._addresses.clear()
            row_bytes = array.strides[0] if rows is not None else 0
            seen = (array, wanted, array.ctypes.data, row_bytes, array.shape, array.dtype)
            self._addresses[id(array)] = seen
        if rows is not None and array.shape[0] < rows:
            _check(name, array, shape, dtype, rows=rows)  # raises: too few rows
        return seen[2] + row * seen[3]


def _check(name, array, shape, dtype=np.float64, rows=None) -> None:
    """Raise NativeError unless ``array`` is C-contiguous ``dtype`` of this shape
    (with at least ``rows`` leading rows when given)."""
    ok = isinstance(array, np.ndarray) and array.dtype == dtype and array.flags.c_contiguous
    if ok and rows is None:
        ok = array.shape == shape
    elif ok:
        ok = array.ndim == len(shape) + 1 and array.shape[0] >= rows and array.shape[1:] == shape
    if not ok:
        want = shape if rows is None else (f">= {rows}", *shape)
        got = getattr(array, "shape", type(array).__name__)
        raise NativeError(
            f"{name} must be a C-contiguous {np.dtype(dtype)} array {want}, got {got}"
        )


# --- a walk plan's joint targets in the kernel (targets.cpp) ---------------------------
class NativePlan:
    """A :class:`~gripwalk.plan.crawl.WalkPlan` and its robot's leg IK in the kernel: the
    joint targets of blocks of steps, as ``plan.joint_targets`` gives them (to
    rounding), in compiled code that releases the GIL.

    Build it with :meth:`of`, which returns None for what the kernel does not
    mirror (a plan that is not a WalkPlan or overrides its targets, a path that is
    not a :class:`~gripwalk.plan.trajectory.Path`, overlapping swings of one leg, a leg
    IK that is neither :class:`~gripwalk.model.kinematics.AnalyticLegIK` nor a
    :class:`~gripwalk.model.kinematics.NumericLegIK` with its numpy chain geometry).
    """

    def __init__(self, lib: ctypes.CDLL, handle: int, n_act: int) -> None:
        self._lib, self._handle, self.n_act = lib, ctypes.c_void_p(handle), n_act

    @classmethod
    def of(cls, plan, robot) -> NativePlan | None:
        """The plan in the kernel, or None when the kernel does not support it.

        Raises:
            NativeError: the kernel is not built or does not load.
        """
        from gripwalk.model import kinematics
        from gripwalk.model.kinematics import AnalyticLegIK, NumericLegIK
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
        footholds = _doubles(plan.footholds_world)
        if footholds.ndim != 3 or footholds.shape[1:] != (n_legs, 3):
            return None
        legs = _ints([s.leg - 1 for s in plan.swings])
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
            if type(ik) is not NumericLegIK or ik.geometry is None:
                return None
        n_act = 3 * n_legs
        if len(robot.joint_v_index) != n_act:
            return None
        lib = load()

        def flat(path):
            segments = path.segments
            t0s = _doubles([s.t0 for s in segments])
            coef = _doubles(path.coefficients)
            ends = _doubles([*path.start, *path.end, path.t0, path.tf])
            return t0s, coef, ends

        base_t0s, base_coef, base_ends = flat(plan.base)
        swing_parts = [flat(s.path) for s in plan.swings]
        counts = _ints([len(s.path) for s in plan.swings])
        swing_t0s = _doubles(np.concatenate([p[0] for p in swing_parts] or [np.zeros(0)]))
        swing_coef = _doubles(
            np.concatenate([np.ravel(p[1]) for p in swing_parts] or [np.zeros(0)])
        )
        path_rows = _ints([path.degree + 1 for path in paths])
        swing_ends = _doubles([p[2] for p in swing_parts] or np.zeros((0, 8)))
        swing_times = _doubles([(s.t_start, s.t_end) for s in plan.swings] or np.zeros((0, 2)))
        handle = lib.gw_plan_create(
            n_legs,
            len(plan.base),
            _ptr(base_t0s),
            _ptr(base_coef),
            _ptr(base_ends),
            len(plan.swings),
            _ptr(legs, _I),
            _ptr(swing_times),
            _ptr(counts, _I),
            _ptr(swing_t0s),
            _ptr(swing_coef),
            _ptr(swing_ends),
            footholds.shape[0],
            _ptr(footholds),
            _ptr(path_rows, _I),
        )
        if not handle:
            return None  # a plan it does not take (gw_plan_last_error says why)
        out = cls(lib, handle, n_act)
        for k, ik in enumerate(iks):
            if type(ik) is AnalyticLegIK:
                hip, lengths = _doubles(ik.hip_position_base), _doubles(ik.lengths)
                code = lib.gw_plan_set_analytic(
                    out._handle, k, _ptr(hip), float(ik.hip_yaw), _ptr(lengths)
                )
            else:
                g = ik.geometry
                maps = np.zeros((3, 27))
                for j, m in enumerate(g.maps):
                    maps[j, : m.size] = np.ravel(m)
                arrays = (
                    maps,
                    _doubles(g.axes_parent),
                    _doubles(g.translations),
                    _doubles(g.tip),
                    _doubles(ik.lower),
                    _doubles(ik.upper),
                    _doubles(ik.seed),
                )
                revolute = _ints(g.revolute)
                constants = _doubles(
                    [
                        kinematics._DAMPING_FLOOR,
                        kinematics._MAX_STEP,
                        kinematics._LIMIT_SLACK,
                        kinematics._EXTRAPOLATE_BELOW,
                    ]
                )
                code = lib.gw_plan_set_numeric(
                    out._handle,
                    k,
                    *(_ptr(a) for a in arrays[:3]),
                    _ptr(revolute, _I),
                    *(_ptr(a) for a in arrays[3:]),
                    float(ik.tolerance),
                    int(ik.max_iterations),
                    _ptr(constants),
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
        failed = _ints([0, 0])
        code = self._lib.gw_plan_targets(
            self._handle, int(k), int(rows), float(dt), _ptr(angles), _ptr(rates), _ptr(failed, _I)
        )
        if code < 0:
            raise NativeError(f"the native targets failed: {self._lib.gw_plan_last_error()!r}")
        return None if code else (angles, rates)

    def positions(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The planned base positions (N, 3) and gripper positions (N, n_legs, 3) [m] at
        ``times`` (N,) [s], in any order: ``plan.base_targets(times)[0]`` and
        ``plan.gripper_targets(times)[0]`` (to rounding)."""
        times = _doubles(times)
        if times.ndim != 1:
            raise NativeError(f"times must be one-dimensional, got shape {times.shape}")
        n = times.size
        base, grippers = np.empty((n, 3)), np.empty((n, self.n_act // 3, 3))
        self._lib.gw_plan_positions(self._handle, n, _ptr(times), _ptr(base), _ptr(grippers))
        return base, grippers


# --- the stability margins of logged samples in the kernel (margins.cpp) ---------------
def margin_series(
    com, grippers, grasping, mass, gravity, holding_force, acceleration
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`gripwalk.analysis.stability.margin_series` in compiled code (``margins.cpp``): its
    arguments, its checks and errors, its numbers (its operations in its order; bit
    for bit with numpy on x86-64), in arrays of its dtypes.

    Returns:
        ``(tumble (N,) [m], acceleration margin (N,) [m/s^2], weakest edge (N, 2))``,
        or None for arguments of other shapes than com (N, 3), grippers (N, n, 3),
        grasping (N, n), gravity (3,), acceleration (N, 3) and a mass of one number
        (margin_series broadcasts those, or raises, as numpy does).

    Raises:
        ConfigurationError: as margin_series (:func:`gripwalk.analysis.stability.series_arguments`).
        NativeError: the kernel is not built or does not load.
    """
    com, points, held, holding = series_arguments(com, grippers, grasping, mass, holding_force)
    samples, n = held.shape
    gravity = np.asarray(gravity, dtype=float)
    acceleration = np.asarray(acceleration, dtype=float)
    if (
        com.shape != (samples, 3)
        or points.shape != (samples, n, 3)
        or gravity.shape != (3,)
        or acceleration.shape != (samples, 3)
        or np.ndim(mass) != 0
    ):
        return None
    lib = load()
    com, points, gravity, acceleration = map(_doubles, (com, points, gravity, acceleration))
    holding, held = _doubles(holding), np.ascontiguousarray(held).view(np.uint8)
    tumble, margin = np.empty(samples), np.empty(samples)
    edges = np.empty((samples, 2), dtype=np.int64)  # margin_series's dtype=int
    code = lib.gw_margins(
        samples,
        n,
        _ptr(com),
        _ptr(points),
        _ptr(held, _B),
        float(mass),
        _ptr(gravity),
        _ptr(holding),
        _ptr(acceleration),
        _ptr(tumble),
        _ptr(margin),
        _ptr(edges, _L),
    )
    if code != 0:
        raise NativeError("the native margins failed (out of memory)")
    return tumble, margin, edges
