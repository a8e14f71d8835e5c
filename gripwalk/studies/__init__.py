"""Studies built on many simulations: comparisons, sweeps, Monte Carlo, the fastest safe gait.

- :func:`sweep`: a grid or a list of scenarios, serially, on local threads or processes, or Dask,
  resumable (:mod:`gripwalk.studies.sweeps`);
- :func:`monte_carlo`, :func:`detachment_statistics`, :func:`plot_monte_carlo`:
  detachment probability and force statistics over terrain seeds
  (:mod:`gripwalk.studies.montecarlo`);
- :func:`fastest_safe_period`: the shortest period whose peak gripper force stays
  below a safe fraction of the holding force (:mod:`gripwalk.studies.safe_speed`);
- :func:`optimize_gait`: the swing's shape whose walk pulls least on its grippers
  (:mod:`gripwalk.studies.gait_optimisation`);
- :mod:`gripwalk.studies.comparisons`: the paper's Comparisons I and II.
"""

from gripwalk.studies.gait_optimisation import GaitOptimum, optimize_gait
from gripwalk.studies.montecarlo import detachment_statistics, monte_carlo, plot_monte_carlo
from gripwalk.studies.safe_speed import SafePeriodResult, fastest_safe_period
from gripwalk.studies.sweep_grid import grid_scenarios, run_id
from gripwalk.studies.sweeps import sweep

__all__ = [
    "GaitOptimum",
    "SafePeriodResult",
    "detachment_statistics",
    "fastest_safe_period",
    "grid_scenarios",
    "monte_carlo",
    "optimize_gait",
    "plot_monte_carlo",
    "run_id",
    "sweep",
]
