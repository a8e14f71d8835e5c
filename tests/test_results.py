"""`SimulationResult`: summary, save and load (atomic .npz), and bad files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import gripwalk as gw
from gripwalk.analysis.results import (
    ARRAY_FIELDS,
    FORMAT_VERSION,
    Event,
    SimulationResult,
    force_norms,
)
from gripwalk.scenario import Scenario

N = 25  # logged samples


def make_result(seed: int = 0) -> SimulationResult:
    """A small synthetic result with every field filled (no simulation needed)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(N, 19))
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    events = [
        Event(0.0, "liftoff", 1),
        Event(1.0, "touchdown", 1),
        Event(1.25, "detach", 3, 6.125, "|F| = 6.125 N > 5.9 N"),
        Event(1.5, "detach", 3, 7.0, "a second detach of 3 is not its first"),
        Event(2.0, "floating", None, None, "no gripper holds the robot any more"),
    ]
    stats = {
        "mean_force": rng.uniform(0, 1, 4),
        "max_force": rng.uniform(1, 2, 4),
        "max_force_time": rng.uniform(0, 8, 4),
        "steps": 12345,
        "simulated_time": 2.469,
        "distance": 0.0123,
        "goal": 0.1,
        "goal_reached": False,
        "dt": 2e-4,
    }
    return SimulationResult(
        scenario=Scenario.paper_comparison_1("linear").to_dict(),
        time=np.linspace(0.0, 2.469, N),
        q=q,
        v=rng.normal(size=(N, 18)),
        q_desired=rng.normal(size=(N, 12)),
        v_desired=rng.normal(size=(N, 12)),
        gripper_position=rng.normal(size=(N, 4, 3)),
        gripper_position_desired=rng.normal(size=(N, 4, 3)),
        gripper_force=rng.normal(size=(N, 4, 3)),
        gripper_state=rng.integers(0, 3, size=(N, 4)).astype(np.int8),
        torque=rng.normal(size=(N, 12)),
        grip_use=rng.uniform(0, 1, size=(N, 4)),
        body_force=rng.normal(size=(N, 3)),
        tumble_margin=rng.normal(size=N),
        acceleration_margin=rng.normal(size=N),
        weakest_edge=rng.integers(0, 5, size=(N, 2)).astype(np.int8),
        base_position_desired=rng.normal(size=(N, 3)),
        events=events,
        stats=stats,
    )


@pytest.fixture
def result():
    return make_result()


@pytest.fixture
def saved(tmp_path, result):
    path = tmp_path / "run.npz"
    result.save(path)
    return path


def test_summary_keys_and_values(result):
    summary = result.summary()
    assert summary["detached"] == [False, False, True, False]
    assert summary["detach_time"] == [None, None, 1.25, None]  # the first detach of gripper 3
    assert summary["floating"] is True
    assert summary["floating_time"] == 2.0
    assert summary["goal_reached"] is False
    assert summary["distance"] == 0.0123
    assert summary["mean_force"] == result.stats["mean_force"].tolist()
    assert all(type(x) is float for x in summary["mean_force"] + summary["max_force"])
    assert summary["name"] == "comparison_1_linear"
    assert "gripper   mean |F| [N]" in result.format_summary()


def test_summary_tells_detached_missed_and_never_grasped_again_apart():
    """Per gripper: a broken grip (when, which force), a miss (when, how far) and
    whether a later touch-down grasped again."""
    result = make_result()
    result.events = [
        Event(0.5, "detach", 1, 6.5, "|F| = 6.500 N > 5.9 N"),
        Event(
            0.75,
            "miss",
            2,
            None,
            "gripper 0.0299 m from its foothold > grasp_tolerance 0.01 m: nothing to grasp",
        ),
        Event(
            1.0,
            "miss",
            3,
            None,
            "gripper 0.0150 m from its foothold > grasp_tolerance 0.01 m: nothing to grasp",
        ),
        Event(1.5, "touchdown", 3),  # a regrasp: gripper 3 holds again
        Event(2.0, "miss", 2, None, "gripper 0.0400 m from its foothold: the second miss"),
    ]
    result.gripper_state[-1] = [2, 2, 1, 1]  # at the end: 3 (grasped again) and 4 hold
    s = result.summary()
    assert s["detached"] == [True, False, False, False]
    assert s["detach_time"] == [0.5, None, None, None]
    assert s["detach_force"] == [6.5, None, None, None]
    assert s["missed"] == [False, True, True, False]
    assert s["miss_time"] == [None, 0.75, 1.0, None]  # the first miss
    assert s["miss_distance"] == [None, 0.0299, 0.0150, None]
    assert s["never_grasped_again"] == [True, True, False, False]
    assert s["floating"] is False  # no "floating" event, and two grippers hold at the end
    assert s["grippers_holding"] == 2
    lines = result.format_summary().splitlines()
    assert lines[1].endswith("   grip")
    assert lines[2].endswith("detached at 0.5000 s (|F| = 6.500 N); never grasped again")
    assert lines[3].endswith(
        "missed its grasp at 0.7500 s (29.9 mm from its foothold); never grasped again"
    )
    assert lines[4].endswith("missed its grasp at 1.0000 s (15.0 mm from its foothold)")
    assert lines[5].endswith("   held")


def test_summary_of_a_floating_walk_does_not_say_held():
    """Comparison II at T = 0.5 s: every touch-down misses and the robot floats."""
    result = gw.simulate(Scenario.paper_comparison_2(period=0.5).replace(cycles=1))
    s = result.summary()
    assert s["missed"] == [True] * 4 and s["never_grasped_again"] == [True] * 4
    assert s["floating"] and not s["goal_reached"]
    assert all(0.01 < d < 0.1 for d in s["miss_distance"])  # beyond the 1 cm grasp tolerance
    # each miss's distance as the loop measured it (not read back from the text), and
    # the same distance the logged gripper position and its planned foothold give
    misses = [e for e in result.events if e.kind == "miss"]
    for event in misses:
        assert event.distance is not None
        assert f"gripper {event.distance:.4f} m from its foothold" in event.detail
        k = int(np.searchsorted(result.time, event.time))  # (touch-downs fall on the log)
        assert result.time[k] == pytest.approx(event.time, abs=1e-12)
        plan = result.gripper_position_desired[k, event.gripper - 1]
        gap = np.linalg.norm(result.gripper_position[k, event.gripper - 1] - plan)
        assert gap == pytest.approx(event.distance, abs=1e-9)
    text = result.format_summary()
    assert " held" not in text and text.count("never grasped again") == 4


def test_derived_views(result):
    # the lengths, as the statistics take them (to the bit) and as numpy's norm does
    # (to rounding: it sums the squares in another order)
    np.testing.assert_array_equal(result.gripper_force_norm, force_norms(result.gripper_force))
    np.testing.assert_allclose(
        result.gripper_force_norm, np.linalg.norm(result.gripper_force, axis=-1), rtol=1e-15
    )
    assert result.gripper_force_norm.shape == (N, 4)
    np.testing.assert_array_equal(result.base_position, result.q[:, :3])
    np.testing.assert_array_equal(result.joint_angles, result.q[:, 7:])
    assert [e.kind for e in result.events_of("detach")] == ["detach", "detach"]


def test_save_load_round_trip_preserves_everything(saved, result):
    loaded = SimulationResult.load(saved)
    for name in ARRAY_FIELDS:
        original, back = getattr(result, name), getattr(loaded, name)
        assert back.dtype == original.dtype, name
        np.testing.assert_array_equal(back, original, err_msg=name)
    assert loaded.summary() == result.summary()
    assert loaded.events == result.events
    assert loaded.scenario == result.scenario
    assert Scenario.from_dict(loaded.scenario) == Scenario.paper_comparison_1("linear")
    for key in ("mean_force", "max_force", "max_force_time"):
        np.testing.assert_array_equal(loaded.stats[key], result.stats[key])
    for key in ("steps", "simulated_time", "distance", "goal", "goal_reached", "dt"):
        assert loaded.stats[key] == result.stats[key], key


def test_save_returns_the_path_and_creates_folders(tmp_path, result):
    path = tmp_path / "deep" / "er" / "run.npz"
    assert result.save(path) == path
    assert path.is_file()
    assert sorted(os.listdir(path.parent)) == ["run.npz"]


def test_missing_file(tmp_path):
    with pytest.raises(gw.ResultFileError, match=r"nothing\.npz: no such file"):
        SimulationResult.load(tmp_path / "nothing.npz")


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5, 0.9, 0.999])
def test_truncated_file(tmp_path, saved, fraction):
    data = saved.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(gw.ResultFileError, match=r"cut\.npz: truncated or not a gripwalk result"):
        SimulationResult.load(cut)


def test_corrupted_file(tmp_path, saved):
    data = bytearray(saved.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(gw.ResultFileError, match=r"corrupt\.npz"):
        SimulationResult.load(bad)


@pytest.mark.parametrize("seed", range(5))
def test_random_bytes(tmp_path, seed):
    path = tmp_path / "random.npz"
    path.write_bytes(np.random.default_rng(seed).bytes(2000))
    with pytest.raises(
        gw.ResultFileError, match=r"random\.npz: truncated or not a gripwalk result"
    ):
        SimulationResult.load(path)


def test_plain_npz_without_meta(tmp_path, result):
    path = tmp_path / "plain.npz"
    np.savez(path, **{name: getattr(result, name) for name in ARRAY_FIELDS})
    with pytest.raises(gw.ResultFileError, match=r"plain\.npz: truncated or not a gripwalk result"):
        SimulationResult.load(path)


def test_plain_npy_array(tmp_path):
    path = tmp_path / "array.npy"
    np.save(path, np.arange(10.0))
    with pytest.raises(gw.ResultFileError, match=r"array\.npy: not a gripwalk result"):
        SimulationResult.load(path)


@pytest.mark.parametrize(
    "meta",
    [
        {"format": "someone-else", "version": 1},
        [1, 2, 3],
        "just text",
        {"format": "gripwalk-result", "version": 1},  # no stats, scenario, events
        {"format": "gripwalk-result", "scenario": {}, "stats": {}, "events": []},
        {
            "format": "gripwalk-result",
            "scenario": {},
            "stats": {"mean_force": [0], "max_force": [0], "max_force_time": [0]},
            "events": [{"when": 1.0}],
        },
    ],
)
def test_npz_with_foreign_meta(tmp_path, result, meta):
    path = tmp_path / "foreign.npz"
    arrays = {name: getattr(result, name) for name in ARRAY_FIELDS}
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    with pytest.raises(gw.ResultFileError, match=r"foreign\.npz: .*not a gripwalk result"):
        SimulationResult.load(path)


def test_save_is_atomic_when_the_write_fails(tmp_path, monkeypatch, saved):
    before = saved.read_bytes()
    other = make_result(seed=1)

    def failing_savez(file, *args, **kwargs):
        file.write(b"PK\x03\x04 half an archive")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", failing_savez)
    with pytest.raises(OSError, match="disk full"):
        other.save(saved)
    monkeypatch.undo()
    assert saved.read_bytes() == before  # the previous file is intact
    assert sorted(os.listdir(saved.parent)) == ["run.npz"]  # no temporary file left behind
    np.testing.assert_array_equal(SimulationResult.load(saved).q, make_result().q)


def test_save_is_atomic_when_interrupted(tmp_path, monkeypatch, saved):
    before = saved.read_bytes()

    def interrupted(file, *args, **kwargs):
        file.write(b"PK\x03\x04")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        make_result(seed=2).save(saved)
    monkeypatch.undo()
    assert saved.read_bytes() == before
    assert sorted(os.listdir(saved.parent)) == ["run.npz"]


def test_save_replaces_an_existing_file(saved):
    other = make_result(seed=3)
    other.save(saved)
    np.testing.assert_array_equal(SimulationResult.load(saved).q, other.q)
    assert sorted(os.listdir(saved.parent)) == ["run.npz"]


def test_the_summary_says_what_it_counts_and_the_arrays_what_they_log():
    """The statistics cover every step; the arrays are logged every log_interval."""
    short = Scenario.paper_comparison_2(period=2.0).replace(cycles=1, settle_time=0.0)
    logged = gw.simulate(short)
    s = logged.summary()
    assert s["steps"] == round(short.duration / short.dt) == 10000
    assert s["logged_samples"] == len(logged.time) == round(short.duration / 1e-3) + 1
    peaks = logged.gripper_force_norm.max(axis=0)
    assert np.all(peaks <= np.array(s["max_force"]))  # a sample never beats every step
    assert logged.format_summary().splitlines()[-1] == (
        "forces over all 10000 steps of 0.0002 s; the result's arrays are logged every "
        "0.001 s (2001 samples), so a peak between two samples is only in this table"
    )
    every = gw.simulate(short.replace(log_interval=0.0))
    np.testing.assert_allclose(every.gripper_force_norm.max(axis=0), s["max_force"], rtol=1e-12)
    assert every.summary()["logged_samples"] == 10001
    assert "arrays are logged every step (10001 samples)" in every.format_summary()


# --- the file's size and its lossless packing (format version 2) ------------------------
DATA = Path(__file__).parent / "data"


def bits_equal(a: np.ndarray, b: np.ndarray) -> bool:
    """The same dtype, shape and bytes (NaN payloads and the sign of zero included)."""
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def test_round_trip_is_bit_for_bit_with_nan_inf_negative_zero_and_denormals(tmp_path):
    result = make_result()
    nan_payload = np.array([0x7FF8_DEAD_BEEF_0001, 0xFFF0_0000_0000_0001], np.uint64)
    result.q[3, 0] = -0.0
    result.v[:, 2] = -0.0
    result.gripper_force[4, 1, :2] = nan_payload.view(np.float64)  # a quiet and a signalling NaN
    result.torque[5, 3], result.torque[6, 3] = np.inf, -np.inf
    result.tumble_margin[10:] = -np.inf
    result.grip_use[:, 0] = 5e-324
    result.body_force[:] = np.nan
    result.acceleration_margin[:] = np.cumsum(result.acceleration_margin)  # smooth and not
    path = result.save(tmp_path / "odd.npz")
    loaded = SimulationResult.load(path)
    for name in ARRAY_FIELDS:
        assert bits_equal(getattr(loaded, name), getattr(result, name)), name


@pytest.mark.parametrize("samples", [0, 1, 2, 9, 11, 40])
def test_the_codec_gives_back_any_bits_at_any_length(samples):
    """Random bit patterns (every kind of float64) and smooth columns, fewer samples
    than the predictor's window, as many, and more."""
    from gripwalk.analysis.result_codec import MAX_ORDER, decode, encode

    rng = np.random.default_rng(samples)
    t = np.linspace(0.0, 1.0, samples)
    columns = np.column_stack(
        [
            rng.integers(0, 2**64, size=samples, dtype=np.uint64).view(np.float64),
            np.sin(3.0 * t),
            -np.cos(t) * 1e-300,
            np.zeros(samples),
            np.full(samples, -0.0),
            t,
        ]
    )
    stored, orders = encode(columns)
    assert stored.dtype == np.uint8 and stored.shape == (8, columns.size)
    assert bits_equal(decode(stored, orders, samples, MAX_ORDER), columns)


@pytest.fixture(scope="module")
def one_cycle():
    """The paper robot's default walk, one gait cycle (4.25 s, 4251 logged samples)."""
    return gw.simulate(Scenario(cycles=1))


def test_a_one_cycle_result_file_is_under_1_mb_and_loads_back_bit_for_bit(tmp_path, one_cycle):
    path = one_cycle.save(tmp_path / "one_cycle.npz")
    assert one_cycle.time.size == 4251
    size = path.stat().st_size
    assert size < 1_000_000, f"{size} bytes"
    plain = tmp_path / "plain.npz"  # version 1's way: every array deflated as itself
    np.savez_compressed(plain, **{name: getattr(one_cycle, name) for name in ARRAY_FIELDS})
    assert size < plain.stat().st_size / 3
    loaded = SimulationResult.load(path)
    for name in ARRAY_FIELDS:
        assert bits_equal(getattr(loaded, name), getattr(one_cycle, name)), name
    assert loaded.summary() == one_cycle.summary()
    with np.load(path) as archive:  # the logs in one member, the small integer arrays as such
        assert sorted(archive.files) == ["gripper_state", "meta", "packed", "weakest_edge"]
        assert json.loads(str(archive["meta"]))["version"] == FORMAT_VERSION


def test_a_version_1_file_still_loads():
    """tests/data/result_v1.npz was written by the version 1 save (every array as
    itself); it loads to the arrays it holds, bit for bit."""
    path = DATA / "result_v1.npz"
    loaded = SimulationResult.load(path)
    with np.load(path) as archive:
        assert json.loads(str(archive["meta"]))["version"] == 1
        for name in ARRAY_FIELDS:
            assert bits_equal(getattr(loaded, name), archive[name]), name
    assert loaded.backend == "python"
    assert loaded.summary()["detached"] == [False, False, True, False]
    # (it keeps the gains it ran with; the presets leave them to the robot now; the sway
    # and the slowdown came after it: it walked without a sway, at its own period)
    now = Scenario.paper_comparison_1("linear").replace(kp=3.0, kd=0.02).to_dict()
    assert now.pop("sway") is None and now.pop("slowdown") is None
    now.update(sway=0.0, slowdown=1.0)
    assert loaded.scenario == now


def test_a_file_of_a_newer_format_version_is_refused(tmp_path, saved):
    with np.load(saved) as archive:
        members = {name: archive[name] for name in archive.files}
    meta = json.loads(str(members.pop("meta")))
    meta["version"] = 99
    newer = tmp_path / "newer.npz"
    np.savez_compressed(newer, meta=np.array(json.dumps(meta)), **members)
    with pytest.raises(
        gw.ResultFileError, match=r"newer\.npz: format version 99, written by a newer gripwalk"
    ):
        SimulationResult.load(newer)
