"""Times the generic iLQG solver and prints one JSON object.

Two figures: a torque-limited pendulum swing-up solved from rest (wall time,
iterations, seconds per stage), and the backward pass alone at the size of
the humanoid whole-body controller (tangent state 54, 21 torques, 20 knots),
with and without active torque bounds (median over repeats, ms), and
``plant_step_ms``, one 0.002 s SAP step of the simulated plant measured in the
same run (``benchmarks/plant_step.py``).
"""

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np
from plant_step import plant_step_seconds

from rwalk_drake.ilqg import (
    CostTerms,
    FunctionProblem,
    IlqgSettings,
    TrajectoryDerivatives,
    backward_pass,
    solve,
)


def pendulum(horizon: int, dt: float, u_max: float) -> FunctionProblem:
    """Unit pendulum, angle 0 hanging down, damping 0.1 N m s, target upright."""
    g, damping = 9.81, 0.1

    def step(x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
        omega = x[1] + dt * (u[0] - g * np.sin(x[0]) - damping * x[1])
        return np.array([x[0] + dt * omega, omega])

    def derivatives(x: np.ndarray, u: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        dw_dtheta, dw_domega = -dt * g * np.cos(x[0]), 1.0 - dt * damping
        fx = np.array([[1.0 + dt * dw_dtheta, dt * dw_domega], [dw_dtheta, dw_domega]])
        return fx, np.array([[dt * dt], [dt]])

    def running(x: np.ndarray, u: np.ndarray, k: int) -> CostTerms:
        return CostTerms.gauss_newton(u, np.zeros((1, 2)), np.eye(1), [1e-2])

    def final(x: np.ndarray) -> CostTerms:
        return CostTerms.gauss_newton(x - [np.pi, 0.0], np.eye(2), None, [1000.0, 100.0])

    return FunctionProblem(
        2, 1, horizon, dt, step, running, final, step_derivatives=derivatives,
        u_min=-u_max, u_max=u_max,
    )  # fmt: skip


def humanoid_sized_backward_pass_ms(repeats: int, bound: float) -> float:
    rng = np.random.default_rng(0)
    nx, nu, n = 54, 21, 20
    derivatives = TrajectoryDerivatives(
        fx=np.eye(nx) + 0.01 * rng.normal(size=(n, nx, nx)),
        fu=0.01 * rng.normal(size=(n, nx, nu)),
        lx=rng.normal(size=(n + 1, nx)),
        lxx=np.tile(np.eye(nx), (n + 1, 1, 1)),
        lu=rng.normal(size=(n, nu)),
        luu=np.tile(1e-2 * np.eye(nu), (n, 1, 1)),
        lux=np.zeros((n, nu, nx)),
    )
    us = np.zeros((n, nu))
    times = []
    for _ in range(repeats):
        tic = time.perf_counter()
        backward_pass(derivatives, us, np.full(nu, -bound), np.full(nu, bound), 1e-3)
        times.append(time.perf_counter() - tic)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--horizon", type=int, default=100, help="pendulum knots (>= 1)")
    parser.add_argument("--u-max", type=float, default=3.0, help="torque bound (N m, > 0)")
    parser.add_argument("--repeats", type=int, default=50, help="backward-pass repeats (>= 1)")
    args = parser.parse_args()
    if args.horizon < 1:
        parser.error("--horizon must be >= 1")
    if not args.u_max > 0.0:
        parser.error("--u-max must be positive")
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core

    plant_step_before = plant_step_seconds()
    problem = pendulum(args.horizon, 0.05, args.u_max)
    result = solve(
        problem, np.zeros(2), np.zeros((args.horizon, 1)), IlqgSettings(max_iterations=200)
    )
    d = result.diagnostics
    backward_pass_ms = {
        "unbounded": humanoid_sized_backward_pass_ms(args.repeats, np.inf),
        "bounds_active": humanoid_sized_backward_pass_ms(args.repeats, 5.0),
    }
    print(
        json.dumps(
            {
                "machine": platform.machine(),
                "python": platform.python_version(),
                "pendulum": {
                    "horizon": args.horizon,
                    "u_max_nm": args.u_max,
                    "status": str(result.status),
                    "iterations": result.iterations,
                    "final_angle_rad": float(result.xs[-1, 0]),
                    "cost": result.cost,
                    "wall_s": result.seconds_total,
                    "linearize_s": sum(x.seconds_linearize for x in d),
                    "backward_pass_s": sum(x.seconds_backward_pass for x in d),
                    "forward_pass_s": sum(x.seconds_forward_pass for x in d),
                },
                "backward_pass_nx54_nu21_n20_ms": backward_pass_ms,
                "plant_step_ms": 500.0 * (plant_step_before + plant_step_seconds()),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
