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
``~/.cache/gripwalk``) on first use (:func:`ensure`, which ``simulate`` calls), or
beforehand by :func:`build` or ``python -m gripwalk.engine.native build``;
:func:`available` only says whether a built kernel loads (it never compiles).

The package's modules, whose public names are imported here too (``native.ensure``,
``native.NativeModel``, ...):

- :mod:`~gripwalk.engine.native.library`: the kernel's shared library: its sources
  and flags, the compiler and the headers, the cache folder and key
  (:func:`library_path`), compiling it (:func:`build`, :func:`ensure`) and loading
  it (:func:`load`, :func:`available`), and :class:`NativeError`;
- :mod:`~gripwalk.engine.native.arrays`: the numpy arrays of the kernel's calls as
  ctypes pointers, converted and checked;
- :mod:`~gripwalk.engine.native.model`: :class:`NativeModel`, a Pinocchio model
  rebuilt in the kernel (:func:`check_model`), and its runs of steps;
- :mod:`~gripwalk.engine.native.scenario`: what a run puts in it beside the model
  (the terrain, the grips, the bodies, the parts, the record: ``NativeModel``'s base
  class), and the record's dtypes :data:`GRIP_STATS` and :data:`DEPTH_STATS`;
- :mod:`~gripwalk.engine.native.targets`: :class:`NativePlan`, a walk plan's joint
  targets in the kernel;
- :mod:`~gripwalk.engine.native.margins`: :func:`margin_series`, the stability
  margins of logged samples in the kernel;
- :mod:`~gripwalk.engine.native.stepper`, :mod:`~gripwalk.engine.native.parts`: the
  stepper of the loop, and the parts of one's own in the kernel's loop.
"""

from __future__ import annotations

from gripwalk.engine.native.library import (
    ABI_VERSION,
    BUILD_COMMAND,
    BUILD_ENV,
    CXXFLAGS,
    HEADERS,
    MARGINS_SOURCE,
    MARGINS_VERSION,
    PYCALL_SOURCE,
    SOURCE,
    SOURCES,
    TARGETS_SOURCE,
    TARGETS_VERSION,
    BuildInfo,
    NativeError,
    auto_build,
    available,
    build,
    cache_dir,
    ensure,
    include_dirs,
    library_path,
    load,
    python_include,
)
from gripwalk.engine.native.margins import margin_series
from gripwalk.engine.native.model import JOINT_TYPES, NativeModel, check_model
from gripwalk.engine.native.scenario import BODY_LAW_GAINS, DEPTH_STATS, GRIP_STATS
from gripwalk.engine.native.targets import NativePlan

__all__ = [
    "ABI_VERSION",
    "BODY_LAW_GAINS",
    "BUILD_COMMAND",
    "BUILD_ENV",
    "CXXFLAGS",
    "DEPTH_STATS",
    "GRIP_STATS",
    "HEADERS",
    "JOINT_TYPES",
    "MARGINS_SOURCE",
    "MARGINS_VERSION",
    "PYCALL_SOURCE",
    "SOURCE",
    "SOURCES",
    "TARGETS_SOURCE",
    "TARGETS_VERSION",
    "BuildInfo",
    "NativeError",
    "NativeModel",
    "NativePlan",
    "auto_build",
    "available",
    "build",
    "cache_dir",
    "check_model",
    "ensure",
    "include_dirs",
    "library_path",
    "load",
    "margin_series",
    "python_include",
]
