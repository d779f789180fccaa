"""``--backend`` and ``--kernels`` of the controller benchmarks.

``--backend drake|mujoco`` sets the controller's internal-model backend
(``controller.model.backend``, :class:`WholeBodyModelConfig`'s field
``backend``); ``--kernels numba|numpy`` the iLQG kernels of its solves
(``controller.mpc_solver.box_qp.kernels`` and the start-up solve's). A
version of the package without the field runs the only thing it has, the
Drake model and the numpy kernels: asking it for another is an error of one
line, asking for that one changes nothing, so the benchmarks also time older
checkouts (``benchmarks/back_to_back.sh``). :func:`recorded` gives what ran,
for the JSON.
"""

from __future__ import annotations

import argparse
import dataclasses

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.control.ilqg_controller import IlqgControllerConfig

BACKENDS = ("drake", "mujoco")
KERNELS = ("numba", "numpy")
#: What a package without the fields runs.
ONLY_BACKEND, ONLY_KERNELS = "drake", "numpy"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--backend`` and ``--kernels`` to ``parser``."""
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="drake",
        help="the controller's internal model (controller.model.backend; default drake)",
    )
    parser.add_argument(
        "--kernels",
        choices=KERNELS,
        default=None,
        help="the iLQG backward pass and box QP (controller.mpc_solver.box_qp.kernels); "
        "default: the configuration's",
    )


def _with_kernels(settings, kernels: str):
    return dataclasses.replace(
        settings, box_qp=dataclasses.replace(settings.box_qp, kernels=kernels)
    )


def configured(
    controller: IlqgControllerConfig, backend: str, kernels: str | None
) -> IlqgControllerConfig:
    """``controller`` with the internal model ``backend`` and the iLQG ``kernels``.

    Args:
        controller: The configuration to start from (not changed).
        backend: ``controller.model.backend``.
        kernels: ``box_qp.kernels`` of the periodic and start-up solves; None
            keeps the configuration's.

    Raises:
        SystemExit: with one line, if the package has no such backend or
            kernels, or the result is not a valid configuration.
    """
    model = controller.model
    if hasattr(model, "backend"):
        model = dataclasses.replace(model, backend=backend)
    elif backend != ONLY_BACKEND:
        raise SystemExit(
            f"error: --backend {backend}: this rwalk_drake has no internal-model backends "
            f"(WholeBodyModelConfig has no field 'backend'; it runs {ONLY_BACKEND} only)"
        )
    mpc, startup = controller.mpc_solver, controller.startup_solver
    if kernels is not None:
        if hasattr(mpc.box_qp, "kernels"):
            mpc, startup = _with_kernels(mpc, kernels), _with_kernels(startup, kernels)
        elif kernels != ONLY_KERNELS:
            raise SystemExit(
                f"error: --kernels {kernels}: this rwalk_drake has no compiled kernels "
                f"(BoxQpSettings has no field 'kernels'; it runs {ONLY_KERNELS} only)"
            )
    result = dataclasses.replace(controller, model=model, mpc_solver=mpc, startup_solver=startup)
    try:
        result.validate()
        result.model.validate()
    except ConfigError as error:
        raise SystemExit(f"error: {error}") from None
    return result


def recorded(controller: IlqgControllerConfig) -> dict[str, str]:
    """``backend`` and ``kernels`` (of the periodic solves) that ``controller`` runs."""
    return {
        "backend": getattr(controller.model, "backend", ONLY_BACKEND),
        "kernels": getattr(controller.mpc_solver.box_qp, "kernels", ONLY_KERNELS),
    }
