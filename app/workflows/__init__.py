"""Workflows: what runs many simulations (comparisons, the paper's reproduction, the readings, the
benchmarks) on top of simulate, prepare and report; below the command line and the service."""
