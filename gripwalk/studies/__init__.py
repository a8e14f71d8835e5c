"""Studies built on many simulations: comparisons, sweeps, Monte Carlo, the fastest safe gait."""
