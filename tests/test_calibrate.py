"""The calibration script's loss and frontier (scripts/calibrate.py).

The simulations themselves are tested elsewhere; here the arithmetic that turns
six numbers into a loss, a band use and a frontier summary is checked on
hand-made numbers, and the frontier's search is driven by a stand-in evaluator.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def calibrate():
    spec = importlib.util.spec_from_file_location("calibrate", ROOT / "scripts" / "calibrate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("calibrate", module)
    spec.loader.exec_module(module)
    return module


PAPER = {
    "linear_mean": 0.084,
    "spline_mean": 0.028,
    "linear_max": 1.25,
    "spline_max": 0.48,
    "T2_max": 2.89,
    "T1_max": 7.54,
}
ALL_OK = {
    "spline_lowers_mean": True,
    "spline_lowers_max": True,
    "both_reach_goal": True,
    "slow_holds": True,
    "fast_floats": True,
}


def _entry(factors: dict[str, float], outcomes=ALL_OK, margin_ok=True, values=None):
    numbers = {k: PAPER[k] * factors.get(k, 1.0) for k in PAPER}
    return {
        "values": values or {},
        "numbers": numbers,
        "outcomes": dict(outcomes),
        "margin_ok": margin_ok,
        "loss": 0.0,
    }


def test_targets_are_the_papers_numbers(calibrate):
    # reference.md, "The paper's results": Sec. 5.2 (Fig. 10) and Sec. 5.3 (Fig. 12)
    assert {k: v[3] for k, v in calibrate.TARGETS.items()} == PAPER


def test_band_use_is_one_on_the_edge_of_the_band(calibrate):
    # +25 % and -25 % are both the edge: 1; the paper's value: 0
    assert calibrate.band_use(_entry({"spline_mean": 1.25})["numbers"]) == pytest.approx(1.0)
    assert calibrate.band_use(_entry({"T1_max": 0.75})["numbers"]) == pytest.approx(1.0)
    assert calibrate.band_use(_entry({})["numbers"]) == 0.0
    numbers = _entry({"spline_mean": 1.5, "T1_max": 0.8})["numbers"]
    assert calibrate.band_use(numbers) == pytest.approx(math.log(1.5) / math.log(1.25))
    numbers = _entry({"linear_max": 0.5, "T2_max": 1.2})["numbers"]
    assert calibrate.band_use(numbers) == pytest.approx(math.log(0.5) / math.log(0.75))
    failed = _entry({"T2_max": 0.0})["numbers"]
    assert calibrate.band_use(failed) == math.inf


def test_frontier_objective_counts_outcomes_and_margin(calibrate):
    use = math.log(1.2) / math.log(1.25)
    entry = _entry({"spline_mean": 1.2})
    assert calibrate.frontier_objective(entry) == pytest.approx(use)
    missed = _entry({"spline_mean": 1.2}, outcomes={**ALL_OK, "fast_floats": False})
    assert calibrate.frontier_objective(missed) == pytest.approx(1 + use)
    no_margin = _entry({}, margin_ok=False)
    assert calibrate.frontier_objective(no_margin) == pytest.approx(1.0)
    assert calibrate.frontier_objective(None) == 100.0


def test_loss_has_no_hinge_inside_the_band(calibrate):
    def metrics(factor):
        # four runs whose gripper 2 / gripper 3 numbers are the paper's times factor
        def run(mean, mx, g, detached=(False,) * 4, floating=False):
            summary = {
                "mean_force": [mean if k == g else 0.0 for k in range(4)],
                "max_force": [mx if k == g else 0.0 for k in range(4)],
                "detached": list(detached),
                "detach_time": [1.0 if d else None for d in detached],
                "goal_reached": not floating,
                "distance": 0.1,
                "floating": floating,
                "floating_time": 1.0 if floating else None,
            }
            return {
                "summary": summary,
                "mean": summary["mean_force"],
                "max": summary["max_force"],
                "detached": summary["detached"],
                "goal_reached": summary["goal_reached"],
                "floating": floating,
            }

        lin = run(0.084 * factor, 1.25 * factor, 1)
        spl = run(0.028 * factor, 0.48 * factor, 1)
        t2 = run(0.0, 2.89 * factor, 2)
        t1 = run(0.0, 7.54 * factor, 2, detached=(False, False, True, True), floating=True)
        return {"linear": lin, "spline": spl, "T2": t2, "T1": t1}

    assert calibrate.outcomes(metrics(1.2)) == ALL_OK  # the names of studies.comparisons
    inside = calibrate.loss(metrics(1.2))
    assert inside == pytest.approx(6 * math.log(1.2) ** 2)
    outside = calibrate.loss(metrics(1.5))
    hinge = calibrate.BAND_WEIGHT * (math.log(1.5) - math.log(1.25)) ** 2
    # T2's 2.89 x 1.5 = 4.3 N stays below the hold margin 0.9 x 5.9 N
    assert outside == pytest.approx(6 * (math.log(1.5) ** 2 + hinge))


def test_ratio_bound_is_implied_by_the_band(calibrate):
    # all six within 25 % puts mean/max at most 1.25 mean / (0.75 max)
    assert calibrate.RATIO_BOUND["linear"] == pytest.approx(1.25 * 0.084 / (0.75 * 1.25))
    assert calibrate.RATIO_BOUND["spline"] == pytest.approx(1.25 * 0.028 / (0.75 * 0.48))
    # the extreme corner of the band meets the bound exactly
    corner = _entry({"linear_mean": 1.25, "linear_max": 0.75})["numbers"]
    assert corner["linear_mean"] / corner["linear_max"] == pytest.approx(
        calibrate.RATIO_BOUND["linear"]
    )


def test_frontier_summary_of_a_made_up_history(calibrate):
    history = [
        _entry({"spline_mean": 1.6, "linear_mean": 1.1}),  # five in band, spline mean out
        _entry({"spline_mean": 1.4, "linear_max": 0.6}),  # two out
        _entry({"spline_mean": 1.3, "T1_max": 1.3}),  # the smallest band use
        _entry({}, outcomes={**ALL_OK, "fast_floats": False}),  # not counted: an outcome
        _entry({}, margin_ok=False),  # not counted: the hold margin
    ]
    for entry in history:
        entry["values"] = calibrate.current_values()
    summary = calibrate.frontier_summary(history)
    assert summary["candidates"] == 3
    assert summary["best"] is history[2]
    assert summary["most_in_band"] == 5
    count, value = summary["closest"]["spline_mean"]
    assert count == 1 and value == pytest.approx(0.028 * 1.6)
    assert summary["closest"]["linear_max"] == (0, None)
    smallest, bound = summary["ratio"]["linear"]
    assert smallest == pytest.approx(0.084 / 1.25)  # entries 3 (and 1 x 1.1 is larger)
    assert bound == calibrate.RATIO_BOUND["linear"]
    text = calibrate.format_frontier(summary)
    assert "most numbers within 25 % in one candidate: 5 of 6" in text
    assert "spline_mean +30.0 %" in text or "T1_max +30.0 %" in text


def test_frontier_search_drives_the_evaluator(calibrate, tmp_path):
    """The differential evolution passes whole populations and finds a planted optimum."""
    target = np.linspace(0.2, 0.8, len(calibrate.NAMES))

    class Planted(calibrate.Evaluator):
        """Numbers off the paper by the distance of the unit-cube point to ``target``."""

        def entries(self, candidates):
            self.calls = getattr(self, "calls", 0) + 1
            out = []
            for values in candidates:
                unit = np.array(
                    [
                        (values[n] - lo) / (hi - lo)
                        for n, lo, hi in zip(
                            calibrate.NAMES, calibrate.LOWER, calibrate.UPPER, strict=True
                        )
                    ]
                )
                entry = _entry(
                    {"spline_mean": 1.0 + float(np.abs(unit - target).max())}, values=values
                )
                self.history.append(entry)
                out.append(entry)
            return out

    evaluator = Planted(1, None, 0, tmp_path)
    summary = calibrate.frontier(evaluator, generations=30, popsize=8, seed=0)
    per_generation = 8 * len(calibrate.NAMES)
    assert len(evaluator.history) == per_generation * evaluator.calls
    assert evaluator.calls <= 31  # one call per generation: the population at once
    best = summary["best"]
    assert best["numbers"]["spline_mean"] / 0.028 - 1 < 0.05


def test_servo_values_map_to_their_bounds_and_reach_the_scenario(calibrate, tmp_path):
    names = calibrate.NAMES + tuple(calibrate.SERVO_BOUNDS)
    values = calibrate.values_of(np.ones(len(names)), names)
    for name, (lower, upper, _) in {**calibrate.BOUNDS, **calibrate.SERVO_BOUNDS}.items():
        assert values[name] == pytest.approx(upper)
        assert calibrate.values_of(np.zeros(len(names)), names)[name] == pytest.approx(lower)

    from gripwalk.engine.simulation import simulate
    from gripwalk.scenario import Scenario

    urdf = tmp_path / "model.urdf"
    urdf.write_text(calibrate.generate.urdf_text(), encoding="utf-8")
    servo = {"joint_damping": 0.02, "armature": 1e-3}
    with_servo = calibrate.simulate_run(("T2", str(urdf), 1e-3, 0, servo))
    plain = calibrate.simulate_run(("T2", str(urdf), 1e-3, 0))
    direct = simulate(
        Scenario.paper_comparison_2(2.0).replace(urdf=str(urdf), dt=1e-3, **servo)
    ).summary()
    assert with_servo["max"] == pytest.approx(direct["max_force"], rel=1e-12)
    assert abs(with_servo["max"][2] - plain["max"][2]) > 0.01
