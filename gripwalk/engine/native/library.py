"""The native kernel's shared library: its sources, its compiling and caching, its loading.

The kernel (``step.cpp``, ``targets.cpp``, ``margins.cpp`` and ``pycall.cpp``, with
the headers ``aba.hpp`` and ``record.hpp``) is one shared library, compiled in one
command (:data:`CXXFLAGS`, the headers of :func:`include_dirs`: Pinocchio's, Eigen's
and Python's) by the first C++ compiler on the PATH (``$CXX`` first).
:func:`library_path` names it in :func:`cache_dir` by a key of the sources and
headers, the Pinocchio version, the compiler, the flags and the platform; :func:`load`
loads it once per process and declares its C functions' ctypes signatures.
:class:`NativeError` is every failure of the kernel: built, loaded or used.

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

from gripwalk.errors import GripwalkError

SOURCE = Path(__file__).with_name("step.cpp")
#: The joint targets of a walk plan
#: (:class:`~gripwalk.engine.native.targets.NativePlan`), linked into the same library.
TARGETS_SOURCE = Path(__file__).with_name("targets.cpp")
#: The stability margins of logged samples
#: (:func:`~gripwalk.engine.native.margins.margin_series`), in the same library.
MARGINS_SOURCE = Path(__file__).with_name("margins.cpp")
#: The calls of a Python part of one's own from the loop (through CPython's stable C
#: API), in the same library.
PYCALL_SOURCE = Path(__file__).with_name("pycall.cpp")
#: Every source of the kernel, compiled in one command (the cache key hashes them all).
SOURCES = (SOURCE, TARGETS_SOURCE, MARGINS_SOURCE, PYCALL_SOURCE)
#: The headers the sources include (hashed into the cache key with them).
HEADERS = (Path(__file__).with_name("aba.hpp"), Path(__file__).with_name("record.hpp"))
#: Must match ``gw_abi_version`` in step.cpp.
ABI_VERSION = 17
#: Must match ``gw_targets_version`` in targets.cpp.
TARGETS_VERSION = 5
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

#: The ctypes pointer type of the kernel's float64 array arguments (the default kind
#: of :func:`gripwalk.engine.native.arrays.ptr`).
DOUBLE_P = ctypes.POINTER(ctypes.c_double)
#: The ctypes pointer type of the kernel's C int (``np.intc``) array arguments.
INT_P = ctypes.POINTER(ctypes.c_int)
#: The ctypes pointer type of the kernel's int64 array arguments.
LONGLONG_P = ctypes.POINTER(ctypes.c_longlong)
#: The ctypes pointer type of the kernel's uint8 (and bool) array arguments.
UBYTE_P = ctypes.POINTER(ctypes.c_ubyte)


def _declare(lib: ctypes.CDLL) -> None:
    _D, _I, _L, _B = DOUBLE_P, INT_P, LONGLONG_P, UBYTE_P  # (short, for the lines below)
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
    lib.gw_set_grip.argtypes = [ctypes.c_void_p, c_int] + [c_double] * 5 + [_D]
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
    lib.gw_plan_set_numeric.argtypes = [ctypes.c_void_p, c_int, c_int, _D, _D, _D, _I, _D, _D]
    lib.gw_plan_set_numeric.argtypes += [_D, _D]
    lib.gw_plan_set_numeric.argtypes += [c_double, c_int, _D]
    lib.gw_plan_targets.restype = c_int
    lib.gw_plan_targets.argtypes = [ctypes.c_void_p, ctypes.c_longlong, c_int, c_double, _D, _D]
    lib.gw_plan_targets.argtypes += [_I, _D]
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
#: library path: a run with Python parts
#: (:meth:`~gripwalk.engine.native.model.NativeModel.hold_gil`).
_HELD_RUN: dict[str, object] = {}


def held_run(lib: ctypes.CDLL):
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
