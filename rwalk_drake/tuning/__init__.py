"""Bayesian optimisation of the planner weights, its executors, and the robustness validation."""
