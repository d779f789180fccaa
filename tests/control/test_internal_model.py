"""The controller's internal model: tangent Jacobians, manifold maps, the step.

The AutoDiffXd Jacobians of :meth:`WholeBodyModel.step_derivatives` are checked
against central finite differences taken through ``integrate`` (input side) and
``difference`` (output side), i.e. in exactly the tangent coordinates iLQG uses:

    fx[:, j] ~= (difference(x1, f(x (+) h e_j, u)) - difference(x1, f(x (-) h e_j, u))) / 2h

with ``x1 = f(x, u)``. Measured agreement (h = 1e-5): fu to 1e-10, fx to 2e-6 where
|fx| reaches about 30 (the FD error of the stiff SAP contact); the tolerances below
leave a factor of about 10.
"""

from __future__ import annotations

import numpy as np
import pytest

from rwalk_drake.control.internal_model import WholeBodyModel, rotation_exp, rotation_log

FD_STEP = 1e-5
FX_TOLERANCE = 2e-5  # absolute, on entries up to about 30
FU_TOLERANCE = 1e-7  # absolute, on entries up to about 0.3


@pytest.fixture(scope="module")
def model() -> WholeBodyModel:
    return WholeBodyModel()


@pytest.fixture
def standing(model):
    """Standing point (55) and zero torques; the model's contact mode reset after."""
    model.set_contact_mode(True, True)
    x = np.concatenate([model.humanoid.standing_positions(), np.zeros(model.nv)])
    yield x, np.zeros(model.nu)
    model.set_contact_mode(True, True)


def finite_difference_jacobians(model, x, u, h=FD_STEP):
    """Central differences of the step in tangent coordinates: (fx, fu)."""
    x1 = model.step(x, u)
    fx = np.empty((model.nx, model.nx))
    for j in range(model.nx):
        dx = np.zeros(model.nx)
        dx[j] = h
        plus = model.difference(x1, model.step(model.integrate(x, dx), u))
        minus = model.difference(x1, model.step(model.integrate(x, -dx), u))
        fx[:, j] = (plus - minus) / (2 * h)
    fu = np.empty((model.nx, model.nu))
    for j in range(model.nu):
        du = np.zeros(model.nu)
        du[j] = h
        fu[:, j] = (model.difference(x1, model.step(x, u + du)) - model.difference(
            x1, model.step(x, u - du)
        )) / (2 * h)  # fmt: skip
    return fx, fu


def contact_count(model, x, u) -> int:
    """Point contacts the model sees during the step from ``x``."""
    model.step(x, u)
    results = model.plant.get_contact_results_output_port().Eval(model._plant_context)
    return results.num_point_pair_contacts()


def assert_jacobians_match(model, x, u, label):
    x1, fx, fu = model.step_derivatives(x, u)
    assert fx.shape == (54, 54) and fu.shape == (54, 21)
    np.testing.assert_allclose(x1, model.step(x, u), atol=1e-10, err_msg=f"{label}: x_next")
    fx_fd, fu_fd = finite_difference_jacobians(model, x, u)
    for name, analytic, numeric, tol in (
        ("fx", fx, fx_fd, FX_TOLERANCE),
        ("fu", fu, fu_fd, FU_TOLERANCE),
    ):
        error = np.abs(analytic - numeric)
        worst = np.unravel_index(int(error.argmax()), error.shape)
        assert error.max() < tol, (
            f"{label}: {name} (AutoDiff) vs central FD: residual {error.max():.3e} "
            f"at {worst} (AD {analytic[worst]:.6g}, FD {numeric[worst]:.6g}); "
            f"max |{name}| {np.abs(analytic).max():.3g}, tolerance {tol:.1e}"
        )
    return fx, fu


# -- Jacobians ----------------------------------------------------------------


def test_jacobians_match_finite_differences_standing_in_contact(model, standing):
    x, u = standing
    assert contact_count(model, x, u) == 8, "the standing pose should touch on 8 corners"
    assert_jacobians_match(model, x, u, "standing")


def test_jacobians_match_finite_differences_at_a_perturbed_state(model, standing):
    x, _ = standing
    rng = np.random.default_rng(20240611)
    dx = np.concatenate([0.02 * rng.standard_normal(model.nv), 0.2 * rng.standard_normal(model.nv)])
    xp = model.integrate(x, dx)
    up = 2.0 * rng.standard_normal(model.nu)
    assert contact_count(model, xp, up) == 8, "the perturbation should keep both feet down"
    assert_jacobians_match(model, xp, up, "perturbed")


def test_jacobians_match_finite_differences_with_right_contact_disabled(model, standing):
    x, u = standing
    _, fx_both, fu_both = model.step_derivatives(x, u)
    model.set_contact_mode(True, False)
    assert contact_count(model, x, u) == 4, "only the left sole should touch"
    _, fu = assert_jacobians_match(model, x, u, "right foot in swing")
    # The mode changes the AutoDiff model too, not only the double one.
    assert np.abs(fu - fu_both).max() > 1e-3 * np.abs(fu_both).max()
    model.set_contact_mode(True, True)
    assert contact_count(model, x, u) == 8, "re-enabling contact should restore 8 contacts"
    _, fx_again, _ = model.step_derivatives(x, u)
    np.testing.assert_allclose(fx_again, fx_both, atol=1e-12)


# -- difference / integrate -------------------------------------------------


def random_point(model, rng, angle):
    """A point with a pelvis rotated by ``angle`` rad about a random axis."""
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    x = np.concatenate([model.humanoid.standing_positions(), np.zeros(model.nv)])
    dx = np.concatenate([angle * axis, 0.1 * rng.standard_normal(model.nx - 3)])
    return model.integrate(x, dx)


def same_point(model, a, b) -> float:
    """Largest deviation between two points, treating q and -q as one rotation."""
    quaternion = min(np.abs(a[:4] - b[:4]).max(), np.abs(a[:4] + b[:4]).max())
    return max(quaternion, np.abs(a[4:] - b[4:]).max())


@pytest.mark.parametrize("angle", [1e-9, 0.3, 2.0, 3.1])
def test_difference_and_integrate_are_inverse(model, angle):
    rng = np.random.default_rng(int(angle * 1000) + 1)
    x = random_point(model, rng, 0.5)
    dx = np.concatenate([angle * np.array([0.6, 0.0, 0.8]), rng.standard_normal(model.nx - 3)])
    y = model.integrate(x, dx)
    assert abs(np.linalg.norm(y[:4]) - 1.0) < 1e-12
    back = model.difference(x, y)
    residual = np.abs(back - dx).max()
    assert residual < 1e-9, f"difference(x, integrate(x, dx)) - dx: {residual:.3e}"

    z = random_point(model, rng, angle)
    round_trip = model.integrate(x, model.difference(x, z))
    residual = same_point(model, round_trip, z)
    assert residual < 1e-9, f"integrate(x, difference(x, z)) - z: {residual:.3e}"
    assert np.abs(model.difference(z, z)).max() < 1e-12


def test_integrate_rotates_the_pelvis_in_the_world_frame(model):
    rng = np.random.default_rng(3)
    x = random_point(model, rng, 1.0)
    w = np.array([0.0, 0.0, 0.4])
    y = model.integrate(x, np.concatenate([w, np.zeros(model.nx - 3)]))
    model.set_state(x)
    R_x = model.plant.EvalBodyPoseInWorld(model._plant_context, model.humanoid.pelvis).rotation()
    model.set_state(y)
    R_y = model.plant.EvalBodyPoseInWorld(model._plant_context, model.humanoid.pelvis).rotation()
    residual = np.abs(R_y.matrix() - rotation_exp(w) @ R_x.matrix()).max()
    assert residual < 1e-12, f"pelvis rotation not exp(w) R in the world frame: {residual:.3e}"
    np.testing.assert_allclose(rotation_log(rotation_exp(w)), w, atol=1e-12)


# -- step ---------------------------------------------------------------------


def test_step_returns_a_unit_quaternion(model, standing):
    x, u = standing
    rng = np.random.default_rng(11)
    for spin in (0.0, 5.0, 20.0):  # pelvis angular velocity, rad/s
        xs = x.copy()
        xs[model.nq : model.nq + 3] = spin * rng.standard_normal(3)
        x1 = model.step(xs, u)
        assert x1.shape == (55,)
        assert np.all(np.isfinite(x1))
        error = abs(np.linalg.norm(x1[:4]) - 1.0)
        assert error < 1e-12, f"|q| - 1 = {error:.3e} after a step at {spin} rad/s"
        x1_ad, _, _ = model.step_derivatives(xs, u)
        error = abs(np.linalg.norm(x1_ad[:4]) - 1.0)
        assert error < 1e-12, f"step_derivatives: |q| - 1 = {error:.3e} at {spin} rad/s"


def test_step_propagates_nan(model, standing):
    x, u = standing
    x = x.copy()
    x[10] = np.nan
    assert not np.all(np.isfinite(model.step(x, u)))
