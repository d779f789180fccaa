"""The systems that make the simulated robot differ from its model, and where they sit."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from rwalk_drake.robot.model_errors import ModelErrors
from rwalk_drake.sim.actuation_error import ActuationError
from rwalk_drake.sim.diagram import WalkConfig, build_walking_diagram, set_model_error_parameters
from rwalk_drake.sim.joint_friction import JointFriction
from rwalk_drake.sim.seeded_noise import SeededNoise
from rwalk_drake.sim.state_measurement import StateMeasurement

DT = 0.002


def _run_actuation(system: ActuationError, commands: np.ndarray) -> np.ndarray:
    """What the plant would receive at steps 0, 1, ... for these commands (one per step)."""
    context = system.CreateDefaultContext()
    received = []
    for k, u in enumerate(commands):
        context.SetTime(k * DT)
        system.get_actuation_input_port().FixValue(context, u)
        received.append(system.get_actuation_output_port().Eval(context).copy())
        if system.delay_steps:
            update = system.EvalUniquePeriodicDiscreteUpdate(context)
            context.SetDiscreteState(update.get_vector().value())
    return np.array(received)


def test_a_delay_gives_the_plant_the_command_of_d_steps_before():
    commands = np.arange(24.0).reshape(8, 3)
    received = _run_actuation(ActuationError(3, DT, 2, 0.0, seed=0), commands)
    np.testing.assert_array_equal(received[:2], 0.0)
    np.testing.assert_array_equal(received[2:], commands[:-2])
    # No delay and no noise: the command itself, exactly.
    exact = _run_actuation(ActuationError(3, DT, 0, 0.0, 0), commands)
    np.testing.assert_array_equal(exact, commands)


def test_the_delay_line_starts_from_a_given_history():
    system = ActuationError(2, DT, 3, 0.0, seed=0)
    context = system.CreateDefaultContext()
    system.set_history(context, [1.5, -2.0])
    system.get_actuation_input_port().FixValue(context, [9.0, 9.0])
    np.testing.assert_array_equal(system.get_actuation_output_port().Eval(context), [1.5, -2.0])


def test_torque_noise_is_seeded_and_has_its_standard_deviation():
    commands = np.zeros((3000, 21))
    noisy = _run_actuation(ActuationError(21, DT, 0, 1.0, seed=4), commands)
    again = _run_actuation(ActuationError(21, DT, 0, 1.0, seed=4), commands[:50])
    other = _run_actuation(ActuationError(21, DT, 0, 1.0, seed=5), commands[:50])
    np.testing.assert_array_equal(noisy[:50], again)
    assert not np.allclose(noisy[:50], other)
    assert noisy.std() == pytest.approx(1.0, rel=0.03)
    assert abs(noisy.mean()) < 0.03


def test_seeded_noise_is_a_function_of_the_step():
    noise = SeededNoise(2.0, 4, seed=1, stream=9)
    late = noise.sample(2500).copy()
    early = noise.sample(3)
    assert np.array_equal(SeededNoise(2.0, 4, 1, 9).sample(3), early)
    assert np.array_equal(noise.sample(2500), late)
    assert not np.array_equal(SeededNoise(2.0, 4, 1, 10).sample(3), early)


def _floating_state(n: int = 21) -> np.ndarray:
    rng = np.random.default_rng(0)
    quaternion = RotationMatrix(RollPitchYaw(0.1, -0.2, 0.3)).ToQuaternion().wxyz()
    q = np.concatenate([quaternion, [0.1, 0.2, 0.8], rng.uniform(-1, 1, n)])
    v = rng.uniform(-1, 1, n + 6)
    return np.concatenate([q, v])


def test_measurement_without_noise_or_bias_is_the_true_state():
    x = _floating_state()
    system = StateMeasurement(28, 27, DT, 0.0, 0.0, 0.0, np.zeros(24), seed=0)
    np.testing.assert_array_equal(system.measure(x, 5)[4:], x[4:])
    np.testing.assert_allclose(system.measure(x, 5)[:4], x[:4], atol=1e-15)


def test_measurement_bias_shifts_the_angles_and_not_the_position_or_velocities():
    x = _floating_state()
    bias = np.linspace(-0.005, 0.005, 24)
    y = StateMeasurement(28, 27, DT, 0.0, 0.0, 0.0, bias, seed=0).measure(x, 0)
    np.testing.assert_allclose(y[7:28], x[7:28] + bias[3:], atol=1e-15)
    np.testing.assert_array_equal(y[4:7], x[4:7])
    np.testing.assert_array_equal(y[28:], x[28:])
    assert np.linalg.norm(y[:4]) == pytest.approx(1.0, abs=1e-14)
    R_true = RotationMatrix(_quaternion(x[:4]))
    R_measured = RotationMatrix(_quaternion(y[:4]))
    # The measured orientation is the true one rotated by the bias's rotation vector (world frame).
    error = (R_measured @ R_true.inverse()).ToAngleAxis()
    np.testing.assert_allclose(error.angle() * error.axis(), bias[:3], atol=1e-12)


def _quaternion(wxyz):
    from pydrake.common.eigen_geometry import Quaternion

    return Quaternion(wxyz / np.linalg.norm(wxyz))


def test_measurement_noise_is_seeded_and_has_its_spread():
    x = _floating_state()
    system = StateMeasurement(28, 27, DT, 0.002, 0.02, 0.05, np.zeros(24), seed=3)
    samples = np.array([system.measure(x, k) - x for k in range(2000)])
    assert samples[:, 7:28].std() == pytest.approx(0.002, rel=0.05)
    assert samples[:, 34:].std() == pytest.approx(0.02, rel=0.05)
    assert samples[:, 31:34].std() == pytest.approx(0.05, rel=0.1)
    np.testing.assert_array_equal(samples[:, 4:7], 0.0)
    same = StateMeasurement(28, 27, DT, 0.002, 0.02, 0.05, np.zeros(24), seed=3)
    np.testing.assert_array_equal(same.measure(x, 17), system.measure(x, 17))


def test_measurement_refuses_a_state_without_a_floating_base():
    with pytest.raises(Exception, match="floating base"):
        StateMeasurement(21, 21, DT, 0.0, 0.0, 0.0, np.zeros(24), seed=0)


ERRORS = ModelErrors(
    payload_mass=3.0,
    mass_scale_range=[0.05, 0.05],
    joint_damping=0.5,
    coulomb_friction=0.5,
    actuation_delay=0.004,
    torque_noise=1.0,
    angle_noise=0.002,
    velocity_noise=0.02,
    angle_bias_range=[0.005, 0.005],
)


@pytest.fixture(scope="module")
def disturbed():
    return build_walking_diagram(WalkConfig(duration=1.0, seed=2, model_errors=ERRORS))


def _connections(diagram):
    return {
        (src.get_name(), src.get_output_port(out).get_name(), dst.get_name(),
         dst.get_input_port(inp).get_name())
        for (dst, inp), (src, out) in diagram.connection_map().items()
    }  # fmt: skip


def test_the_errors_sit_between_the_plant_and_its_readers(disturbed):
    connections = _connections(disturbed.diagram)
    for connection in (
        ("plant", "state", "state_measurement", "state"),
        ("state_measurement", "estimated_state", "ilqg_controller", "state"),
        ("state_measurement", "estimated_state", "com_kinematics", "state"),
        ("ilqg_controller", "actuation", "actuation_error", "actuation"),
        ("actuation_error", "actuation", "plant", "actuation"),
        ("plant", "state", "joint_friction", "state"),
        ("joint_friction", "generalized_force", "plant", "applied_generalized_force"),
        ("plant", "state", "state_log", "data"),
    ):
        assert connection in connections, sorted(connections)
    assert disturbed.actuation_error.delay_steps == 2


def test_no_error_adds_no_system():
    walking = build_walking_diagram(WalkConfig(duration=1.0))
    names = {system.get_name() for system in walking.diagram.GetSystems()}
    assert not names & {"state_measurement", "actuation_error", "joint_friction"}
    assert walking.actuation_error is None and walking.state_measurement is None
    assert ("plant", "state", "ilqg_controller", "state") in _connections(walking.diagram)


def test_the_plant_changes_and_the_controllers_model_does_not(disturbed):
    root = disturbed.diagram.CreateDefaultContext()
    set_model_error_parameters(disturbed, root)
    plant = disturbed.plant
    simulated = plant.GetMyContextFromRoot(root)
    nominal = disturbed.humanoid.total_mass
    assert plant.CalcTotalMass(simulated) == pytest.approx(nominal * 1.05 + 3.0, rel=1e-12)
    model = disturbed.controller.model
    assert model.plant.CalcTotalMass(model.plant.CreateDefaultContext()) == pytest.approx(
        nominal, rel=1e-12
    )
    torso = disturbed.humanoid.torso
    model_torso = model.plant.GetBodyByName("torso")
    assert torso.get_mass(simulated) == pytest.approx(torso.default_mass() * 1.05 + 3.0)
    assert model_torso.default_mass() == torso.default_mass()
    # The CoM the pattern generator replans from uses the model's masses on the measured state.
    com = disturbed.com_kinematics.get_com_state_output_port().Eval(
        disturbed.com_kinematics.GetMyContextFromRoot(root)
    )
    context = plant.CreateDefaultContext()
    x = disturbed.state_measurement.get_estimated_state_output_port().Eval(
        disturbed.state_measurement.GetMyContextFromRoot(root)
    )
    plant.SetPositionsAndVelocities(context, x)
    np.testing.assert_allclose(com[:3], plant.CalcCenterOfMassPositionInWorld(context), atol=1e-12)


def test_joint_friction_opposes_the_joint_velocities_only(disturbed):
    plant = disturbed.plant
    friction = JointFriction(plant, [6, 7, 8], torque=0.5, velocity_scale=0.1)
    v = np.zeros(27)
    v[:6] = 1.0
    v[6:9] = [0.1, -1.0, 0.0]
    tau = friction.torque(v)
    np.testing.assert_allclose(tau[6:9], [-0.5 * np.tanh(1.0), 0.5 * np.tanh(10.0), 0.0])
    np.testing.assert_array_equal(tau[:6], 0.0)
    np.testing.assert_array_equal(tau[9:], 0.0)
