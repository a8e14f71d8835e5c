"""``gripwalk reproduce``: the paper's Comparisons I and II, its figures and a report.

Writes to ``--out``:

- ``comparison_1_forces.png``: gripper 2, spline against linear (the paper's Fig. 10);
- ``comparison_2_forces.png``: gripper 3, T = 2 s against T = 1 s (Fig. 12), with the
  paper's peak (7.54 N at 1.5 s) marked;
- ``snapshots_<run>.png``: the robot on the terrain at six instants of each run
  (Figs. 9 and 11);
- ``summary.csv``: one row per run and gripper (with the paper's max force and, for
  T = 1 s, its time beside gripwalk's, and every detachment and floating time);
- ``report.md``: the paper's numbers beside gripwalk's, the outcomes and the T = 1 s
  timeline (when gripper 3 peaks and each gripper detaches, against the paper's 1.5 s).
"""

from __future__ import annotations

import argparse
import sys

from gripwalk.commands.options import add_ground_contact_flag

NAME = "reproduce"
HELP = "run the paper's Comparisons I and II and write figures, summary.csv and report.md"
ORDER = 10

#: Files written besides the snapshots.
FORCE_FIGURES = {
    "comparison_1_forces.png": (
        ("comparison_1_linear", "comparison_1_spline"),
        ("linear", "spline"),
        2,
        "Comparison I (T = 4 s): ground reaction force of gripper 2 (paper Fig. 10)",
    ),
    "comparison_2_forces.png": (
        ("comparison_2_T2", "comparison_2_T1"),
        ("T = 2 s (2.5 cm/s)", "T = 1 s (5 cm/s)"),
        3,
        "Comparison II (spline): ground reaction force of gripper 3 (paper Fig. 12)",
    ),
}

NOTES = (
    "The force statistics are accumulated at every time step; the figures plot the "
    "logged samples (every `log_interval`), so a short peak can look lower in a figure "
    "than in the table.",
    "A gripper's force drops to zero the step after it detaches (it is no longer tied to "
    "its anchor), so the max force of a detaching gripper is the force of the step that "
    "broke its grip. With the paper presets' anchor rule (the grippers grasp their planned "
    "footholds) a gripper that arrives off its foothold is pulled onto it by a jump of "
    "force at touch-down, which can exceed the holding force at once.",
    "The paper gives no link masses, inertias or joint dynamics: the model is calibrated "
    "within Table 1 and physical bounds, with servo-like joints (viscous damping and rotor "
    "armature; with the paper's ideal joints no model within the bounds brings the six "
    "numbers within 25 %); `robot_description/README.md` (section Calibration) gives the "
    "search (`scripts/calibrate.py --frontier`), its bounds and what it reaches.",
)


def paper_peak(keys) -> tuple[float, float] | None:
    """``(time [s], force [N])`` of the paper's peak for a force figure of the runs
    ``keys`` (Comparison II: 7.54 N at 1.5 s, T = 1 s), None for the others."""
    from gripwalk.studies.paper_numbers import PAPER_PEAK_FORCE, PAPER_PEAK_RUN, PAPER_PEAK_TIME

    if PAPER_PEAK_RUN not in keys:
        return None
    return PAPER_PEAK_TIME, PAPER_PEAK_FORCE


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", "-o", default="out", help="output folder (default: out)")
    parser.add_argument("--seed", type=int, default=None, help="terrain seed (default: 0)")
    parser.add_argument(
        "--dt", type=float, default=None, help="time step [s] (default: the scenario's)"
    )
    parser.add_argument("--urdf", default=None, help="a URDF file (default: the paper's robot)")
    add_ground_contact_flag(parser, ", to see what the ground contact changes")
    parser.add_argument(
        "--workers", type=int, default=None, help="processes (default: one per CPU, up to 4)"
    )
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="show a progress bar (default: on)",
    )


def run(args: argparse.Namespace) -> int:
    from gripwalk.analysis.outputs import check_folder
    from gripwalk.engine.simulation import make_terrain
    from gripwalk.errors import ConfigurationError
    from gripwalk.model.robot import load_robot
    from gripwalk.studies.comparison_report import (
        format_table,
        report_markdown,
        write_summary_csv,
    )
    from gripwalk.studies.comparisons import run_comparisons
    from gripwalk.studies.paper_numbers import paper_runs
    from gripwalk.viz import figures

    changes = {
        name: getattr(args, name)
        for name in ("seed", "dt", "urdf", "ground_contact")
        if getattr(args, name) is not None
    }
    runs = paper_runs(**changes)
    if args.workers is not None and args.workers < 1:
        raise ConfigurationError(f"--workers must be an integer >= 1, got {args.workers}")
    out = check_folder(args.out, "--out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigurationError(f"--out {out}: cannot create the folder ({exc})") from None

    results = run_comparisons(runs, workers=args.workers, progress=args.progress)
    by_key = {r.key: r for r in runs}

    written: dict[str, str] = {}
    holding = runs[0].scenario.holding_force
    for name, (keys, labels, gripper, title) in FORCE_FIGURES.items():
        fig = figures.force_history_figure(
            [results[k] for k in keys],
            labels,
            gripper,
            title=title,
            holding_force=holding if keys[0].startswith("comparison_2") else None,
            path=out / name,
            paper_peak=paper_peak(keys),
        )
        figures.plt.close(fig)
        written[title] = name
    robot = load_robot(runs[0].scenario.urdf)
    for key, result in results.items():
        run_ = by_key[key]
        name = f"snapshots_{key}.png"
        fig = figures.snapshot_figure(
            result,
            robot,
            make_terrain(run_.scenario),
            title=f"Comparison {run_.study}, {run_.label}: motion snapshots "
            f"(paper Fig. {'9' if run_.study == 'I' else '11'})",
            path=out / name,
        )
        figures.plt.close(fig)
        written[f"snapshots, {key}"] = name

    write_summary_csv(results, out / "summary.csv", runs)
    report = report_markdown(results, runs, figures=written, notes=NOTES)
    (out / "report.md").write_text(report, encoding="utf-8")
    print(format_table(results, runs))
    print(
        f"\nwritten to {out}: {', '.join(sorted([*written.values(), 'summary.csv', 'report.md']))}"
    )
    sys.stdout.flush()
    return 0
