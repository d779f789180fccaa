"""Generate ``humanoid.sdf`` and ``humanoid.xml``: the project's 27-DoF humanoid,
written as SDFormat (for Drake) and as MJCF (for MuJoCo) from the same parameters.

The kinematic structure follows the classic MuJoCo humanoid (abdomen z, y, x;
per leg hip x, z, y, knee, ankle y, x; per arm two shoulder joints and an
elbow) with a floating pelvis, but the feet are flat boxes whose soles collide
through four corner spheres, so that a real support polygon exists.

Every inertia is computed here from the geometry (solid boxes, capsules and
spheres of uniform density, combined with the parallel-axis theorem), so the
numbers in the SDFormat file are reproducible. Run from anywhere::

    python models/generate_humanoid.py

Frames: x forward, y left, z up. In the zero configuration the legs are
straight and the pelvis origin is at the model origin. Each link frame sits at
its inboard joint, axis-aligned with the model frame.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib

import numpy as np

# ---------------------------------------------------------------------------
# Dimensions (m) and masses (kg).
PELVIS_BOX = (0.14, 0.24, 0.12)
PELVIS_MASS = 8.0
ABDOMEN_HEIGHT = 0.08  # Pelvis origin to the abdomen joints.
WAIST_RADIUS, WAIST_HALF_LENGTH = 0.06, 0.06  # Lower-waist capsule along y.
WAIST_MASS = 3.0
TORSO_OFFSET = 0.06  # Abdomen y joint to abdomen x joint (torso frame).
TORSO_BOX = (0.16, 0.28, 0.32)
TORSO_MASS = 12.0
HEAD_RADIUS, HEAD_MASS = 0.09, 3.0
HIP_Y, HIP_Z = 0.09, -0.08  # Hip joint centre relative to the pelvis origin.
THIGH_LENGTH, THIGH_RADIUS, THIGH_MASS = 0.34, 0.055, 5.0
SHIN_LENGTH, SHIN_RADIUS, SHIN_MASS = 0.34, 0.045, 3.0
ANKLE_HEIGHT = 0.06  # Ankle joint above the sole.
FOOT_BOX = (0.20, 0.10, 0.04)
FOOT_FORWARD = 0.02  # Sole centre ahead of the ankle joint.
FOOT_MASS = 1.0
CORNER_RADIUS = 0.005  # Contact spheres at the sole corners.
SHOULDER_Y, SHOULDER_Z = 0.19, 0.27  # Shoulder centre in the torso frame.
UPPER_ARM_LENGTH, UPPER_ARM_RADIUS, UPPER_ARM_MASS = 0.26, 0.04, 1.6
LOWER_ARM_LENGTH, LOWER_ARM_RADIUS, LOWER_ARM_MASS = 0.24, 0.035, 1.2
HAND_RADIUS, HAND_MASS = 0.04, 0.3
CONNECTOR_MASS, CONNECTOR_RADIUS = 0.3, 0.04  # Links between coincident joints.
WAIST_YAW_MASS = 0.5

# Reflected rotor inertia (kg m^2, gear ratio 1) and viscous damping (N m s/rad).
ROTOR_INERTIA = {"abdomen": 0.05, "leg": 0.05, "arm": 0.02}
DAMPING = {"abdomen": 0.5, "leg": 0.5, "arm": 0.2}

# MJCF simulation options (models/README.md, "The MJCF and its contact parameters").
MJCF_TIMESTEP = 0.01  # The controller's internal-model step, s.
MJCF_INTEGRATOR = "implicitfast"  # Joint damping implicit, as in Drake's discrete step.
#: Chosen by measurement (models/README.md): a stance sole neither sinks nor
#: rises in one step against the simulated plant's SAP, and MuJoCo's predictions
#: stay close to Drake's SAP internal model.
MJCF_CONTACT = {
    "solref": (0.02, 1.5),  # Time constant (s, MuJoCo's minimum 2 dt) and damping ratio.
    # A constant impedance of 0.98 (MuJoCo's default 0.9 to 0.95 over 1 mm is softer
    # than the plant: its stance soles sank 0.17 mm per step against it).
    "solimp": (0.98, 0.98, 0.001, 0.5, 2.0),
    "cone": "elliptic",  # Drake SAP's friction cone is elliptic (Lorentz) too.
    "impratio": 10.0,
    "friction": (1.0, 0.005, 0.0001),  # Sliding as the ground's; torsion, rolling unused.
    "noslip_iterations": 0,
}


@dataclasses.dataclass(frozen=True)
class JointSpec:
    """One revolute joint: name, axis, limits (rad), effort limit (N m)."""

    name: str
    parent: str
    child: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    group: str


@dataclasses.dataclass
class Inertial:
    """Mass (kg), centre of mass (m, link frame), rotational inertia about it."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def box_inertia(mass: float, size: tuple[float, float, float]) -> np.ndarray:
    """Solid box about its centre."""
    a, b, c = size
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def sphere_inertia(mass: float, radius: float) -> np.ndarray:
    """Solid sphere about its centre."""
    return 0.4 * mass * radius**2 * np.eye(3)


def capsule_inertia(mass: float, radius: float, length: float, axis: int) -> np.ndarray:
    """Solid capsule (cylinder of ``length`` plus two hemispheres) about its centre.

    The mass is split between the cylinder and the hemispheres by volume.
    """
    v_cyl = np.pi * radius**2 * length
    v_sph = 4.0 / 3.0 * np.pi * radius**3
    m_cyl = mass * v_cyl / (v_cyl + v_sph)
    m_sph = mass - m_cyl
    axial = 0.5 * m_cyl * radius**2 + 0.4 * m_sph * radius**2
    # Hemisphere pair about a transverse axis through the capsule centre.
    d = length / 2.0 + 3.0 * radius / 8.0
    hemi = m_sph * (0.4 * radius**2 - (3.0 * radius / 8.0) ** 2 + d**2)
    transverse = m_cyl * (3.0 * radius**2 + length**2) / 12.0 + hemi
    diag = [transverse] * 3
    diag[axis] = axial
    return np.diag(diag)


def combine(parts: list[Inertial]) -> Inertial:
    """Composite inertial of rigidly attached parts (parallel-axis theorem)."""
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * p.com for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        r = p.com - com
        inertia += p.inertia + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return Inertial(mass, com, inertia)


def fmt(values) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def capsule_length(total: float, radius: float) -> float:
    """Cylinder length of a capsule whose overall extent is ``total``."""
    return total - 2.0 * radius


@dataclasses.dataclass(frozen=True)
class Shape:
    """A primitive shape: ``kind`` "box" (full sizes, m), "sphere" (radius, m) or
    "capsule" (radius and cylinder length, m; axis z of its frame)."""

    kind: str
    params: tuple[float, ...]

    def sdf(self) -> str:
        """The SDFormat ``<geometry>`` content."""
        if self.kind == "box":
            return f"<box><size>{fmt(self.params)}</size></box>"
        if self.kind == "sphere":
            return f"<sphere><radius>{self.params[0]:.6g}</radius></sphere>"
        radius, length = self.params
        return f"<capsule><radius>{radius:.6g}</radius><length>{length:.6g}</length></capsule>"

    def mjcf(self) -> str:
        """The MJCF ``type`` and ``size`` attributes (half sizes, half length)."""
        if self.kind == "box":
            return f'type="box" size="{fmt(0.5 * np.asarray(self.params))}"'
        if self.kind == "sphere":
            return f'type="sphere" size="{self.params[0]:.6g}"'
        radius, length = self.params
        return f'type="capsule" size="{radius:.6g} {0.5 * length:.6g}"'


@dataclasses.dataclass(frozen=True)
class Geom:
    """A visual (``rgba`` set) or collision (``rgba`` None) geometry of a link.

    ``pose`` is (x, y, z, roll, pitch, yaw) in the link frame (m, rad).
    """

    name: str
    pose: tuple[float, ...]
    shape: Shape
    rgba: str | None = None

    def sdf(self) -> str:
        """The SDFormat ``<visual>`` or ``<collision>`` element."""
        if self.rgba is not None:
            return (
                f'      <visual name="{self.name}">\n        <pose>{fmt(self.pose)}</pose>\n'
                f"        <geometry>{self.shape.sdf()}</geometry>\n"
                f"        <material><diffuse>{self.rgba}</diffuse></material>\n      </visual>\n"
            )
        return (
            f'      <collision name="{self.name}">\n        <pose>{fmt(self.pose)}</pose>\n'
            f"        <geometry>{self.shape.sdf()}</geometry>\n      </collision>\n"
        )


@dataclasses.dataclass(frozen=True)
class Link:
    """One rigid body: its frame's origin in the model frame (axis-aligned), its
    inertial, its visual and collision geometries."""

    name: str
    origin: tuple[float, float, float]
    inertial: Inertial
    visuals: tuple[Geom, ...]
    collisions: tuple[Geom, ...]


class ModelBuilder:
    """Accumulates links, joints and frames; writes them as SDFormat or MJCF."""

    def __init__(self) -> None:
        self.links: list[Link] = []
        self.joints: list[JointSpec] = []
        #: Frames (name, link, position in the link frame), axis-aligned with the link.
        self.frames: list[tuple[str, str, np.ndarray]] = []

    def link(
        self,
        name: str,
        origin: tuple[float, float, float],
        inertial: Inertial,
        visuals: list[Geom],
        collisions: list[Geom] = (),
    ) -> None:
        self.links.append(Link(name, tuple(origin), inertial, tuple(visuals), tuple(collisions)))

    def joint(self, spec: JointSpec) -> None:
        self.joints.append(spec)

    def frame(self, name: str, link: str, position: np.ndarray) -> None:
        self.frames.append((name, link, np.asarray(position, dtype=float)))

    # -- SDFormat -------------------------------------------------------------
    def sdf(self) -> str:
        """The model as SDFormat (Drake's extensions for the rotor inertia)."""
        links = "".join(_sdf_link(link) for link in self.links)
        joints = "".join(_sdf_joint(spec) for spec in self.joints)
        frames = "".join(
            f'    <frame name="{name}" attached_to="{link}">\n'
            f'      <pose relative_to="{link}">{fmt(p)} 0 0 0</pose>\n    </frame>\n'
            for name, link, p in self.frames
        )
        return (
            '<?xml version="1.0"?>\n'
            "<!-- Generated by models/generate_humanoid.py; edit that script, not this file. -->\n"
            '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'
            '  <model name="humanoid">\n'
            f"{links}{joints}{frames}"
            "  </model>\n"
            "</sdf>\n"
        )

    # -- MJCF -----------------------------------------------------------------
    def mjcf(self) -> str:
        """The same model as MJCF: nested bodies, a free pelvis, a ground plane.

        Only the sole spheres collide (with the ground, not with each other);
        every other geometry is for show. Motors of gear 1 whose control range
        is the effort limit; rotor inertia as ``armature``.
        """
        by_name = {link.name: link for link in self.links}
        parent_joint = {spec.child: spec for spec in self.joints}
        children: dict[str, list[str]] = {link.name: [] for link in self.links}
        for spec in self.joints:
            children[spec.parent].append(spec.child)
        frames: dict[str, list[tuple[str, np.ndarray]]] = {}
        for name, link, p in self.frames:
            frames.setdefault(link, []).append((name, p))
        sole_geoms = {geom.name for link in self.links for geom in link.collisions}
        sole_geoms = {name for name in sole_geoms if "_sole_" in name}

        def body(name: str, parent_origin: np.ndarray, depth: int) -> str:
            link = by_name[name]
            pad = "  " * depth
            origin = np.asarray(link.origin, dtype=float)
            out = [f'{pad}<body name="{name}" pos="{fmt(origin - parent_origin)}">\n']
            if name in parent_joint:
                spec = parent_joint[name]
                out.append(
                    f'{pad}  <joint name="{spec.name}" type="hinge" axis="{fmt(spec.axis)}" '
                    f'range="{spec.lower:.6g} {spec.upper:.6g}" '
                    f'damping="{DAMPING[spec.group]:.6g}" '
                    f'armature="{ROTOR_INERTIA[spec.group]:.6g}"/>\n'
                )
            else:
                out.append(f'{pad}  <freejoint name="{name}_free"/>\n')
            i = link.inertial.inertia
            out.append(
                f'{pad}  <inertial pos="{fmt(link.inertial.com)}" '
                f'mass="{link.inertial.mass:.6g}" fullinertia="'
                f"{i[0, 0]:.6g} {i[1, 1]:.6g} {i[2, 2]:.6g} "
                f'{i[0, 1]:.6g} {i[0, 2]:.6g} {i[1, 2]:.6g}"/>\n'
            )
            for geom in link.visuals:
                out.append(
                    f'{pad}  <geom name="{geom.name}" class="visual" {geom.shape.mjcf()} '
                    f'pos="{fmt(geom.pose[:3])}" euler="{fmt(geom.pose[3:])}" '
                    f'rgba="{geom.rgba}"/>\n'
                )
            for geom in link.collisions:
                kind = "sole" if geom.name in sole_geoms else "bumper"
                out.append(
                    f'{pad}  <geom name="{geom.name}" class="{kind}" {geom.shape.mjcf()} '
                    f'pos="{fmt(geom.pose[:3])}"/>\n'
                )
            for frame, p in frames.get(name, []):
                out.append(f'{pad}  <site name="{frame}" pos="{fmt(p)}"/>\n')
            for child in children[name]:
                out.append(body(child, origin, depth + 1))
            out.append(f"{pad}</body>\n")
            return "".join(out)

        roots = [link.name for link in self.links if link.name not in parent_joint]
        bodies = "".join(body(root, np.zeros(3), 2) for root in roots)
        motors = "".join(
            f'    <motor name="{spec.name}" joint="{spec.name}" gear="1" '
            f'ctrlrange="{-spec.effort:.6g} {spec.effort:.6g}"/>\n'
            for spec in self.joints
        )
        c = MJCF_CONTACT
        return (
            '<?xml version="1.0"?>\n'
            "<!-- Generated by models/generate_humanoid.py; edit that script, not this file.\n"
            "     The same robot as humanoid.sdf, for MuJoCo (models/README.md). -->\n"
            '<mujoco model="humanoid">\n'
            '  <compiler angle="radian" autolimits="true"/>\n'
            f'  <option timestep="{MJCF_TIMESTEP:.6g}" gravity="0 0 -9.81" '
            f'integrator="{MJCF_INTEGRATOR}" cone="{c["cone"]}" '
            f'impratio="{c["impratio"]:.6g}" noslip_iterations="{c["noslip_iterations"]}"/>\n'
            "  <default>\n"
            f'    <geom contype="0" conaffinity="0" condim="3" friction="{fmt(c["friction"])}" '
            f'solref="{fmt(c["solref"])}" solimp="{fmt(c["solimp"])}"/>\n'
            '    <default class="visual"><geom group="1"/></default>\n'
            '    <default class="bumper"><geom group="3"/></default>\n'
            '    <default class="sole"><geom group="3" contype="1"/></default>\n'
            "  </default>\n"
            "  <worldbody>\n"
            '    <geom name="ground" type="plane" size="0 0 1" conaffinity="1" '
            'rgba="0.8 0.8 0.8 1"/>\n'
            f"{bodies}"
            "  </worldbody>\n"
            "  <actuator>\n"
            f"{motors}"
            "  </actuator>\n"
            "</mujoco>\n"
        )


def _sdf_link(link: Link) -> str:
    i = link.inertial.inertia
    visuals = "".join(g.sdf() for g in link.visuals)
    collisions = "".join(g.sdf() for g in link.collisions)
    return f"""    <link name="{link.name}">
      <pose>{fmt(link.origin)} 0 0 0</pose>
      <inertial>
        <pose>{fmt(link.inertial.com)} 0 0 0</pose>
        <mass>{link.inertial.mass:.6g}</mass>
        <inertia>
          <ixx>{i[0, 0]:.6g}</ixx><ixy>{i[0, 1]:.6g}</ixy><ixz>{i[0, 2]:.6g}</ixz>
          <iyy>{i[1, 1]:.6g}</iyy><iyz>{i[1, 2]:.6g}</iyz><izz>{i[2, 2]:.6g}</izz>
        </inertia>
      </inertial>
{visuals}{collisions}    </link>
"""


def _sdf_joint(spec: JointSpec) -> str:
    return f"""    <joint name="{spec.name}" type="revolute">
      <parent>{spec.parent}</parent>
      <child>{spec.child}</child>
      <axis>
        <xyz>{fmt(spec.axis)}</xyz>
        <limit>
          <lower>{spec.lower:.6g}</lower>
          <upper>{spec.upper:.6g}</upper>
          <effort>{spec.effort:.6g}</effort>
        </limit>
        <dynamics><damping>{DAMPING[spec.group]:.6g}</damping></dynamics>
      </axis>
      <drake:rotor_inertia>{ROTOR_INERTIA[spec.group]:.6g}</drake:rotor_inertia>
      <drake:gear_ratio>1.0</drake:gear_ratio>
    </joint>
"""


def visual(name: str, pose, shape: Shape, rgba: str) -> Geom:
    return Geom(name, tuple(float(v) for v in pose), shape, rgba)


def collision(name: str, pose, shape: Shape) -> Geom:
    return Geom(name, tuple(float(v) for v in pose), shape)


def box(size) -> Shape:
    return Shape("box", tuple(float(v) for v in size))


def sphere(radius: float) -> Shape:
    return Shape("sphere", (float(radius),))


def capsule(radius: float, length: float) -> Shape:
    return Shape("capsule", (float(radius), float(length)))


BODY = "0.75 0.75 0.8 1"
LIMB = "0.55 0.6 0.7 1"
FOOT = "0.25 0.25 0.3 1"
JOINT = "0.35 0.35 0.4 1"
ROT_X = (np.pi / 2, 0.0, 0.0)  # Capsule axis z -> y.


def build() -> ModelBuilder:
    w = ModelBuilder()
    zero3 = np.zeros(3)

    # Pelvis: the floating base.
    w.link(
        "pelvis",
        (0, 0, 0),
        Inertial(PELVIS_MASS, zero3, box_inertia(PELVIS_MASS, PELVIS_BOX)),
        [visual("pelvis_visual", (0, 0, 0, 0, 0, 0), box(PELVIS_BOX), BODY)],
        [collision("pelvis_collision", (0, 0, 0, 0, 0, 0), sphere(0.08))],
    )

    # Abdomen: z (yaw) -> y (pitch) -> x (roll).
    z_abd = ABDOMEN_HEIGHT
    w.link(
        "abdomen_yaw_link",
        (0, 0, z_abd),
        Inertial(WAIST_YAW_MASS, zero3, sphere_inertia(WAIST_YAW_MASS, CONNECTOR_RADIUS)),
        [visual("abdomen_yaw_visual", (0, 0, 0, 0, 0, 0), sphere(CONNECTOR_RADIUS), JOINT)],
    )
    waist_len = 2 * WAIST_HALF_LENGTH
    waist_com = np.array([0.0, 0.0, 0.03])
    w.link(
        "lower_waist",
        (0, 0, z_abd),
        Inertial(
            WAIST_MASS,
            waist_com,
            capsule_inertia(WAIST_MASS, WAIST_RADIUS, waist_len, axis=1),
        ),
        [
            visual(
                "lower_waist_visual", (*waist_com, *ROT_X), capsule(WAIST_RADIUS, waist_len), BODY
            )
        ],
    )
    z_torso = z_abd + TORSO_OFFSET
    torso_box_com = np.array([0.0, 0.0, TORSO_BOX[2] / 2])
    head_com = np.array([0.0, 0.0, TORSO_BOX[2] + 0.03 + HEAD_RADIUS])
    torso = combine(
        [
            Inertial(TORSO_MASS, torso_box_com, box_inertia(TORSO_MASS, TORSO_BOX)),
            Inertial(HEAD_MASS, head_com, sphere_inertia(HEAD_MASS, HEAD_RADIUS)),
        ]
    )
    w.link(
        "torso",
        (0, 0, z_torso),
        torso,
        [
            visual("torso_visual", (*torso_box_com, 0, 0, 0), box(TORSO_BOX), BODY),
            visual("head_visual", (*head_com, 0, 0, 0), sphere(HEAD_RADIUS), BODY),
        ],
        [
            collision("torso_collision", (*torso_box_com, 0, 0, 0), sphere(0.14)),
            collision("head_collision", (*head_com, 0, 0, 0), sphere(HEAD_RADIUS)),
        ],
    )
    w.joint(
        JointSpec("abdomen_z", "pelvis", "abdomen_yaw_link", (0, 0, 1), -0.6, 0.6, 60, "abdomen")
    )
    w.joint(
        JointSpec(
            "abdomen_y", "abdomen_yaw_link", "lower_waist", (0, 1, 0), -0.5, 1.0, 100, "abdomen"
        )
    )
    w.joint(JointSpec("abdomen_x", "lower_waist", "torso", (1, 0, 0), -0.5, 0.5, 100, "abdomen"))

    for side, sign in (("left", 1.0), ("right", -1.0)):
        hip = np.array([0.0, sign * HIP_Y, HIP_Z])
        knee = hip + [0, 0, -THIGH_LENGTH]
        ankle = knee + [0, 0, -SHIN_LENGTH]
        connector = Inertial(
            CONNECTOR_MASS, zero3, sphere_inertia(CONNECTOR_MASS, CONNECTOR_RADIUS)
        )
        w.link(
            f"{side}_hip_roll_link",
            tuple(hip),
            connector,
            [visual(f"{side}_hip_visual", (0, 0, 0, 0, 0, 0), sphere(CONNECTOR_RADIUS), JOINT)],
        )
        w.link(f"{side}_hip_yaw_link", tuple(hip), connector, [])
        thigh_com = np.array([0.0, 0.0, -THIGH_LENGTH / 2])
        thigh_cyl = capsule_length(THIGH_LENGTH, THIGH_RADIUS)
        w.link(
            f"{side}_thigh",
            tuple(hip),
            Inertial(
                THIGH_MASS, thigh_com, capsule_inertia(THIGH_MASS, THIGH_RADIUS, thigh_cyl, 2)
            ),
            [
                visual(
                    f"{side}_thigh_visual",
                    (*thigh_com, 0, 0, 0),
                    capsule(THIGH_RADIUS, thigh_cyl),
                    LIMB,
                )
            ],
        )
        shin_com = np.array([0.0, 0.0, -SHIN_LENGTH / 2])
        shin_cyl = capsule_length(SHIN_LENGTH, SHIN_RADIUS)
        w.link(
            f"{side}_shin",
            tuple(knee),
            Inertial(SHIN_MASS, shin_com, capsule_inertia(SHIN_MASS, SHIN_RADIUS, shin_cyl, 2)),
            [
                visual(
                    f"{side}_shin_visual",
                    (*shin_com, 0, 0, 0),
                    capsule(SHIN_RADIUS, shin_cyl),
                    LIMB,
                )
            ],
            [collision(f"{side}_knee_collision", (0, 0, 0, 0, 0, 0), sphere(SHIN_RADIUS + 0.01))],
        )
        ankle_link = Inertial(0.2, zero3, sphere_inertia(0.2, 0.03))
        w.link(
            f"{side}_ankle_link",
            tuple(ankle),
            ankle_link,
            [visual(f"{side}_ankle_visual", (0, 0, 0, 0, 0, 0), sphere(0.03), JOINT)],
        )
        foot_com = np.array([FOOT_FORWARD, 0.0, -ANKLE_HEIGHT + FOOT_BOX[2] / 2])
        sole = np.array([FOOT_FORWARD, 0.0, -ANKLE_HEIGHT])
        corners = []
        for ix, dx in (("front", 1), ("back", -1)):
            for iy, dy in (("left", 1), ("right", -1)):
                p = sole + [dx * FOOT_BOX[0] / 2, dy * FOOT_BOX[1] / 2, CORNER_RADIUS]
                corners.append(
                    collision(f"{side}_sole_{ix}_{iy}", (*p, 0, 0, 0), sphere(CORNER_RADIUS))
                )
        w.link(
            f"{side}_foot",
            tuple(ankle),
            Inertial(FOOT_MASS, foot_com, box_inertia(FOOT_MASS, FOOT_BOX)),
            [visual(f"{side}_foot_visual", (*foot_com, 0, 0, 0), box(FOOT_BOX), FOOT)],
            corners,
        )
        w.frame(f"{side}_sole", f"{side}_foot", sole)
        roll_lo, roll_hi = (-0.4, 0.8) if sign > 0 else (-0.8, 0.4)
        w.joint(
            JointSpec(
                f"{side}_hip_x",
                "pelvis",
                f"{side}_hip_roll_link",
                (1, 0, 0),
                roll_lo,
                roll_hi,
                120,
                "leg",
            )
        )
        w.joint(
            JointSpec(
                f"{side}_hip_z",
                f"{side}_hip_roll_link",
                f"{side}_hip_yaw_link",
                (0, 0, 1),
                -0.7,
                0.7,
                60,
                "leg",
            )
        )
        w.joint(
            JointSpec(
                f"{side}_hip_y",
                f"{side}_hip_yaw_link",
                f"{side}_thigh",
                (0, 1, 0),
                -2.0,
                0.6,
                150,
                "leg",
            )
        )
        w.joint(
            JointSpec(
                f"{side}_knee", f"{side}_thigh", f"{side}_shin", (0, 1, 0), 0.0, 2.4, 150, "leg"
            )
        )
        w.joint(
            JointSpec(
                f"{side}_ankle_y",
                f"{side}_shin",
                f"{side}_ankle_link",
                (0, 1, 0),
                -0.8,
                0.8,
                100,
                "leg",
            )
        )
        w.joint(
            JointSpec(
                f"{side}_ankle_x",
                f"{side}_ankle_link",
                f"{side}_foot",
                (1, 0, 0),
                -0.5,
                0.5,
                60,
                "leg",
            )
        )

    for side, sign in (("left", 1.0), ("right", -1.0)):
        shoulder = np.array([0.0, sign * SHOULDER_Y, z_torso + SHOULDER_Z])
        elbow = shoulder + [0, 0, -UPPER_ARM_LENGTH]
        w.link(
            f"{side}_shoulder_link",
            tuple(shoulder),
            Inertial(CONNECTOR_MASS, zero3, sphere_inertia(CONNECTOR_MASS, CONNECTOR_RADIUS)),
            [
                visual(
                    f"{side}_shoulder_visual", (0, 0, 0, 0, 0, 0), sphere(CONNECTOR_RADIUS), JOINT
                )
            ],
        )
        ua_com = np.array([0.0, 0.0, -UPPER_ARM_LENGTH / 2])
        ua_cyl = capsule_length(UPPER_ARM_LENGTH, UPPER_ARM_RADIUS)
        w.link(
            f"{side}_upper_arm",
            tuple(shoulder),
            Inertial(
                UPPER_ARM_MASS, ua_com, capsule_inertia(UPPER_ARM_MASS, UPPER_ARM_RADIUS, ua_cyl, 2)
            ),
            [
                visual(
                    f"{side}_upper_arm_visual",
                    (*ua_com, 0, 0, 0),
                    capsule(UPPER_ARM_RADIUS, ua_cyl),
                    LIMB,
                )
            ],
        )
        la_com = np.array([0.0, 0.0, -LOWER_ARM_LENGTH / 2])
        la_cyl = capsule_length(LOWER_ARM_LENGTH, LOWER_ARM_RADIUS)
        hand_com = np.array([0.0, 0.0, -LOWER_ARM_LENGTH - HAND_RADIUS / 2])
        lower_arm = combine(
            [
                Inertial(
                    LOWER_ARM_MASS,
                    la_com,
                    capsule_inertia(LOWER_ARM_MASS, LOWER_ARM_RADIUS, la_cyl, 2),
                ),
                Inertial(HAND_MASS, hand_com, sphere_inertia(HAND_MASS, HAND_RADIUS)),
            ]
        )
        w.link(
            f"{side}_lower_arm",
            tuple(elbow),
            lower_arm,
            [
                visual(
                    f"{side}_lower_arm_visual",
                    (*la_com, 0, 0, 0),
                    capsule(LOWER_ARM_RADIUS, la_cyl),
                    LIMB,
                ),
                visual(f"{side}_hand_visual", (*hand_com, 0, 0, 0), sphere(HAND_RADIUS), BODY),
            ],
            [collision(f"{side}_hand_collision", (*hand_com, 0, 0, 0), sphere(HAND_RADIUS))],
        )
        abd_lo, abd_hi = (-0.2, 1.5) if sign > 0 else (-1.5, 0.2)
        w.joint(
            JointSpec(
                f"{side}_shoulder_y",
                "torso",
                f"{side}_shoulder_link",
                (0, 1, 0),
                -1.6,
                1.6,
                40,
                "arm",
            )
        )
        w.joint(
            JointSpec(
                f"{side}_shoulder_x",
                f"{side}_shoulder_link",
                f"{side}_upper_arm",
                (1, 0, 0),
                abd_lo,
                abd_hi,
                40,
                "arm",
            )
        )
        w.joint(
            JointSpec(
                f"{side}_elbow",
                f"{side}_upper_arm",
                f"{side}_lower_arm",
                (0, 1, 0),
                -2.4,
                0.0,
                30,
                "arm",
            )
        )
    return w


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=pathlib.Path(__file__).with_name("humanoid.sdf"),
        help="output SDFormat file (default: humanoid.sdf beside this script)",
    )
    parser.add_argument(
        "--mjcf",
        type=pathlib.Path,
        default=pathlib.Path(__file__).with_name("humanoid.xml"),
        help="output MJCF file (default: humanoid.xml beside this script)",
    )
    args = parser.parse_args()
    model = build()
    args.out.write_text(model.sdf())
    args.mjcf.write_text(model.mjcf())
    print(f"wrote {args.out} and {args.mjcf}")


if __name__ == "__main__":
    main()
