"""The humanoid in a discrete MultibodyPlant: loading, ground, standing pose, names.

:func:`add_humanoid_plant` adds the project's 27-DoF humanoid (``models/humanoid.sdf``)
and a flat ground to a :class:`~pydrake.systems.framework.DiagramBuilder` as a discrete
SAP plant. :class:`Humanoid` gives later systems what they need by name: the sole
frames and their corner points, the pelvis and the torso, the actuated joints with
their limits, the nominal standing configuration, the total mass and the standing
centre-of-mass height.
"""

import dataclasses
import importlib.resources
import pathlib
from typing import Literal

import numpy as np
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    ProximityProperties,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    Frame,
    JointActuatorIndex,
    ModelInstanceIndex,
    PdControllerGains,
    RevoluteJoint,
    RigidBody,
)
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.common.checks import non_negative, one_of, positive
from rwalk_drake.common.errors import ModelError

Side = Literal["left", "right"]
SIDES: tuple[Side, Side] = ("left", "right")

#: Sole length (x) and width (y), m: the rectangle spanned by the four contact
#: spheres of each foot in models/humanoid.sdf (tests/test_model.py checks it).
#: Every other module (the planner's support polygon, the plots) reads it here.
SOLE_SIZE: tuple[float, float] = (0.20, 0.10)
#: Corner points of each sole, in its sole frame (m): front-left, front-right,
#: back-left, back-right. The sole frame sits at the centre of the sole's bottom
#: face, x forward, z up (models/README.md).
SOLE_CORNERS = 0.5 * np.array(
    [[SOLE_SIZE[0] * sx, SOLE_SIZE[1] * sy, 0.0] for sx in (1, -1) for sy in (1, -1)]
)

#: Joint angles of the nominal standing pose (rad); joints not named are zero.
STANDING_JOINTS: dict[str, float] = {
    "left_hip_y": -0.25,
    "left_knee": 0.5,
    "left_ankle_y": -0.25,
    "right_hip_y": -0.25,
    "right_knee": 0.5,
    "right_ankle_y": -0.25,
    "left_shoulder_x": 0.15,
    "right_shoulder_x": -0.15,
    "left_elbow": -0.3,
    "right_elbow": -0.3,
}

_CONTACT_APPROXIMATIONS = ("sap", "similar", "lagged")


def default_model_file() -> pathlib.Path:
    """The packaged humanoid SDFormat file (``models/humanoid.sdf``).

    Installed, it is the package data ``rwalk_drake.models``; in a source tree
    that is imported without being installed, the ``models/`` folder beside the
    package.
    """
    try:
        return pathlib.Path(str(importlib.resources.files("rwalk_drake.models") / "humanoid.sdf"))
    except ModuleNotFoundError:
        return pathlib.Path(__file__).resolve().parents[2] / "models" / "humanoid.sdf"


@dataclasses.dataclass
class PlantConfig:
    """How the simulated humanoid plant is built.

    Args:
        time_step: Discrete time step of the plant, s (> 0).
        friction: Coulomb friction coefficient between the soles and the ground
            (static = dynamic), dimensionless, >= 0.
        discrete_contact_approximation: SAP variant: "sap", "similar" or "lagged".
        penetration_allowance: Drake's point-contact penetration allowance, m; it
            sets the default contact stiffness.
        model_file: SDFormat file of the robot; empty means the packaged humanoid.
    """

    time_step: float = 0.002
    friction: float = 1.0
    discrete_contact_approximation: str = "sap"
    penetration_allowance: float = 0.001
    model_file: str = ""

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        positive("plant.time_step", self.time_step, "s")
        non_negative("plant.friction", self.friction)
        one_of(
            "plant.discrete_contact_approximation",
            self.discrete_contact_approximation,
            _CONTACT_APPROXIMATIONS,
        )
        positive("plant.penetration_allowance", self.penetration_allowance, "m")

    def resolved_model_file(self) -> pathlib.Path:
        """The model file to load, checked to exist and be readable."""
        path = pathlib.Path(self.model_file) if self.model_file else default_model_file()
        if not path.is_file():
            raise ModelError(f"robot model file not found: '{path}'")
        try:
            path.read_bytes()
        except OSError as err:
            raise ModelError(f"robot model file '{path}' cannot be read: {err}") from err
        return path


class Humanoid:
    """Named handles into a finalized plant that holds the humanoid.

    Args:
        plant: A finalized MultibodyPlant (double) containing the model.
        model_instance: The humanoid's model instance in ``plant``.
        ground_penetration: Depth (m) by which the standing pose sinks the soles'
            corner spheres into the ground, so that contact is active from the
            first step (about the static penetration of the contact model).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        model_instance: ModelInstanceIndex,
        ground_penetration: float = 0.0,
    ) -> None:
        if not plant.is_finalized():
            raise ModelError("Humanoid needs a finalized MultibodyPlant")
        self.plant = plant
        self.model_instance = model_instance
        self._ground_penetration = float(ground_penetration)
        self.pelvis: RigidBody = self.body("pelvis")
        self.torso: RigidBody = self.body("torso")
        self.sole_frames: dict[Side, Frame] = {s: self.frame(f"{s}_sole") for s in SIDES}
        self.foot_bodies: dict[Side, RigidBody] = {s: self.body(f"{s}_foot") for s in SIDES}

        actuators = [
            plant.get_joint_actuator(JointActuatorIndex(i)) for i in range(plant.num_actuators())
        ]
        self.actuated_joints: list[RevoluteJoint] = [a.joint() for a in actuators]
        self.actuated_joint_names: list[str] = [j.name() for j in self.actuated_joints]
        #: Joint position limits (rad) and torque limits (N m), in actuator order.
        self.position_lower = np.array([j.position_lower_limits()[0] for j in self.actuated_joints])
        self.position_upper = np.array([j.position_upper_limits()[0] for j in self.actuated_joints])
        self.effort_limit = np.array([a.effort_limit() for a in actuators])
        self._actuated_position_indices = np.array(
            [j.position_start() for j in self.actuated_joints]
        )
        #: Selection from the full velocity vector to the actuated joints (nu x nv).
        self.actuation_matrix = plant.MakeActuationMatrix().T

        context = plant.CreateDefaultContext()
        self.total_mass: float = plant.CalcTotalMass(context)
        self._standing_q = self._compute_standing_positions(context)
        plant.SetPositions(context, self._standing_q)
        com = plant.CalcCenterOfMassPositionInWorld(context)
        #: CoM height above the ground in the standing pose, m.
        self.standing_com_height: float = float(com[2])
        #: CoM horizontal position in the standing pose, m.
        self.standing_com_xy = com[:2].copy()
        soles = {s: self.sole_pose(context, s) for s in SIDES}
        #: Lateral distance between the sole centres in the standing pose, m.
        self.foot_separation: float = float(
            soles["left"].translation()[1] - soles["right"].translation()[1]
        )
        #: Pelvis height in the standing pose, m.
        self.standing_pelvis_height: float = float(self._standing_q[6])

    # -- names -------------------------------------------------------------
    def body(self, name: str) -> RigidBody:
        """The rigid body ``name``; :class:`ModelError` listing valid names otherwise."""
        if not self.plant.HasBodyNamed(name, self.model_instance):
            names = sorted(
                self.plant.get_body(i).name()
                for i in self.plant.GetBodyIndices(self.model_instance)
            )
            raise ModelError(f"Body '{name}' not found. Valid names are: {names}")
        return self.plant.GetBodyByName(name, self.model_instance)

    def frame(self, name: str) -> Frame:
        """The frame ``name``; :class:`ModelError` listing valid names otherwise."""
        if not self.plant.HasFrameNamed(name, self.model_instance):
            names = sorted(
                self.plant.get_frame(i).name()
                for i in self.plant.GetFrameIndices(self.model_instance)
                if self.plant.get_frame(i).name()
            )
            raise ModelError(f"Frame '{name}' not found. Valid names are: {names}")
        return self.plant.GetFrameByName(name, self.model_instance)

    def joint(self, name: str) -> RevoluteJoint:
        """The actuated joint ``name``; :class:`ModelError` listing valid names otherwise."""
        for joint in self.actuated_joints:
            if joint.name() == name:
                return joint
        raise ModelError(f"Joint '{name}' not found. Valid names are: {self.actuated_joint_names}")

    def actuated_positions(self, q: np.ndarray) -> np.ndarray:
        """Angles (rad) of the actuated joints in ``q``, in actuator order."""
        return np.asarray(q)[self._actuated_position_indices]

    def actuator_index(self, name: str) -> int:
        """Position of joint ``name`` in the actuation vector."""
        self.joint(name)
        return self.actuated_joint_names.index(name)

    # -- poses -------------------------------------------------------------
    def standing_positions(self) -> np.ndarray:
        """Generalized positions (28) of the nominal standing pose.

        Soles flat on the ground (their bottom at z = -ground_penetration), knees
        slightly bent, the sole centres symmetric about the world x-z plane and
        centred on x = 0.
        """
        return self._standing_q.copy()

    def sole_pose(self, context, side: Side) -> RigidTransform:
        """World pose of the sole frame ``side`` in ``context``."""
        return self.sole_frames[side].CalcPoseInWorld(context)

    def sole_corners_in_world(self, context, side: Side) -> np.ndarray:
        """World positions (4 x 3, m) of the sole's corner points."""
        return self.sole_pose(context, side).multiply(SOLE_CORNERS.T).T

    def _compute_standing_positions(self, context) -> np.ndarray:
        plant = self.plant
        q = plant.GetPositions(context).copy()
        q[:4] = [1.0, 0.0, 0.0, 0.0]
        q[4:7] = 0.0
        plant.SetPositions(context, q)
        for name, angle in STANDING_JOINTS.items():
            self.joint(name).set_angle(context, angle)
        q = plant.GetPositions(context).copy()
        left = self.sole_pose(context, "left").translation()
        right = self.sole_pose(context, "right").translation()
        centre = 0.5 * (left + right)
        q[4:7] -= centre  # Sole centres straddle the origin, soles at z = 0.
        q[6] -= self._ground_penetration
        return q


@dataclasses.dataclass
class HumanoidPlant:
    """What :func:`add_humanoid_plant` added to a builder."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    humanoid: Humanoid


def add_humanoid_plant(
    builder: DiagramBuilder,
    config: PlantConfig | None = None,
    *,
    use_sampled_output_ports: bool = True,
    pd_gains: tuple[float, float] | None = None,
    _checked: bool = False,
) -> HumanoidPlant:
    """Add the humanoid on flat ground to ``builder`` as a discrete SAP plant.

    Args:
        builder: The diagram builder to add the plant and its SceneGraph to.
        config: Plant settings; defaults to :class:`PlantConfig`.
        use_sampled_output_ports: Passed to MultibodyPlantConfig. ``False`` lets
            a caller evaluate one discrete step outside the Simulator
            (``EvalUniquePeriodicDiscreteUpdate``), as the controller's model does.
        pd_gains: If given, (kp in N m/rad, kd in N m s/rad) of Drake's implicit
            actuator PD on every joint; the plant then has a ``desired_state`` input.
        _checked: Internal: the caller has validated ``config`` already.

    Returns:
        The finalized plant, its SceneGraph and the :class:`Humanoid` handles.

    Raises:
        ConfigError: A configuration value is out of range.
        ModelError: The model file is missing, unreadable or not a valid model.
    """
    config = config or PlantConfig()
    if not _checked:
        config.validate()
    model_file = config.resolved_model_file()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=config.time_step,
            contact_model="point",
            discrete_contact_approximation=config.discrete_contact_approximation,
            penetration_allowance=config.penetration_allowance,
            use_sampled_output_ports=use_sampled_output_ports,
        ),
        builder,
    )
    try:
        instances = Parser(plant).AddModels(str(model_file))
    except RuntimeError as err:
        first_line = str(err).strip().splitlines()[0] if str(err).strip() else "parse error"
        raise ModelError(f"cannot load robot model '{model_file}': {first_line}") from err
    if len(instances) != 1:
        raise ModelError(f"'{model_file}' must hold exactly one model, found {len(instances)}")
    instance = instances[0]

    friction = CoulombFriction(config.friction, config.friction)
    ground = ProximityProperties()
    ground.AddProperty("material", "coulomb_friction", friction)
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "ground", ground
    )
    if pd_gains is not None:
        kp, kd = pd_gains
        for i in range(plant.num_actuators()):
            plant.get_joint_actuator(JointActuatorIndex(i)).set_controller_gains(
                PdControllerGains(p=kp, d=kd)
            )
    plant.Finalize()
    _set_robot_friction(plant, scene_graph, instance, friction)
    return HumanoidPlant(
        plant, scene_graph, Humanoid(plant, instance, config.penetration_allowance)
    )


def _set_robot_friction(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    instance: ModelInstanceIndex,
    friction: CoulombFriction,
) -> None:
    """Give every robot collision geometry the ground's friction, and exclude
    robot-robot contact.

    Drake combines two friction coefficients as 2 mu1 mu2 / (mu1 + mu2), so equal
    values make the configured coefficient the effective one.
    """
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    ids = []
    for index in plant.GetBodyIndices(instance):
        for geometry_id in plant.GetCollisionGeometriesForBody(plant.get_body(index)):
            props = ProximityProperties(inspector.GetProximityProperties(geometry_id))
            if props.HasProperty("material", "coulomb_friction"):
                props.UpdateProperty("material", "coulomb_friction", friction)
            else:
                props.AddProperty("material", "coulomb_friction", friction)
            scene_graph.AssignRole(source, geometry_id, props, RoleAssign.kReplace)
            ids.append(geometry_id)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(ids))
    )
