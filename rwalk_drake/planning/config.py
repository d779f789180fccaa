"""Configuration of the pattern generator (the LIPM walking QP and its gait).

Load from YAML with ``pydrake.common.yaml.yaml_load_typed(schema=
PatternGeneratorConfig, data=...)`` and call :meth:`PatternGeneratorConfig.validate`
afterwards (the loader sets fields after construction, so nothing is checked
on loading).
"""

import dataclasses as dc

import numpy as np

from rwalk_drake.common.checks import (
    finite,
    finite_vector,
    in_range,
    integer_at_least,
    one_of,
    positive,
)
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.robot.humanoid import SIDES, SOLE_SIZE

FRICTION_CONES = ("pyramid", "octagon")


def _default_reach_polygon() -> list[list[float]]:
    # Vertices (x, y) in m, counter-clockwise, of the area where a LEFT footstep
    # may land, in the frame of the previous (right) footstep. A right
    # footstep uses the mirror image (y -> -y). Scaled from jrl-walkgen's HRP-2
    # polygon to a 1.4 m robot: step length up to +-0.25 m, lateral 0.15-0.30 m (a 5 cm gap
    # between 0.10 m wide soles).
    return [
        [-0.25, 0.15],
        [0.25, 0.15],
        [0.25, 0.22],
        [0.15, 0.30],
        [-0.15, 0.30],
        [-0.25, 0.22],
    ]


@dc.dataclass
class OsqpConfig:
    """Settings handed to Drake's OsqpSolver.

    Args:
        eps_abs: absolute tolerance (in the scaled variables, see
            docs/pattern_generator.md), > 0.
        eps_rel: relative tolerance, > 0.
        max_iter: iteration limit, >= 1; beyond it the solve counts as failed.
        polishing: run OSQP's solution polishing (an active-set refinement).
        verbose: print OSQP's log.
    """

    eps_abs: float = 1.0e-4
    eps_rel: float = 1.0e-4
    max_iter: int = 20000
    polishing: bool = False
    verbose: bool = False

    def validate(self) -> None:
        """Raises ConfigError naming the first field out of range."""
        for name in ("eps_abs", "eps_rel"):
            in_range(f"osqp.{name}", getattr(self, name), 0.0, 1.0, low_open=True, high_open=True)
        integer_at_least("osqp.max_iter", self.max_iter, 1)


@dc.dataclass
class PatternGeneratorConfig:
    """The LIPM walking QP (Herdt 2010 / Khadiv 2017) and its gait.

    Cost per sample i = 1..N (SI units, no hidden normalisation)::

        alpha*||Xdot_i - Xdot_ref||^2 + beta*||Z_i - Z_ref_i||^2 + gamma*||mu_i||^2
        + jerk_weight*||jerk_i||^2   (+ footstep_weight*||f_k - f_{k-1} - d_k||^2)

    and per decision footstep k that enters the horizon (the paper's future
    work: footsteps away from the edges of the reachable area)::

        delta*||f_k - f_{k-1} - R_k c_k||^2

    with ``c_k`` the centroid of ``reach_polygon`` (mirrored y -> -y for a
    right step) and ``R_k`` the predecessor's yaw: the squared distance (m^2) of
    the footstep from the centre of the area it may land in.

    Args:
        alpha: weight of the CoM velocity tracking ((m/s)^-2), in [0, 1e6].
        beta: weight of the ZMP distance to the support foot centre (m^-2), in
            [0, 1e6]; the tuning searches [0, 1000].
        gamma: weight of the required coefficient of friction (dimensionless^-2),
            in [0, 1e6]; the tuning searches [0, 1000].
        delta: weight of each decision footstep's squared distance from the
            centroid of its reach polygon (m^-2, one term per footstep, where
            beta has one per sample), in [0, 1000]; None (default) or 0 leaves
            the term out (None keeps the configuration's YAML, and so the
            fingerprints of earlier tuning runs, as they were).
        jerk_weight: regulariser on the CoM jerk ((m/s^3)^-2), > 0, keeps the QP
            strictly convex when beta = gamma = 0.
        footstep_weight: regulariser pulling each free footstep towards its
            nominal place (previous footstep + step length at the desired
            velocity and the nominal separation) (m^-2), > 0; a tie-breaker for
            beta = 0, where the footsteps are otherwise not unique.
        sampling_period: T, the QP's sampling period and the replanning period
            (s), in (0, 1].
        horizon_samples: N, the number of samples in the preview, in [2, 200].
        step_period: duration of one step, touch-down to touch-down (s); a
            multiple of T.
        double_support_duration: after each touch-down both feet stay on the
            ground this long before the other foot lifts off (s); 0 or a
            multiple of T, below step_period.
        initial_double_support_duration: standing phase before the first step,
            during which the ZMP may use the hull of both feet (s); a multiple
            of T, >= 0.
        start_time: simulation time at which the walk (its initial double
            support) starts (s).
        first_swing_side: the foot that lifts first, "left" or "right".
        com_height: constant CoM height above the ground h (m), > 0. The
            diagram builder overwrites it from the robot model.
        gravity: g (m/s^2), > 0.
        foot_length: sole length along the foot's x (m), > 0.
        foot_width: sole width along the foot's y (m), > 0.
        zmp_margin: safety margin subtracted from each side of the sole (m),
            >= 0 and below half the width.
        friction_coefficient: the planner's assumed ground friction coefficient
            (dimensionless), > 0.
        friction_cone: polyhedral inner approximation of the friction cone:
            "pyramid" (|mu_x|, |mu_y| <= mu/sqrt(2)) or "octagon" (the inscribed
            regular octagon).
        reach_polygon: convex polygon, counter-clockwise vertices [x, y] (m), of
            the area where a left footstep may land in the frame of the
            previous (right) one; mirrored (y -> -y) for a right footstep.
        foot_separation: nominal lateral distance between the foot centres (m),
            > 0, inside the reach polygon's lateral range.
        swing_apex_height: height of the swing foot at mid-swing (m), >= 0.
        desired_velocity: [vx (m/s), vy (m/s), yaw rate (rad/s)] in the world
            frame; the yaw rate must be 0 (footstep yaws are fixed in advance).
        osqp: solver settings.
        infeasible_fallback: closed loop only: when the QP is infeasible from
            the measured state, it is solved again from
            ``predicted + w * (measured - predicted)`` for each w in this list
            (in order, each in [0, 1), the previous plan's prediction at w = 0)
            until one converges; only if none does is the replanning a failure.
            An empty list turns the fallback off.
        beta_x, beta_y, gamma_x, gamma_y: the paper's future work: separate
            sagittal (x) and lateral (y) ZMP and RCoF weights; None (default)
            uses beta or gamma for that axis. Same ranges as beta and gamma.
    """

    alpha: float = 1.0
    beta: float = 1.0
    gamma: float = 1.0
    jerk_weight: float = 1.0e-6
    footstep_weight: float = 1.0e-3
    sampling_period: float = 0.1
    horizon_samples: int = 16
    step_period: float = 0.8
    double_support_duration: float = 0.1
    initial_double_support_duration: float = 0.8
    start_time: float = 0.0
    first_swing_side: str = "left"
    com_height: float = 0.78
    gravity: float = 9.81
    foot_length: float = SOLE_SIZE[0]
    foot_width: float = SOLE_SIZE[1]
    zmp_margin: float = 0.01
    friction_coefficient: float = 0.6
    friction_cone: str = "pyramid"
    reach_polygon: list[list[float]] = dc.field(default_factory=_default_reach_polygon)
    foot_separation: float = 0.19
    swing_apex_height: float = 0.05
    desired_velocity: list[float] = dc.field(default_factory=lambda: [0.3, 0.0, 0.0])
    osqp: OsqpConfig = dc.field(default_factory=OsqpConfig)
    infeasible_fallback: list[float] = dc.field(default_factory=lambda: [0.5, 0.0])
    beta_x: float | None = None
    beta_y: float | None = None
    gamma_x: float | None = None
    gamma_y: float | None = None
    delta: float | None = None

    def reach_centre_weight(self) -> float:
        """delta, the weight of the footsteps' distance from the reach centre (m^-2); 0 if None."""
        return 0.0 if self.delta is None else float(self.delta)

    def axis_weights(self, axis: int) -> tuple[float, float]:
        """(beta, gamma) of the sagittal (axis 0, world x) or lateral (1, y) terms."""
        if axis == 0:
            beta, gamma = self.beta_x, self.gamma_x
        else:
            beta, gamma = self.beta_y, self.gamma_y
        return (self.beta if beta is None else beta, self.gamma if gamma is None else gamma)

    def validate(self) -> None:
        """Checks every field; raises ConfigError naming the field and its range.

        Raises:
            ConfigError: a field is out of range.
            PlannerError: the desired velocity needs footsteps outside the
                reach polygon.
        """
        for name in ("alpha", "beta", "gamma"):
            in_range(name, getattr(self, name), 0.0, WEIGHTS.max_weight)
        for name in ("beta_x", "beta_y", "gamma_x", "gamma_y"):
            if getattr(self, name) is not None:
                in_range(name, getattr(self, name), 0.0, WEIGHTS.max_weight)
        if self.delta is not None:
            in_range("delta", self.delta, 0.0, WEIGHTS.bound("delta"))
        positive("jerk_weight", self.jerk_weight)
        positive("footstep_weight", self.footstep_weight)
        T = in_range("sampling_period", self.sampling_period, 0.0, 1.0, low_open=True, unit="s")
        integer_at_least("horizon_samples", self.horizon_samples, 2, 200)
        positive("step_period", self.step_period, "s")
        _multiple_of_T("step_period", self.step_period, T)
        # At least one sample of single support: below step_period - T (up to rounding).
        in_range(
            "double_support_duration",
            self.double_support_duration,
            0.0,
            self.step_period - T + 1e-9 * T,
            unit="s",
        )
        _multiple_of_T("double_support_duration", self.double_support_duration, T)
        in_range(
            "initial_double_support_duration",
            self.initial_double_support_duration,
            0.0,
            1e3,
            unit="s",
        )
        _multiple_of_T("initial_double_support_duration", self.initial_double_support_duration, T)
        finite("start_time", self.start_time, "s")
        one_of("first_swing_side", self.first_swing_side, SIDES)
        positive("com_height", self.com_height, "m")
        positive("gravity", self.gravity, "m/s^2")
        positive("foot_length", self.foot_length, "m")
        positive("foot_width", self.foot_width, "m")
        in_range(
            "zmp_margin",
            self.zmp_margin,
            0.0,
            0.5 * min(self.foot_length, self.foot_width),
            high_open=True,
            unit="m",
        )
        positive("friction_coefficient", self.friction_coefficient)
        one_of("friction_cone", self.friction_cone, FRICTION_CONES)
        positive("foot_separation", self.foot_separation, "m")
        in_range("swing_apex_height", self.swing_apex_height, 0.0, 1.0, unit="m")
        self.osqp.validate()
        for i, w in enumerate(self.infeasible_fallback):
            in_range(f"infeasible_fallback[{i}]", w, 0.0, 1.0, high_open=True)
        normals, offsets = reach_halfspaces(self.reach_polygon)
        finite_vector("desired_velocity", self.desired_velocity, 3, "[m/s, m/s, rad/s]")
        if self.desired_velocity[2] != 0.0:
            raise ConfigError(
                "desired_velocity[2] (yaw rate) must be 0: footstep yaws are fixed in "
                f"advance; got {self.desired_velocity[2]!r}."
            )
        if not _inside(normals, offsets, [0.0, self.foot_separation]):
            raise ConfigError(
                f"foot_separation {self.foot_separation!r} m puts the nominal footstep "
                "outside reach_polygon."
            )
        check_velocity_reachable(self)

    def validated(self) -> "PatternGeneratorConfig":
        """Validates and returns self (for chaining)."""
        self.validate()
        return self


def reach_halfspaces(polygon: list[list[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Half-space form ``n_j . p <= o_j`` of the reach polygon.

    Args:
        polygon: counter-clockwise convex vertices [x, y] (m).

    Returns:
        ``(normals (m, 2), offsets (m,))`` of the outward edge normals.

    Raises:
        ConfigError: fewer than 3 vertices, non-finite values, not convex or
            not counter-clockwise.
    """
    P = np.asarray(polygon, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 3 or not np.all(np.isfinite(P)):
        raise ConfigError(
            "reach_polygon must be a list of at least 3 finite [x, y] vertices (m); "
            f"got {polygon!r}."
        )
    edges = np.roll(P, -1, axis=0) - P
    cross = (
        edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
        - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    )
    if np.any(cross <= 0.0):
        raise ConfigError(
            f"reach_polygon must be convex with its vertices counter-clockwise; got {polygon!r}."
        )
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum("ij,ij->i", normals, P)
    return normals, offsets


def reach_centre(polygon: list[list[float]]) -> np.ndarray:
    """The area centroid (x, y) of the reach polygon (m), in its own frame.

    Args:
        polygon: counter-clockwise convex vertices [x, y] (m), as checked by
            :func:`reach_halfspaces`.

    Returns:
        (2,) the centroid: with the default hexagon (0, 0.219) m, a step in
        place a little wider than the nominal separation.
    """
    P = np.asarray(polygon, dtype=float)
    Q = np.roll(P, -1, axis=0)
    cross = P[:, 0] * Q[:, 1] - Q[:, 0] * P[:, 1]
    area = 0.5 * np.sum(cross)
    return np.sum((P + Q) * cross[:, None], axis=0) / (6.0 * area)


def _inside(normals: np.ndarray, offsets: np.ndarray, p: list[float]) -> bool:
    return bool(np.all(normals @ np.asarray(p) <= offsets + 1e-12))


def check_velocity_reachable(config: PatternGeneratorConfig) -> None:
    """Raises PlannerError if steady walking at the desired velocity is out of reach.

    Steady walking at (vx, vy) puts each footstep (vx*Ts, s + vy*Ts) from the
    previous one for a left step and (vx*Ts, -(s - vy*Ts)) for a right step
    (Ts the step period, s the nominal separation); both must lie in the reach
    polygon.
    """
    from rwalk_drake.common.errors import PlannerError

    normals, offsets = reach_halfspaces(config.reach_polygon)
    vx, vy = config.desired_velocity[0], config.desired_velocity[1]
    Ts, s = config.step_period, config.foot_separation
    left_step = [vx * Ts, s + vy * Ts]
    right_step_mirrored = [vx * Ts, s - vy * Ts]
    for step in (left_step, right_step_mirrored):
        if not _inside(normals, offsets, step):
            xs = np.asarray(config.reach_polygon)[:, 0]
            raise PlannerError(
                f"desired_velocity [{vx:g}, {vy:g}] m/s needs a footstep at "
                f"({step[0]:.3f}, {step[1]:.3f}) m from the previous one, outside "
                f"reach_polygon; with step_period {Ts:g} s and foot_separation {s:g} m "
                f"the forward speed must be within about [{xs.min() / Ts:.3f}, "
                f"{xs.max() / Ts:.3f}] m/s and |vy| small enough that both steps stay "
                "inside the polygon."
            )


def _multiple_of_T(name: str, value: float, T: float) -> None:
    ratio = value / T
    if abs(ratio - round(ratio)) > 1e-6:
        raise ConfigError(f"{name} ({value!r} s) must be a multiple of sampling_period ({T!r} s).")
