"""benchmarks/controller_options.py: --backend and --kernels on this package and on others."""

import dataclasses

import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.control.ilqg_controller import IlqgControllerConfig
from rwalk_drake.ilqg import IlqgSettings
from tests.benchmarks.scripts import load_script

options = load_script("controller_options")


def test_the_kernels_are_set_for_both_solves_and_recorded():
    config = IlqgControllerConfig()
    numpy = options.configured(config, "drake", "numpy")
    assert numpy.mpc_solver.box_qp.kernels == "numpy"
    assert numpy.startup_solver.box_qp.kernels == "numpy"
    assert config.mpc_solver.box_qp.kernels == "numba"  # the input is not changed
    assert options.recorded(numpy) == {"backend": "drake", "kernels": "numpy"}
    default = options.configured(config, "drake", None)
    assert options.recorded(default)["kernels"] == config.mpc_solver.box_qp.kernels


@dataclasses.dataclass
class ModelWithBackends:
    """A model configuration of a package that has the backend field."""

    backend: str = "drake"

    def validate(self) -> None:
        if self.backend not in ("drake", "mujoco"):
            raise ConfigError(
                f"controller.model.backend must be drake or mujoco; got {self.backend}"
            )


@dataclasses.dataclass
class ModelWithout:
    """A model configuration of a package before the backend field."""

    friction: float = 1.0

    def validate(self) -> None:
        pass


@dataclasses.dataclass
class Box:
    """A box-QP configuration of a package before the kernels field."""

    max_iterations: int = 100


@dataclasses.dataclass
class Controller:
    """A controller configuration with the fields the options touch."""

    model: object
    mpc_solver: object = dataclasses.field(default_factory=IlqgSettings)
    startup_solver: object = dataclasses.field(default_factory=IlqgSettings)

    def validate(self) -> None:
        self.model.validate()


def test_the_backend_is_set_where_the_field_exists():
    config = options.configured(Controller(ModelWithBackends()), "mujoco", None)
    assert config.model.backend == "mujoco"
    assert options.recorded(config)["backend"] == "mujoco"


def test_a_package_without_backends_runs_drake_and_refuses_another_in_one_line():
    config = options.configured(Controller(ModelWithout()), "drake", None)
    assert options.recorded(config)["backend"] == "drake"
    with pytest.raises(SystemExit) as error:
        options.configured(Controller(ModelWithout()), "mujoco", None)
    message = str(error.value)
    assert message.startswith("error: --backend mujoco") and "\n" not in message
    assert "no field 'backend'" in message


def test_a_package_without_kernels_runs_numpy_and_refuses_numba():
    old = Controller(
        ModelWithout(),
        mpc_solver=IlqgSettings(box_qp=Box()),
        startup_solver=IlqgSettings(box_qp=Box()),
    )
    assert options.recorded(options.configured(old, "drake", "numpy"))["kernels"] == "numpy"
    with pytest.raises(SystemExit, match=r"^error: --kernels numba: .*no field 'kernels'"):
        options.configured(old, "drake", "numba")


def test_an_invalid_result_is_one_line_from_the_packages_own_check():
    class OnlyDrake(ModelWithBackends):
        def validate(self) -> None:
            if self.backend != "drake":
                raise ConfigError("controller.model.backend must be one of ['drake']")

    with pytest.raises(SystemExit, match=r"^error: controller\.model\.backend must be one of"):
        options.configured(Controller(OnlyDrake()), "mujoco", None)
