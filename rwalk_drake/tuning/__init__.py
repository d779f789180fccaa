"""Bayesian optimisation of the planner weights (config, journal, optimiser, loop, report), its
executors, and the robustness of a weight setting on held-out disturbances."""
