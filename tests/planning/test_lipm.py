"""LIPM discretisation and prediction matrices against step-by-step integration."""

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.planning.lipm import discrete_dynamics, integrate, prediction_matrices, simulate


def test_discrete_dynamics_match_exact_integration():
    T = 0.1
    A, B = discrete_dynamics(T)
    s = np.array([0.1, -0.2, 0.5])
    u = 3.0
    np.testing.assert_allclose(A @ s + B * u, integrate(s, u, T), rtol=0, atol=1e-15)


def test_prediction_matrices_equal_step_by_step_integration():
    T, N, h, g = 0.1, 16, 0.78, 9.81
    pm = prediction_matrices(T, N, h, g)
    rng = np.random.default_rng(0)
    for _ in range(5):
        s0 = rng.normal(size=3)
        U = rng.normal(scale=10.0, size=N)
        states = simulate(s0, U, T)[1:]
        c, v, a = states[:, 0], states[:, 1], states[:, 2]
        for name, P_s, P_u, ref in (
            ("position", pm.P_ps, pm.P_pu, c),
            ("velocity", pm.P_vs, pm.P_vu, v),
            ("acceleration", pm.P_as, pm.P_au, a),
            ("zmp", pm.P_zs, pm.P_zu, c - h / g * a),
            ("rcof", pm.P_ms, pm.P_mu, a / g),
        ):
            err = np.max(np.abs(P_s @ s0 + P_u @ U - ref))
            assert err < 1e-12, f"{name}: max residual {err:.3e}"


def test_prediction_input_matrices_are_lower_triangular():
    pm = prediction_matrices(0.1, 8, 0.8, 9.81)
    for P in (pm.P_pu, pm.P_vu, pm.P_au, pm.P_zu, pm.P_mu):
        assert np.all(np.triu(P, k=1) == 0.0)


def test_integrate_is_exact_between_samples():
    # Two half steps equal one full step with the same held jerk.
    s = np.array([0.0, 0.3, -0.1])
    half = integrate(integrate(s, 2.0, 0.05), 2.0, 0.05)
    np.testing.assert_allclose(half, integrate(s, 2.0, 0.1), atol=1e-15)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(T=0.0, N=16, com_height=0.8, gravity=9.81), "T must be"),
        (dict(T=0.1, N=0, com_height=0.8, gravity=9.81), "N must be"),
        (dict(T=0.1, N=16, com_height=-1.0, gravity=9.81), "com_height must be"),
        (dict(T=float("nan"), N=16, com_height=0.8, gravity=9.81), "T must be"),
    ],
)
def test_bad_arguments_raise_config_error(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        prediction_matrices(**kwargs)
