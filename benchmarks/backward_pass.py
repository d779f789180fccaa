"""Times the iLQG backward pass: the numpy reference against the compiled kernels.

One random problem of the whole-body controller's size (54 states, 21
controls, 20 knots by default: the Jacobians near the identity, positive
definite cost Hessians), the same for both implementations. The runs
alternate numpy and numba so that both see the same load. The numba kernels
are compiled (or loaded from the cache) before the timed runs; that first call
is reported apart, as CPU time. Prints one JSON object: median and 95th
percentile of each, in ms, and their ratios (numpy / numba), with the largest
difference between the two results.
"""

import argparse
import json
import platform
import time

import numpy as np

from rwalk_drake.ilqg import BoxQpSettings, TrajectoryDerivatives, backward_pass


def humanoid_sized_problem(
    rng: np.random.Generator, knots: int, nx: int, nu: int
) -> TrajectoryDerivatives:
    """Random derivatives with the structure of a walking problem's."""
    a = rng.normal(size=(knots + 1, nx, nx))
    b = rng.normal(size=(knots, nu, nu))
    return TrajectoryDerivatives(
        fx=np.eye(nx) + 0.05 * rng.normal(size=(knots, nx, nx)),
        fu=0.05 * rng.normal(size=(knots, nx, nu)),
        lx=rng.normal(size=(knots + 1, nx)),
        lxx=a @ a.transpose(0, 2, 1) / nx,
        lu=rng.normal(size=(knots, nu)),
        luu=b @ b.transpose(0, 2, 1) / nu + 0.1 * np.eye(nu),
        lux=0.01 * rng.normal(size=(knots, nu, nx)),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=300, help="timed runs of each (>= 1)")
    parser.add_argument("--knots", type=int, default=20)
    parser.add_argument("--states", type=int, default=54)
    parser.add_argument("--controls", type=int, default=21)
    parser.add_argument(
        "--bound",
        type=float,
        default=100.0,
        help="control bound |u| <= bound; the default leaves every control free, as when "
        "walking, but the box QP still iterates (inf: no bound, no iteration)",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if min(args.runs, args.knots, args.states, args.controls) < 1:
        parser.error("--runs, --knots, --states and --controls must be >= 1")
    if not args.bound > 0.0:
        parser.error("--bound must be > 0")
    rng = np.random.default_rng(args.seed)
    d = humanoid_sized_problem(rng, args.knots, args.states, args.controls)
    us = 0.1 * rng.normal(size=(args.knots, args.controls))
    bounds = (-np.full(args.controls, args.bound), np.full(args.controls, args.bound))
    settings = {kernels: BoxQpSettings(kernels=kernels) for kernels in ("numpy", "numba")}

    def run(kernels: str):
        return backward_pass(d, us, *bounds, 1e-3, "control", settings[kernels], None)

    tic = time.process_time()
    compiled = run("numba")
    first_call_cpu = time.process_time() - tic
    reference = run("numpy")
    difference = max(
        float(np.max(np.abs(getattr(compiled, name) - getattr(reference, name))))
        for name in ("gains", "feedforward", "vx", "vxx")
    )
    times: dict[str, list[float]] = {"numpy": [], "numba": []}
    for _ in range(args.runs):
        for kernels in ("numpy", "numba"):
            tic = time.perf_counter()
            run(kernels)
            times[kernels].append(1e3 * (time.perf_counter() - tic))
    figures: dict[str, object] = {}
    for kernels, values in times.items():
        figures[f"backward_pass_ms_median_{kernels}"] = round(float(np.median(values)), 4)
        figures[f"backward_pass_ms_p95_{kernels}"] = round(float(np.percentile(values, 95)), 4)
    for stat in ("median", "p95"):
        ratio = (
            figures[f"backward_pass_ms_{stat}_numpy"] / figures[f"backward_pass_ms_{stat}_numba"]
        )
        figures[f"ratio_{stat}_numpy_over_numba"] = round(ratio, 3)
    figures |= {
        "runs": args.runs,
        "knots": args.knots,
        "states": args.states,
        "controls": args.controls,
        "bound": None if np.isinf(args.bound) else args.bound,
        "free_controls_fraction": round(float(reference.free.mean()), 4),
        "box_qp_iterations": reference.box_qp_iterations,
        "max_abs_difference": difference,
        "numba_first_call_cpu_s": round(first_call_cpu, 3),
        "machine": platform.machine(),
    }
    print(json.dumps(figures))


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
