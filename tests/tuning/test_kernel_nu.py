"""TuningConfig.kernel_nu: the smoothness of the surrogate's Matern kernel."""

from __future__ import annotations

import dataclasses

import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning.journal import run_fingerprint
from rwalk_drake.tuning.tuner import KERNEL_NUS, TuningConfig
from tests.tuning.test_acq_kappa import asked_points, bowl

CONFIG = TuningConfig(acq_func="EI", acq_optimizer="lbfgs", initial_points=4, seed=2)


def test_the_default_is_scikit_optimizes_and_another_value_names_the_choices():
    assert CONFIG.kernel_nu == 2.5 and KERNEL_NUS == (0.5, 1.5, 2.5)
    with pytest.raises(ConfigError, match=r"kernel_nu 2.0 not known. Valid values are: \[0.5"):
        dataclasses.replace(CONFIG, kernel_nu=2.0).validate()


@pytest.mark.parametrize("nu", [0.5, 1.5])
def test_a_rougher_kernel_is_fitted_and_moves_only_the_acquired_points(nu):
    from rwalk_drake.tuning.optimizer import WeightOptimizer

    rough = dataclasses.replace(CONFIG, kernel_nu=nu)
    points, default = asked_points(rough), asked_points(CONFIG)
    # The random draws are the default's: the same initial points.
    assert points[:4] == default[:4]
    assert points[4:] != default[4:]
    assert asked_points(rough) == points  # seeded
    optimizer = WeightOptimizer(rough)
    optimizer.tell(points, [bowl(p) for p in points])
    fitted = optimizer._optimizer.models[-1].kernel_
    (nus,) = {v for k, v in fitted.get_params().items() if k.endswith("__nu")}
    assert nus == nu


def test_only_a_kernel_other_than_the_default_enters_the_fingerprint():
    assert "kernel_nu" not in run_fingerprint(CONFIG, "e:v", "sha")
    rough = run_fingerprint(dataclasses.replace(CONFIG, kernel_nu=1.5), "e:v", "sha")
    assert rough["kernel_nu"] == 1.5
