"""`SimulationResult`: time histories, events and the summary of one run; save and load.

Arrays are logged every ``scenario.log_interval`` (every step when 0); the
force statistics of the summary are accumulated at every step, so decimating
the logs never changes them. Definitions used everywhere (report, CSV, tests):

- mean force of a gripper: the time average of ``|F_e|`` over the whole run
  (Eq. (2) while it holds; while it swings or after it detaches, the ground
  contact's push where it touches the terrain, else zero);
- max force: the largest ``|F_e|`` at any step.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gripwalk.analysis.result_codec import pack, unpack
from gripwalk.errors import ResultFileError
from gripwalk.world.contact import GripperState

FORMAT = "gripwalk-result"
#: The version of the result file that :meth:`SimulationResult.save` writes;
#: :meth:`SimulationResult.load` reads every version up to it. 1: every array as
#: itself in a deflated ``.npz``. 2: the logged float64 arrays in one member,
#: ``packed`` (:mod:`gripwalk.analysis.result_codec`: lossless; a one-cycle run of the paper
#: robot: 3.2 MB in version 1, 0.88 MB in version 2), and the scenario's
#: ``ground_friction`` (a version 1 file loads as 0). The scenario's files
#: (:data:`~gripwalk.scenario.PATH_FIELDS`) are stored absolute, so a result replays
#: from any folder (:func:`~gripwalk.engine.assembly.result_scenario`); a relative path of an
#: older file is read against the working directory. 3: the scenario's ``controller``
#: (before: "pd") and a "miss" event's ``distance`` (before: in its text).
FORMAT_VERSION = 3
#: Scenario fields added since a file of this format may have been written, with what
#: a run did before them (its trajectory's swings, no sway, its own period).
ADDED_SCENARIO_FIELDS = {"swing_shape": None, "controller": "pd", "sway": 0.0, "slowdown": 1.0}

ARRAY_FIELDS = (
    "time",
    "q",
    "v",
    "q_desired",
    "v_desired",
    "gripper_position",
    "gripper_position_desired",
    "gripper_force",
    "gripper_state",
    "torque",
    "grip_use",
    "body_force",
    "base_position_desired",
    "tumble_margin",
    "acceleration_margin",
    "weakest_edge",
)
#: The arrays computed from the others (the stability margins of the logged samples).
MARGIN_FIELDS = ("tumble_margin", "acceleration_margin", "weakest_edge")


#: The fewest grippers that hold the robot: with fewer, it pivots on one gripper or
#: floats free (and its stability margins are -inf, :mod:`gripwalk.analysis.stability`).
MIN_HOLDING = 2
#: The :class:`~gripwalk.world.contact.GripperState` value of a gripper that holds.
_ATTACHED = int(GripperState.ATTACHED)


def grippers_holding(gripper_state: np.ndarray) -> int | None:
    """How many grippers hold at the last logged sample of ``gripper_state`` (N, 4)
    (:class:`~gripwalk.world.contact.GripperState` values): the end of the run; None
    without a sample."""
    states = np.asarray(gripper_state)
    if states.ndim != 2 or states.shape[0] == 0:
        return None
    return int(np.count_nonzero(states[-1] == _ATTACHED))


def reaches_goal(distance: float, goal: float, tolerance: float, floating: bool) -> bool:
    """Whether a run reached its goal: the robot did not float and the distance walked
    is within the goal's tolerance on both sides, ``|distance - goal| <= tolerance``
    (all in [m]): a run that walks past the goal by more than the tolerance overshot
    it, one that stops short of it by more missed it."""
    return bool(not floating and abs(distance - goal) <= tolerance)


def force_norms(forces: np.ndarray) -> np.ndarray:
    """The lengths of forces (..., 3) [N], as the run's statistics take them (the
    driver's max_force and mean_force), so that a logged sample and the statistics
    of every step agree to the last bit."""
    return np.sqrt(np.einsum("...i,...i->...", forces, forces))


@dataclass(frozen=True)
class Event:
    """Something that happened during a run.

    Attributes:
        time: when [s].
        kind: "touchdown", "liftoff", "detach", "miss" (a touch-down too far from the
            foothold to grasp, or, with a grasp map, on rock that is not graspable),
            "collision", "body_contact" (a body, not a gripper, touches the rock: the
            ``detail`` names it), "floating", "goal", "left_terrain" (the base left
            the terrain's extent: the run ends there) or "plan_stop" (the planner
            stopped short of its goal: the leg that found no foothold, when and why,
            and how far the plan goes; :class:`~gripwalk.plan.free_gait.FreeGaitStop`).
        gripper: gripper number (1..4) or None.
        force: force norm at the event [N] or None.
        detail: free text.
        distance: a "miss" event's distance of the gripper from its foothold [m] (None
            for other events, and in files before it was kept: :func:`miss_distance_of`
            reads it from their text).
    """

    time: float
    kind: str
    gripper: int | None = None
    force: float | None = None
    detail: str = ""
    distance: float | None = field(default=None, compare=False)  # (the detail says it)


@dataclass
class SimulationResult:
    """Everything one simulation produced.

    Attributes:
        scenario: the scenario's fields (a dict, so a result loads without the code
            that made it).
        time: (N,) [s].
        q, v: (N, nq), (N, nv) Pinocchio configuration and velocity.
        q_desired, v_desired: (N, n) desired joint angles [rad] and rates [rad/s], leg by leg.
        gripper_position: (N, 4, 3) world frame [m].
        gripper_position_desired: (N, 4, 3) world frame [m].
        gripper_force: (N, 4, 3) ground reaction on each gripper, world frame [N].
        gripper_state: (N, 4) :class:`~gripwalk.world.contact.GripperState` values.
        torque: (N, n) joint torques [N m], leg by leg.
        grip_use: (N, 4) how much of its grip each held gripper's force uses (1: it
            breaks; the gripper model's ``grip_use``; 0 while it holds nothing; NaN in
            a file written before it was recorded).
        body_force: (N, 3) the rock's force on the robot's bodies (not its grippers),
            world frame [N]: zero without ``body_contact`` (NaN in a file written
            before it was recorded).
        base_position_desired: (N, 3) [m].
        tumble_margin: (N,) the tumble stability margin of each logged state [m]
            (:mod:`gripwalk.analysis.stability`; -inf with fewer than two grippers holding).
        acceleration_margin: (N,) the gravito-inertial acceleration margin [m/s^2].
        weakest_edge: (N, 2) the grippers (1-based) of its weakest edge ((0, 0) when
            fewer than two hold). NaN margins and (0, 0) in files before them.
        events: the event list.
        stats: per-step statistics (mean_force, max_force, max_force_time,
            max_grip_use, max_grip_use_time, grip_use_direction, max_depth,
            max_depth_time, max_depth_part, steps, simulated_time, distance, goal,
            goal_reached, dt; joint_q_index: q's columns of the legs' joints, leg by
            leg). A native run with Python parts of one's own also has ``part_time``:
            each part's method ("gripper StiffeningSpring.grip_force") with its
            ``calls`` and its ``seconds`` on the clock, its own share of the run's time.
        backend: the stepper that ran: "python" or "native" (None in a file written
            before it was recorded).
    """

    scenario: dict[str, Any]
    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_desired: np.ndarray
    v_desired: np.ndarray
    gripper_position: np.ndarray
    gripper_position_desired: np.ndarray
    gripper_force: np.ndarray
    gripper_state: np.ndarray
    torque: np.ndarray
    grip_use: np.ndarray
    body_force: np.ndarray
    base_position_desired: np.ndarray
    tumble_margin: np.ndarray
    acceleration_margin: np.ndarray
    weakest_edge: np.ndarray
    events: list[Event] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    backend: str | None = None

    # --- derived views ------------------------------------------------------
    @property
    def gripper_force_norm(self) -> np.ndarray:
        """(N, 4) norm of each gripper's ground reaction force [N]."""
        return force_norms(self.gripper_force)

    @property
    def base_position(self) -> np.ndarray:
        """(N, 3) base position, world frame [m]."""
        return self.q[:, :3]

    @property
    def base_orientation(self) -> np.ndarray:
        """(N, 4) base orientation quaternion (x, y, z, w)."""
        return self.q[:, 3:7]

    @property
    def joint_angles(self) -> np.ndarray:
        """(N, n) joint angles [rad], leg by leg as ``q_desired`` (the model's order in a
        file written before the order was recorded)."""
        return self.q[:, self.stats.get("joint_q_index", slice(7, None))]

    def events_of(self, kind: str) -> list[Event]:
        """The events of one kind."""
        return [e for e in self.events if e.kind == kind]

    def summary(self) -> dict[str, Any]:
        """The run in a few numbers (forces in [N], times in [s], distances in [m]).

        The force statistics (mean_force, max_force, max_force_time) are accumulated
        at *every step* of the simulation; the arrays (``gripper_force_norm`` ...) are
        logged every ``scenario.log_interval`` only, so a statistic computed from the
        arrays can differ from the summary (by a few per cent at the default 1 ms
        log interval, most for the max force of a short peak). See the module's
        docstring for the definitions.

        Keys, per gripper (4 values, gripper 1 first):

        - mean_force, max_force, max_force_time: the per-step statistics;
        - max_grip_use, max_grip_use_time, grip_use_direction: the largest use of its
          grip at any step while it held (1: it breaks; the gripper model's
          ``grip_use``), when, and which part of the force used most of it there
          ("pull-off", "shear", "compression", or "any" under the paper's rule);
        - detached (bools): a held grip broke (``|F|`` above the holding force);
          detach_time, detach_force: when and at which ``|F|`` it first broke (None
          when it did not);
        - missed (bools): a touch-down found nothing to grasp (the gripper was
          farther than ``grasp_tolerance`` from its foothold, or on rock the run's
          grasp map says is not graspable); miss_time,
          miss_distance: when and how far from its foothold it first missed (None
          when it did not);
        - never_grasped_again (bools): the gripper lost its grip (detached or
          missed) and no later touch-down grasped again, so it ended the run
          holding nothing.

        And for the run: grippers_holding (how many hold at the end of the run, the
        last logged sample; None without one), floating (at some time no gripper
        held the robot, or fewer than :data:`MIN_HOLDING` hold at the end),
        floating_time (from when: the "floating" event's time, else the first sample
        of the last stretch with fewer than two holding), goal_reached (the robot
        does not float and ``|distance - goal| <= goal_tolerance``:
        :func:`reaches_goal`), left_terrain (the base left the terrain's extent,
        which ended the run), max_depth, max_depth_time, max_depth_part (how deep [m]
        any part of the robot, a gripper or a body, went below the rock at any step,
        when, and which part: NaN and "?" in files written before it was recorded),
        body_contacts (the "body_contact" events), min_acceleration_margin,
        min_acceleration_time, weakest_edge, min_tumble_margin, min_tumble_time (the
        smallest stability margins over the logged samples, when, and the
        acceleration margin's weakest edge there; -inf once fewer than two grippers
        hold), distance, goal, simulated_time, collisions, name, and what the
        statistics and the arrays count: steps (the simulation steps the force
        statistics cover, of dt seconds) and logged_samples (the rows of the arrays,
        one every ``scenario.log_interval``).
        """
        detach_time: list[float | None] = [None] * 4
        detach_force: list[float | None] = [None] * 4
        miss_time: list[float | None] = [None] * 4
        miss_distance: list[float | None] = [None] * 4
        lost = [False] * 4  # holds nothing since its last detach or miss
        for event in self.events:
            if event.gripper is None:
                continue
            k = event.gripper - 1
            if event.kind == "detach":
                lost[k] = True
                if detach_time[k] is None:
                    detach_time[k], detach_force[k] = event.time, event.force
            elif event.kind == "miss":
                lost[k] = True
                if miss_time[k] is None:
                    miss_time[k], miss_distance[k] = event.time, miss_distance_of(event)
            elif event.kind == "touchdown":
                lost[k] = False
        floating_time = self._floating_time()
        floating = floating_time is not None
        distance, goal = float(self.stats["distance"]), float(self.stats["goal"])
        tolerance = self.scenario.get("goal_tolerance")
        if isinstance(tolerance, (int, float)):
            goal_reached = reaches_goal(distance, goal, float(tolerance), floating)
        else:  # a scenario without it (not written by gripwalk): the run's own verdict
            goal_reached = bool(self.stats["goal_reached"]) and not floating
        return {
            "name": self.scenario.get("name", ""),
            "mean_force": [float(x) for x in self.stats["mean_force"]],
            "max_force": [float(x) for x in self.stats["max_force"]],
            "max_force_time": [float(x) for x in self.stats["max_force_time"]],
            "max_grip_use": [float(x) for x in self.stats.get("max_grip_use", [math.nan] * 4)],
            "max_grip_use_time": [
                float(x) for x in self.stats.get("max_grip_use_time", [math.nan] * 4)
            ],
            "grip_use_direction": list(self.stats.get("grip_use_direction", ["?"] * 4)),
            "detached": [t is not None for t in detach_time],
            "detach_time": detach_time,
            "detach_force": [None if f is None else float(f) for f in detach_force],
            "goal_reached": goal_reached,
            "floating": floating,
            "floating_time": floating_time,
            "grippers_holding": grippers_holding(self.gripper_state),
            "distance": distance,
            "goal": goal,
            "simulated_time": float(self.stats["simulated_time"]),
            "collisions": len(self.events_of("collision")),
            "left_terrain": bool(self.events_of("left_terrain")),
            "max_depth": float(self.stats.get("max_depth", math.nan)),
            "max_depth_time": float(self.stats.get("max_depth_time", math.nan)),
            "max_depth_part": str(self.stats.get("max_depth_part", "?")),
            "body_contacts": len(self.events_of("body_contact")),
            **self._smallest_margins(),
            "missed": [t is not None for t in miss_time],
            "miss_time": miss_time,
            "miss_distance": miss_distance,
            "never_grasped_again": lost,
            "steps": int(self.stats.get("steps", 0)),
            "logged_samples": len(self.time),
        }

    def _floating_time(self) -> float | None:
        """Since when the robot floats: the "floating" event's time (no gripper held
        it), else, with fewer than :data:`MIN_HOLDING` grippers holding at the end,
        the first logged sample of the last stretch with fewer than that; None when
        it is held."""
        event = self.events_of("floating")
        if event:
            return event[0].time
        holding = grippers_holding(self.gripper_state)
        if holding is None or holding >= MIN_HOLDING:
            return None
        counts = np.count_nonzero(np.asarray(self.gripper_state) == _ATTACHED, axis=1)
        held = np.flatnonzero(counts >= MIN_HOLDING)
        return float(self.time[held[-1] + 1] if held.size else self.time[0])

    def _smallest_margins(self) -> dict[str, Any]:
        """The smallest margins over the logged samples, when, and the weakest edge."""
        out: dict[str, Any] = {}
        for name in ("tumble_margin", "acceleration_margin"):
            values = np.asarray(getattr(self, name), dtype=float)
            key = name.removesuffix("_margin")
            if values.size == 0 or np.all(np.isnan(values)):
                out[f"min_{key}_margin"], out[f"min_{key}_time"] = math.nan, math.nan
                if key == "acceleration":
                    out["weakest_edge"] = (0, 0)
                continue
            i = int(np.nanargmin(values))
            out[f"min_{key}_margin"], out[f"min_{key}_time"] = float(values[i]), float(self.time[i])
            if key == "acceleration":
                out["weakest_edge"] = tuple(int(g) for g in self.weakest_edge[i])
        return out

    def format_summary(self) -> str:
        """The summary as a small human-readable table, one line per gripper."""
        s = self.summary()
        lines = [
            f"run {s['name']}: simulated {s['simulated_time']:.3f} s",
            "gripper   mean |F| [N]   max |F| [N]   at t [s]   max use   grip",
        ]
        for k in range(4):
            lines.append(
                f"   {k + 1}      {s['mean_force'][k]:10.4f}   {s['max_force'][k]:11.4f}"
                f"   {s['max_force_time'][k]:8.4f}   {s['max_grip_use'][k]:7.3f}"
                f"   {_grip_text(s, k)}"
            )
        lines.append(_goal_text(s, self.scenario.get("goal_tolerance")) + "; " + _held_text(s))
        for event in self.events_of("left_terrain"):
            lines.append(f"LEFT THE TERRAIN at t = {event.time:.4f} s: {event.detail}")
        if s["max_depth"] > 0.0:
            lines.append(
                f"deepest below the rock: {s['max_depth'] * 1000:.2f} mm ({s['max_depth_part']}, "
                f"t = {s['max_depth_time']:.4f} s)"
                + (f"; {s['body_contacts']} body contact(s)" if s["body_contacts"] else "")
            )
        lines.append(_margin_text(s))
        lines.append(_counted(s, self.scenario))
        return "\n".join(lines)

    # --- files ----------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the result to a ``.npz`` file atomically (temporary file, then rename).

        The file is of :data:`FORMAT_VERSION`: the logged float64 arrays are packed
        losslessly (every array loads back bit for bit), the rest as in a plain
        ``.npz``; read it with :meth:`load`. The scenario's files (URDF, leg mapping,
        terrain) are stored absolute: a relative one is taken against the working
        directory (:func:`~gripwalk.scenario.absolute_paths`).
        """
        from gripwalk.scenario import absolute_paths

        target = Path(path)
        meta = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "scenario": absolute_paths(self.scenario),
            "events": [e.__dict__ for e in self.events],
            "stats": _jsonable(self.stats),
            "backend": self.backend,
        }
        arrays, meta["packed"] = pack(
            {name: np.asarray(getattr(self, name)) for name in ARRAY_FIELDS}
        )
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez_compressed(handle, meta=np.array(json.dumps(meta)), **arrays)
                handle.flush()
                os.fsync(handle.fileno())
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return target

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`, of any format version up to
        :data:`FORMAT_VERSION`.

        Raises:
            ResultFileError: missing, truncated or foreign file, or one of a newer
                format version.
        """
        source = Path(path)
        if not source.is_file():
            raise ResultFileError(f"result file {source}: no such file")
        try:
            archive = np.load(source, allow_pickle=False)
            if not isinstance(archive, np.lib.npyio.NpzFile):  # a plain .npy array
                raise ResultFileError(f"result file {source}: not a gripwalk result")
            with archive:
                meta = json.loads(str(archive["meta"]))
                if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                    raise ResultFileError(f"result file {source}: not a gripwalk result")
                version = meta.get("version", 1)
                if not isinstance(version, int) or version > FORMAT_VERSION:
                    raise ResultFileError(
                        f"result file {source}: format version {version!r}, written by a "
                        f"newer gripwalk (this one reads versions 1 to {FORMAT_VERSION})"
                    )
                packed = meta.get("packed") if version >= 2 else None
                arrays = {} if packed is None else unpack(archive["packed"], packed)
                for name in ARRAY_FIELDS:
                    if name not in arrays and name in archive.files:
                        arrays[name] = archive[name]
                if "grip_use" not in arrays:  # a file from before grip use was recorded
                    arrays["grip_use"] = np.full(arrays["gripper_state"].shape, np.nan)
                samples = arrays["time"].shape[0]
                if "body_force" not in arrays:  # from before body contact
                    arrays["body_force"] = np.full((samples, 3), np.nan)
                for name in ("tumble_margin", "acceleration_margin"):
                    if name not in arrays:  # from before the margins
                        arrays[name] = np.full(samples, np.nan)
                if "weakest_edge" not in arrays:
                    arrays["weakest_edge"] = np.zeros((samples, 2), dtype=np.int8)
            stats = meta["stats"]
            for key in ("mean_force", "max_force", "max_force_time"):
                stats[key] = np.asarray(stats[key], dtype=float)
            scenario = dict(meta["scenario"])
            if version < 2:  # written before the rock's friction on free grippers
                scenario.setdefault("ground_friction", 0.0)
            for name, value in ADDED_SCENARIO_FIELDS.items():  # what the run did then
                scenario.setdefault(name, value)
            return cls(
                scenario=scenario,
                events=[Event(**e) for e in meta["events"]],
                stats=stats,
                backend=meta.get("backend"),
                **arrays,
            )
        except ResultFileError:
            raise
        except (
            OSError,
            ValueError,  # json.JSONDecodeError included
            KeyError,
            TypeError,
            AttributeError,
            zipfile.BadZipFile,
            zlib.error,
            EOFError,
        ) as exc:
            raise ResultFileError(
                f"result file {source}: truncated or not a gripwalk result ({type(exc).__name__})"
            ) from None


def miss_distance_of(event: Event) -> float | None:
    """How far from its foothold a "miss" event's gripper was [m]: its ``distance``;
    for an event of a file saved before events kept it, read from its detail (None if
    not said)."""
    if event.distance is not None:
        return float(event.distance)
    match = _MISS_DISTANCE.match(event.detail)
    return float(match.group(1)) if match else None


#: The start of a "miss" event's detail, as the simulation loop wrote it (the files
#: before events kept their ``distance``).
_MISS_DISTANCE = re.compile(r"gripper ([-+0-9.eE]+) m from its foothold")


def _counted(s: dict[str, Any], scenario: dict[str, Any]) -> str:
    """The summary's last line: what the forces above count, and what the arrays hold."""
    dt, interval = scenario.get("dt"), scenario.get("log_interval")
    step = f" of {dt:g} s" if isinstance(dt, (int, float)) else ""
    every = (
        f"every {interval:g} s" if isinstance(interval, (int, float)) and interval else "every step"
    )
    return (
        f"forces over all {s['steps']} steps{step}; the result's arrays are logged {every} "
        f"({s['logged_samples']} samples), so a peak between two samples is only in this table"
    )


def _goal_text(s: dict[str, Any], tolerance: Any) -> str:
    """The summary's verdict on the goal: reached only within its tolerance on both
    sides (:func:`reaches_goal`), else missed or overshot, by how much."""
    distance, goal = s["distance"], s["goal"]
    walked = f"walked {distance * 1e3:.1f} mm of {goal * 1e3:.1f} mm" + (
        f", tolerance {tolerance * 1e3:g} mm" if isinstance(tolerance, (int, float)) else ""
    )
    if s["goal_reached"]:
        return f"goal reached ({walked})"
    if isinstance(tolerance, (int, float)) and abs(distance - goal) <= tolerance:
        return f"goal NOT reached: the robot floats ({walked})"
    if distance > goal:
        return f"overshot the goal by {(distance - goal) * 1e3:.1f} mm ({walked})"
    return f"goal missed by {(goal - distance) * 1e3:.1f} mm ({walked})"


def _held_text(s: dict[str, Any]) -> str:
    """The summary's verdict on the grip: held only with at least :data:`MIN_HOLDING`
    grippers holding at the end of the run, else floating, and how many hold."""
    holding = s["grippers_holding"]
    count = "" if holding is None else f"{holding} of 4 grippers hold{'s' if holding == 1 else ''}"
    if not s["floating"]:
        return "robot held by its grippers" + (f" ({count} at the end)" if count else "")
    since = f" from t = {s['floating_time']:.4f} s"
    return f"FLOATING{since}" + (f": {count} at the end" if count else "")


def _margin_text(s: dict[str, Any]) -> str:
    """The summary's line on the stability margins."""
    margin, when = s["min_acceleration_margin"], s["min_acceleration_time"]
    if math.isnan(margin):
        return "stability margins: not recorded"
    if margin == -math.inf:
        return f"stability margins: none from t = {when:.4f} s (fewer than two grippers hold)"
    a, b = s["weakest_edge"]
    return (
        f"smallest stability margins: acceleration {margin:.4g} m/s^2 at t = {when:.4f} s "
        f"(edge {a}-{b}); tumble {s['min_tumble_margin']:.4g} m at t = "
        f"{s['min_tumble_time']:.4f} s"
    )


def _grip_text(s: dict[str, Any], k: int) -> str:
    """What happened to gripper k's grip, in words (the summary's last column)."""
    parts = []
    if s["detached"][k]:
        force = s["detach_force"][k]
        parts.append(
            f"detached at {s['detach_time'][k]:.4f} s"
            + (f" (|F| = {force:.3f} N)" if force is not None else "")
        )
    if s["missed"][k]:
        distance = s["miss_distance"][k]
        parts.append(
            f"missed its grasp at {s['miss_time'][k]:.4f} s"
            + (f" ({distance * 1e3:.1f} mm from its foothold)" if distance is not None else "")
        )
    if not parts:
        return "held"
    if s["never_grasped_again"][k]:
        parts.append("never grasped again")
    return "; ".join(parts)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value
