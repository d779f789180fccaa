"""The humanoid standing under a joint PD: the smallest closed loop of the project.

Drake's implicit actuator PD (``set_controller_gains`` plus the plant's
``desired_state`` input) holds the nominal standing pose. It checks the model,
the contact and the replay end to end, and is the baseline that the iLQG
controller must beat.
"""

import dataclasses
import pathlib

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from rwalk_drake.common.checks import non_negative, positive
from rwalk_drake.robot.humanoid import PlantConfig, add_humanoid_plant
from rwalk_drake.sim.replay import ReplayRecorder


@dataclasses.dataclass
class StandingConfig:
    """A standing simulation under Drake's actuator PD.

    Args:
        duration: Simulated time, s (> 0).
        kp: Proportional gain of every joint, N m/rad (> 0).
        kd: Derivative gain of every joint, N m s/rad (>= 0).
        log_period: Period of the state log, s.
        plant: The simulated plant.
    """

    duration: float = 2.0
    kp: float = 400.0
    kd: float = 20.0
    log_period: float = 0.01
    plant: PlantConfig = dataclasses.field(default_factory=PlantConfig)

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        positive("duration", self.duration, "s")
        positive("kp", self.kp, "N m/rad")
        non_negative("kd", self.kd, "N m s/rad")
        positive("log_period", self.log_period, "s")
        self.plant.validate()


@dataclasses.dataclass
class StandingResult:
    """Logged outcome of :func:`simulate_standing`.

    Attributes:
        time: Sample times, s (n,).
        pelvis_height: Pelvis origin height, m (n,).
        positions: Generalized positions (n, 28).
        html: The replay written, if one was asked for.
    """

    time: np.ndarray
    pelvis_height: np.ndarray
    positions: np.ndarray
    html: pathlib.Path | None


def simulate_standing(
    config: StandingConfig | None = None,
    html: str | pathlib.Path | None = None,
    meshcat: Meshcat | None = None,
) -> StandingResult:
    """Simulate the humanoid holding its standing pose under a joint PD.

    Args:
        config: Simulation settings; :class:`StandingConfig` defaults if None.
        html: If given, write a Meshcat replay of the run to this file.
        meshcat: If given, draw the simulation live in this Meshcat while it
            runs, then publish the recording to it for replay.
    """
    config = config or StandingConfig()
    config.validate()
    builder = DiagramBuilder()
    parts = add_humanoid_plant(
        builder, config.plant, pd_gains=(config.kp, config.kd), _checked=True
    )
    plant, humanoid = parts.plant, parts.humanoid
    q0 = humanoid.standing_positions()
    desired = np.concatenate([humanoid.actuated_positions(q0), np.zeros(plant.num_actuators())])
    source = builder.AddSystem(ConstantVectorSource(desired))
    builder.Connect(
        source.get_output_port(), plant.get_desired_state_input_port(humanoid.model_instance)
    )
    logger = builder.AddSystem(VectorLogSink(plant.num_multibody_states(), config.log_period))
    builder.Connect(plant.get_state_output_port(), logger.get_input_port())
    recorder = None
    if html is not None or meshcat is not None:
        recorder = ReplayRecorder(builder, parts.scene_graph, meshcat, live=meshcat is not None)
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q0)
    if recorder is not None:
        recorder.start()
    simulator.AdvanceTo(config.duration)

    log = logger.FindLog(context)
    states = log.data().T
    written = None
    if recorder is not None:
        recorder.follow(log.sample_times(), states[:, 4:7])  # The pelvis origin.
        written = recorder.save(html) if html is not None else None
        recorder.publish()
    return StandingResult(
        time=log.sample_times().copy(),
        pelvis_height=states[:, 6].copy(),
        positions=states[:, : plant.num_positions()].copy(),
        html=written,
    )
