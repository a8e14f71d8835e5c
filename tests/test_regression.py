"""The paper's four runs against a saved copy of their numbers (a refactor keeps every one).

``tests/data/paper_runs.npz`` holds, for each of the four runs, the force history
(every logged sample), the per-step statistics and the events, and the
reproduction's six numbers and five outcomes, as the code stood when it was
written. Both backends must give the same numbers to 1e-9 relative and the same
events: the native kernel's runs are held to the saved numbers here, and the Python
stepper's runs of the same four scenarios are held to the kernel's, to rounding, by
``tests/test_native.py::test_native_matches_python`` (its first four cases), so the
Python stepper keeps the saved numbers too without two minutes more of its steps
here. (``--write`` writes them from the Python stepper, the reference.) A change
that means to change the numbers rewrites the file on purpose::

    python tests/test_regression.py --write

and says why in its commit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from gripwalk.engine.simulation import simulate
from gripwalk.studies.paper_numbers import compare, outcomes, paper_runs

SAVED = Path(__file__).resolve().parent / "data" / "paper_runs.npz"
RTOL = 1e-9
#: forces that are zero in one run and 1e-13 N in another are the same force
ATOL = 1e-12


def _events(result) -> list[list]:
    return [[e.time, e.kind, e.gripper, e.force] for e in result.events]


def run_all(backend: str, robot=None) -> dict[str, dict]:
    """The four runs' saved quantities, keyed by run."""
    runs = paper_runs()
    results = {run.key: simulate(run.scenario, robot=robot, backend=backend) for run in runs}
    out = {
        run.key: {
            "time": results[run.key].time,
            "gripper_force": results[run.key].gripper_force,
            "mean_force": np.asarray(results[run.key].stats["mean_force"]),
            "max_force": np.asarray(results[run.key].stats["max_force"]),
            "max_force_time": np.asarray(results[run.key].stats["max_force_time"]),
            "distance": np.array(results[run.key].stats["distance"]),
            "events": _events(results[run.key]),
        }
        for run in runs
    }
    out["paper"] = {
        "numbers": [[c.label, c.gripwalk] for c in compare(results, runs)],
        "outcomes": [[o.name, bool(o.reproduced)] for o in outcomes(results, runs)],
    }
    return out


def write(path: Path = SAVED) -> None:
    data = run_all("python")
    arrays, meta = {}, {}
    for key, values in data.items():
        for name, value in values.items():
            if isinstance(value, np.ndarray):
                arrays[f"{key}/{name}"] = value
            else:
                meta[f"{key}/{name}"] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)


def load(path: Path = SAVED) -> tuple[dict[str, np.ndarray], dict]:
    with np.load(path, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files if name != "meta"}
        meta = json.loads(str(archive["meta"]))
    return arrays, meta


def test_the_paper_runs_keep_every_number(kernel, robot):
    arrays, meta = load()
    now = run_all("native", robot=robot)
    for key in ("comparison_1_spline", "comparison_1_linear", "comparison_2_T2", "comparison_2_T1"):
        for name in ("time", "gripper_force", "mean_force", "max_force", "distance"):
            np.testing.assert_allclose(
                now[key][name],
                arrays[f"{key}/{name}"],
                rtol=RTOL,
                atol=ATOL,
                err_msg=f"{key}: {name}",
            )
        np.testing.assert_array_equal(
            now[key]["max_force_time"], arrays[f"{key}/max_force_time"], err_msg=key
        )
        saved = meta[f"{key}/events"]
        assert [e[:3] for e in now[key]["events"]] == [e[:3] for e in saved], key
        for a, b in zip(now[key]["events"], saved, strict=True):
            assert (a[3] is None) == (b[3] is None), (key, a, b)
            if a[3] is not None:
                assert a[3] == pytest.approx(b[3], rel=RTOL), (key, a, b)
    numbers = meta["paper/numbers"]
    assert [label for label, _ in now["paper"]["numbers"]] == [label for label, _ in numbers]
    for (label, value), (_, saved) in zip(now["paper"]["numbers"], numbers, strict=True):
        assert value == pytest.approx(saved, rel=RTOL), label
    assert now["paper"]["outcomes"] == meta["paper/outcomes"]
    assert all(reproduced for _, reproduced in meta["paper/outcomes"])


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit(f"usage: python {Path(__file__).name} --write   (rewrites {SAVED})")
    write()
    print(f"wrote {SAVED} ({SAVED.stat().st_size / 1e6:.2f} MB)")
