"""Helpers shared by the tests: reference solvers, small problems, fake evaluators."""
