"""The whole walking system as one Drake Diagram.

::

    PushDisturbance --applied_spatial_force--> MultibodyPlant (+SceneGraph)
    ComKinematics <--state-- plant --state--> IlqgController --actuation--> plant
    ComKinematics --com_state--> PatternGenerator --walking_plan--> IlqgController
                                                  --walking_plan--> PlanSampler (log)

With model errors (``WalkConfig.model_errors``), a ``StateMeasurement``
between the plant's state and its two readers adds noise and a bias, an
``ActuationError`` between the controller and the plant delays the torques and
adds noise, and a ``JointFriction`` feeds the plant's
``applied_generalized_force``; the inertial and damping errors are the plant
Context's parameters (:func:`set_model_error_parameters`). Each is present
only if its error is not zero.

:func:`build_walking_diagram` assembles it from a :class:`WalkConfig`, with
loggers for the state, the plan and the torques, and optionally a Meshcat
visualizer; the controller's solver statistics are logged at the control
period, so every solve is seen. The pattern generator and the controller assume the nominal
friction coefficient (``WalkConfig.nominal_friction``) whatever the plant's is.
"""

# No `from __future__ import annotations` here: Drake's yaml_load_typed needs
# the dataclass field types as real types.

import dataclasses

from pydrake.geometry import Meshcat
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from rwalk_drake.common.checks import integer_at_least, positive
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.control.ilqg_controller import IlqgController, IlqgControllerConfig
from rwalk_drake.control.internal_model import WholeBodyModel
from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.planning.pattern_generator import PatternGenerator
from rwalk_drake.robot.humanoid import Humanoid, HumanoidPlant, PlantConfig, add_humanoid_plant
from rwalk_drake.robot.model_errors import (
    ModelErrors,
    actuated_joints,
    apply_model_errors,
    delay_steps,
)
from rwalk_drake.sim.actuation_error import ActuationError
from rwalk_drake.sim.com_kinematics import ComKinematics
from rwalk_drake.sim.joint_friction import JointFriction
from rwalk_drake.sim.objective import FallConfig, ObjectiveConfig
from rwalk_drake.sim.plan_sampler import PLAN_SAMPLE_FIELDS, PlanSampler
from rwalk_drake.sim.push_disturbance import Push, PushDisturbance
from rwalk_drake.sim.replay import ReplayRecorder
from rwalk_drake.sim.state_measurement import StateMeasurement

#: Step length (m, forward and back) the walking planner may use; the pattern
#: generator's own default (0.25 m) leaves this robot no margin at 0.3 m/s.
WALKING_STEP_REACH = 0.35


def _default_pattern_generator() -> PatternGeneratorConfig:
    """The planner of the walking rollouts (measured on this robot, docs/walking.md).

    0.6 s per step instead of the pattern generator's 0.8 s, and a step length up
    to 0.35 m: with 0.8 s steps the plan's own lateral sway alone gives a CoM
    velocity RMSE of 0.125 m/s, and with beta = gamma = 0 the 0.25 m reach at
    0.3 m/s leaves no room to catch a tracking error (the walk fell after two
    steps). A 0.3 s standing phase comes before the first step.
    """
    r = WALKING_STEP_REACH
    return PatternGeneratorConfig(
        step_period=0.6,
        initial_double_support_duration=0.3,
        reach_polygon=[
            [-r, 0.15], [r, 0.15], [r, 0.22], [0.6 * r, 0.30], [-0.6 * r, 0.30], [-r, 0.22]
        ],
    )  # fmt: skip


@dataclasses.dataclass
class WalkConfig:
    """One walking rollout.

    Args:
        seed: Seed of everything random in the rollout (randomised scenarios).
        duration: Simulated time, s (> 0).
        nominal_friction: Ground friction coefficient that the pattern generator
            and the controller assume, dimensionless (> 0). Overwrites their own
            settings when the diagram is built.
        plant: The simulated plant (its ``friction`` is the real one).
        pattern_generator: The LIPM QP and the gait (its CoM height and foot
            separation are overwritten from the robot model).
        controller: The whole-body iLQG controller.
        pushes: External pushes on the robot.
        log_period: Period of the state, plan and torque logs, s.
        fall: What counts as a fall (the rollout then stops).
        objective: The objective J.
        scenario: Name of the disturbance scenario this rollout belongs to
            (a label; the disturbances themselves are ``pushes``,
            ``plant.friction`` and ``model_errors``).
        model_errors: How the simulated robot differs from the model of the
            pattern generator and the controller (none by default; then the
            diagram holds none of the systems that realise them). Like
            ``pushes``, set from the scenario by ``make_walk_config``.
    """

    scenario: str = "none"
    seed: int = 0
    duration: float = 10.0
    nominal_friction: float = 1.0
    plant: PlantConfig = dataclasses.field(default_factory=PlantConfig)
    pattern_generator: PatternGeneratorConfig = dataclasses.field(
        default_factory=_default_pattern_generator
    )
    controller: IlqgControllerConfig = dataclasses.field(default_factory=IlqgControllerConfig)
    pushes: list[Push] = dataclasses.field(default_factory=list)
    log_period: float = 0.01
    fall: FallConfig = dataclasses.field(default_factory=FallConfig)
    objective: ObjectiveConfig = dataclasses.field(default_factory=ObjectiveConfig)
    model_errors: ModelErrors = dataclasses.field(default_factory=ModelErrors)

    def validate(self) -> None:
        """Raise :class:`ConfigError` (or PlannerError) if a field is out of range."""
        integer_at_least("seed", self.seed, 0)
        positive("duration", self.duration, "s")
        positive("nominal_friction", self.nominal_friction)
        positive("log_period", self.log_period, "s")
        self.plant.validate()
        self.pattern_generator.validate()
        self.controller.validate()
        for push in self.pushes:
            push.validate()
        self.fall.validate()
        self.objective.validate()
        self.model_errors.validate(self.plant.time_step)


@dataclasses.dataclass
class WalkingDiagram:
    """The built diagram and handles to its parts."""

    diagram: Diagram
    config: WalkConfig
    plant: object
    humanoid: Humanoid
    pattern_generator: PatternGenerator
    controller: IlqgController
    com_kinematics: ComKinematics
    push: PushDisturbance | None
    state_log: VectorLogSink
    plan_log: VectorLogSink
    torque_log: VectorLogSink
    recorder: ReplayRecorder | None
    solver_log: VectorLogSink | None = None
    actuation_error: ActuationError | None = None
    state_measurement: StateMeasurement | None = None
    joint_friction: JointFriction | None = None


def resolved_pattern_generator_config(
    config: WalkConfig, humanoid: Humanoid
) -> PatternGeneratorConfig:
    """The pattern generator's configuration with the robot's numbers filled in."""
    return dataclasses.replace(
        config.pattern_generator,
        com_height=humanoid.standing_com_height,
        foot_separation=humanoid.foot_separation,
        friction_coefficient=config.nominal_friction,
    )


def build_walking_diagram(
    config: WalkConfig,
    *,
    meshcat: Meshcat | None = None,
    record: bool = False,
    controller_model: WholeBodyModel | None = None,
    _checked: bool = False,
) -> WalkingDiagram:
    """Assemble the walking Diagram.

    Args:
        config: The rollout's configuration (validated here, once: the
            systems it is built from are given it as checked; the pattern
            generator's configuration with the robot's numbers filled in is
            validated where it is made).
        meshcat: Draw into this Meshcat (a new one if ``record`` and None).
        record: Add a MeshcatVisualizer that records for an HTML replay.
        controller_model: Reuse this internal model for the controller (it is
            expensive to build); it must match ``config.controller.model``.
        _checked: Internal: the caller has validated ``config`` already.

    Raises:
        ConfigError: A configuration value is out of range.
        PlannerError: The desired velocity is out of the footsteps' reach.
    """
    if not _checked:
        config.validate()
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, config.plant, _checked=True)
    plant, humanoid = parts.plant, parts.humanoid
    controller = builder.AddNamedSystem("ilqg_controller", _controller(config, controller_model))
    pattern_generator = builder.AddNamedSystem(
        "pattern_generator", _pattern_generator(config, parts)
    )
    com_kinematics = builder.AddNamedSystem("com_kinematics", ComKinematics(plant))
    sampler = builder.AddNamedSystem("plan_sampler", PlanSampler())

    errors = _add_model_errors(builder, config, parts, controller)
    builder.Connect(errors["measured_state"], com_kinematics.get_state_input_port())
    builder.Connect(
        com_kinematics.get_com_state_output_port(), pattern_generator.get_com_state_input_port()
    )
    builder.Connect(
        pattern_generator.get_walking_plan_output_port(),
        controller.get_walking_plan_input_port(),
    )
    builder.Connect(
        pattern_generator.get_walking_plan_output_port(), sampler.get_walking_plan_input_port()
    )
    builder.Connect(errors.pop("measured_state"), controller.get_state_input_port())

    push = _add_push(builder, config, parts)
    logs = _add_logs(builder, config, plant, sampler, controller)

    recorder = None
    if record or meshcat is not None:
        recorder = ReplayRecorder(builder, parts.scene_graph, meshcat, live=meshcat is not None)
    diagram = builder.Build()
    diagram.set_name("walking")
    return WalkingDiagram(
        diagram=diagram,
        config=config,
        plant=plant,
        humanoid=humanoid,
        pattern_generator=pattern_generator,
        controller=controller,
        com_kinematics=com_kinematics,
        push=push,
        recorder=recorder,
        **logs,
        **errors,
    )


def _add_push(
    builder: DiagramBuilder, config: WalkConfig, parts: HumanoidPlant
) -> PushDisturbance | None:
    """The pushes of ``config`` on the plant, if it has any."""
    if not config.pushes:
        return None
    plant = parts.plant
    push = builder.AddNamedSystem(
        "push_disturbance",
        PushDisturbance(plant, config.pushes, parts.humanoid.model_instance, _checked=True),
    )
    builder.Connect(
        push.get_applied_spatial_force_output_port(), plant.get_applied_spatial_force_input_port()
    )
    return push


def set_model_error_parameters(walking: WalkingDiagram, root: Context) -> None:
    """Give the simulated plant in ``root`` its inertial and damping errors.

    The plant's default parameters stay the model's (the controller builds
    its own plant; the CoM kinematics, the standing pose and the pattern
    generator use default contexts). Does nothing without such errors.

    Args:
        walking: The built diagram.
        root: The diagram's context in the simulation, before it starts.
    """
    errors = walking.config.model_errors
    if errors.changes_parameters():
        context = walking.plant.GetMyMutableContextFromRoot(root)
        apply_model_errors(
            walking.plant, context, walking.humanoid.model_instance, errors, walking.config.seed
        )


def _add_model_errors(
    builder: DiagramBuilder, config: WalkConfig, parts: HumanoidPlant, controller: IlqgController
) -> dict:
    """The systems between the plant and the controller that realise ``config.model_errors``.

    Connects the controller's torques to the plant (through an
    :class:`ActuationError` if they are late or noisy) and, with Coulomb
    friction, a :class:`JointFriction` to the plant's generalized force. A
    system is added only if its error is not zero.

    Returns:
        ``measured_state``: the port the controller and the CoM kinematics read
        (the plant's state, or a :class:`StateMeasurement`'s), and the added
        systems by their :class:`WalkingDiagram` field.
    """
    errors, plant, humanoid = config.model_errors, parts.plant, parts.humanoid
    dt = config.plant.time_step
    added: dict = {"measured_state": plant.get_state_output_port()}
    if errors.measures():
        n = len(humanoid.actuated_joints)
        measurement = builder.AddNamedSystem(
            "state_measurement",
            StateMeasurement(
                plant.num_positions(),
                plant.num_velocities(),
                dt,
                errors.angle_noise,
                errors.velocity_noise,
                errors.linear_velocity_noise,
                errors.angle_bias(config.seed, n + 3),
                config.seed,
            ),
        )
        builder.Connect(plant.get_state_output_port(), measurement.get_state_input_port())
        added["measured_state"] = measurement.get_estimated_state_output_port()
        added["state_measurement"] = measurement
    actuation = controller.get_actuation_output_port()
    if errors.acts():
        error = builder.AddNamedSystem(
            "actuation_error",
            ActuationError(
                plant.num_actuators(),
                dt,
                delay_steps("model_errors.actuation_delay", errors.actuation_delay, dt),
                errors.torque_noise,
                config.seed,
            ),
        )
        builder.Connect(actuation, error.get_actuation_input_port())
        actuation = error.get_actuation_output_port()
        added["actuation_error"] = error
    builder.Connect(actuation, plant.get_actuation_input_port())
    if errors.coulomb_friction > 0.0:
        joints = actuated_joints(plant, humanoid.model_instance)
        friction = builder.AddNamedSystem(
            "joint_friction",
            JointFriction(
                plant,
                [j.velocity_start() for j in joints],
                errors.coulomb_friction,
                errors.coulomb_velocity,
            ),
        )
        builder.Connect(plant.get_state_output_port(), friction.get_state_input_port())
        builder.Connect(
            friction.get_generalized_force_output_port(),
            plant.get_applied_generalized_force_input_port(),
        )
        added["joint_friction"] = friction
    return added


def _controller(config: WalkConfig, controller_model: WholeBodyModel | None) -> IlqgController:
    """The controller of a validated ``config``, assuming its nominal friction."""
    controller_config = dataclasses.replace(
        config.controller,
        model=dataclasses.replace(config.controller.model, friction=config.nominal_friction),
    )
    if controller_model is not None and controller_model.config != controller_config.model:
        raise ConfigError(
            f"controller_model was built for {controller_model.config}, but this rollout's "
            f"controller needs {controller_config.model}"
        )
    return IlqgController(controller_config, model=controller_model, _checked=True)


def _pattern_generator(config: WalkConfig, parts: HumanoidPlant) -> PatternGenerator:
    """The pattern generator, from the standing robot's CoM and feet."""
    plant, humanoid = parts.plant, parts.humanoid
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, humanoid.standing_positions())
    feet = {s: humanoid.sole_pose(context, s).translation()[:2] for s in ("left", "right")}
    # A new configuration (the robot's numbers filled in): validated here.
    return PatternGenerator(
        resolved_pattern_generator_config(config, humanoid),
        initial_com_xy=humanoid.standing_com_xy,
        initial_left_foot_xy=feet["left"],
        initial_right_foot_xy=feet["right"],
    )


def _add_logs(
    builder: DiagramBuilder,
    config: WalkConfig,
    plant,
    sampler: PlanSampler,
    controller: IlqgController,
) -> dict[str, VectorLogSink]:
    """The state, plan and torque logs at the log period, the solver's at the control period."""
    state_log = builder.AddNamedSystem(
        "state_log", VectorLogSink(plant.num_multibody_states(), config.log_period)
    )
    builder.Connect(plant.get_state_output_port(), state_log.get_input_port())
    plan_log = builder.AddNamedSystem(
        "plan_log", VectorLogSink(len(PLAN_SAMPLE_FIELDS), config.log_period)
    )
    builder.Connect(sampler.get_plan_sample_output_port(), plan_log.get_input_port())
    torque_log = builder.AddNamedSystem(
        "torque_log", VectorLogSink(plant.num_actuators(), config.log_period)
    )
    builder.Connect(controller.get_actuation_output_port(), torque_log.get_input_port())
    statistics_port = controller.get_solver_statistics_output_port()
    # At the control period (not the log period): a solve's statistics hold
    # for one period, from its update to the next, so each is logged once.
    solver_log = builder.AddNamedSystem(
        "solver_log", VectorLogSink(statistics_port.size(), controller.control_period)
    )
    builder.Connect(statistics_port, solver_log.get_input_port())
    return {
        "state_log": state_log,
        "plan_log": plan_log,
        "torque_log": torque_log,
        "solver_log": solver_log,
    }
