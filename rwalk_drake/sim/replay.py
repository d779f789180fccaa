"""Meshcat views of a simulation: a live viewer and an offline replay in one HTML file.

Drake's :class:`~pydrake.geometry.Meshcat` serves a live viewer; after
``StartRecording`` / ``PublishRecording`` its ``StaticHtml()`` returns the
scene and the animation embedded in one page that opens without a server or
network access. :class:`ReplayRecorder` wraps that life cycle for a diagram
that contains a :class:`~pydrake.geometry.SceneGraph`, and adds what a reader
of a walk needs: a ground to walk on, a camera that follows the robot
(:meth:`ReplayRecorder.follow`), an animation that loops, and red arrows for
the pushes (:meth:`ReplayRecorder.add_arrow`).

The camera follows an animated frame, :data:`CAMERA_TARGET_PATH`: a short
inline script in the page keeps Meshcat's orbit target on that frame and
moves the camera with it, so the mouse still orbits and zooms around the
robot while it walks.
"""

from __future__ import annotations

import logging
import math
import pathlib
import re
from collections.abc import Callable

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    Meshcat,
    MeshcatAnimation,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.common.errors import RwalkError
from rwalk_drake.common.runtime import DRAKE_LOGGER

_EXTERNAL_SCRIPT = re.compile(r"<script[^>]*\bsrc\s*=\s*[\"']?https?://", re.IGNORECASE)
_EXTERNAL_STYLESHEET = re.compile(r"<link[^>]*\bhref\s*=\s*[\"']?https?://", re.IGNORECASE)

#: Meshcat path of the frame that the replay's camera follows.
CAMERA_TARGET_PATH = "/camera_target"
#: Meshcat path of the drawn ground.
GROUND_PATH = "/ground"
#: Where the camera starts, relative to its target (world frame, m): in front
#: of the robot and to its right, 34 deg off its heading (so that a lateral
#: push's arrow shows from the side), a little above the CoM.
CAMERA_OFFSET = (2.4, -1.6, 0.6)
#: Time constant of the low-pass filter on the followed point, s: the camera
#: follows the walk, not the sway of each step.
FOLLOW_SMOOTHING = 0.5
#: How far the ground reaches beyond the followed path, m.
GROUND_MARGIN = 4.0
#: Spacing of the lines drawn on the ground, m.
GROUND_LINE_SPACING = 0.5
#: Repetitions of the looping animation (Meshcat's player also has play/pause).
LOOP_REPETITIONS = 1_000_000

# The page's Meshcat viewer is the global ``viewer``; this keeps its orbit
# controls' target on the followed frame and moves the camera by the same
# amount, so the user's orbit and zoom are kept. Three.js frames are y-up: the
# camera's parent maps Drake's world (x, y, z) to (x, z, -y).
_FOLLOW_SCRIPT = """
<script>
(function () {
  const path = PATH.split("/").filter((s) => s.length > 0);
  const offset = new MeshCat.THREE.Vector3(OFFSET);
  let last = null;
  function follow() {
    const node = viewer.scene_tree.find(path);
    const camera = viewer.camera;
    if (node && node.object && camera && camera.parent && viewer.controls) {
      const p = new MeshCat.THREE.Vector3();
      node.object.getWorldPosition(p);
      camera.parent.worldToLocal(p);
      if (last === null) {
        viewer.controls.target.copy(p);
        camera.position.copy(p).add(offset);
      } else if (!p.equals(last)) {
        const d = p.clone().sub(last);
        viewer.controls.target.add(d);
        camera.position.add(d);
      }
      if (last === null || !p.equals(last)) {
        last = p.clone();
        viewer.set_dirty();
      }
    }
    requestAnimationFrame(follow);
  }
  requestAnimationFrame(follow);
})();
</script>
"""


class DropMeshcatListening(logging.Filter):
    """Drops Drake's "Meshcat listening for connections at ..." line."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Meshcat listening for connections")


def create_meshcat(*, announce: bool = True) -> Meshcat:
    """A Meshcat server on loopback, at the first free port from 7000.

    Args:
        announce: Let Drake log the viewer's address. False for a Meshcat that
            only records (Drake has no Meshcat without a server; nobody is
            meant to open this one).
    """
    if announce:
        return Meshcat(MeshcatParams(host="localhost"))
    logger = logging.getLogger(DRAKE_LOGGER)
    quiet = DropMeshcatListening()
    logger.addFilter(quiet)
    try:
        return Meshcat(MeshcatParams(host="localhost"))
    finally:
        logger.removeFilter(quiet)


class ReplayRecorder:
    """Adds a MeshcatVisualizer to a diagram, records it and saves the recording as HTML.

    Args:
        builder: The builder of the diagram to record (before ``Build``).
        scene_graph: The SceneGraph in ``builder``.
        meshcat: An existing Meshcat to draw into; if None, a new one on
            loopback that only records: Drake serves it (it has no Meshcat
            without a server) but does not announce it, and no frame is sent
            to it unless ``live``.
        publish_period: Recording frame period, s (1/32 s by default).
        live: Also send every frame to the Meshcat server while simulating
            (a live viewer at ``meshcat.web_url()``); otherwise frames only go
            into the recording.
    """

    def __init__(
        self,
        builder: DiagramBuilder,
        scene_graph: SceneGraph,
        meshcat: Meshcat | None = None,
        publish_period: float = 1.0 / 32.0,
        live: bool = False,
    ) -> None:
        self.meshcat = meshcat if meshcat is not None else create_meshcat(announce=live)
        self.live = bool(live)
        params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=publish_period)
        self.visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, self.meshcat, params)
        self._follow_extent: tuple[np.ndarray, np.ndarray] | None = None
        self._published = False
        self.draw_ground()
        if self.live:
            self._place_live_camera(np.zeros(3))

    def start(self) -> None:
        """Start recording; call before ``Simulator.AdvanceTo``."""
        self.visualizer.StartRecording(set_transforms_while_recording=self.live)

    def draw_ground(self, low: np.ndarray | None = None, high: np.ndarray | None = None) -> None:
        """Draw the ground (z <= 0) under the rectangle [low, high] (x, y in m) plus a margin.

        A flat slab with darker lines every :data:`GROUND_LINE_SPACING` along x
        and y, so that the walk's progress reads even when the camera follows.
        """
        low = np.zeros(2) if low is None else np.asarray(low, dtype=float)[:2]
        high = np.zeros(2) if high is None else np.asarray(high, dtype=float)[:2]
        spacing = GROUND_LINE_SPACING
        low = spacing * np.floor((low - GROUND_MARGIN) / spacing)
        high = spacing * np.ceil((high + GROUND_MARGIN) / spacing)
        size, centre = high - low, 0.5 * (low + high)
        thickness = 0.02
        self.meshcat.Delete(GROUND_PATH)
        self.meshcat.SetObject(
            f"{GROUND_PATH}/slab", Box(size[0], size[1], thickness), Rgba(0.78, 0.76, 0.70)
        )
        # Its top 2 mm below z = 0, the lines on it 1 mm below: no depth fighting.
        self.meshcat.SetTransform(
            f"{GROUND_PATH}/slab", RigidTransform([centre[0], centre[1], -0.5 * thickness - 0.002])
        )
        line = Rgba(0.45, 0.44, 0.40)
        for axis in (0, 1):
            other = 1 - axis
            for k, at in enumerate(np.arange(low[axis], high[axis] + 1e-9, spacing)):
                extent = [0.0, 0.0, 0.002]
                extent[axis] = 0.01
                extent[other] = size[other]
                position = [0.0, 0.0, -0.002]
                position[axis] = at
                position[other] = centre[other]
                path = f"{GROUND_PATH}/lines_{'xy'[axis]}/{k}"
                self.meshcat.SetObject(path, Box(*extent), line)
                self.meshcat.SetTransform(path, RigidTransform(position))

    def follow(self, times: np.ndarray, points: np.ndarray) -> None:
        """Make the replay's camera follow ``points`` (n, 3) in m at ``times`` (n,) in s.

        The points (the robot's CoM, say) are low-pass filtered with a time
        constant of :data:`FOLLOW_SMOOTHING` and animated as the frame
        :data:`CAMERA_TARGET_PATH`; the ground is redrawn to span them. Call
        after the simulation, before :meth:`save`. Non-finite samples (after a
        blow-up) hold the last finite one.
        """
        times = np.asarray(times, dtype=float)
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        finite = np.all(np.isfinite(points), axis=1) & np.isfinite(times[: len(points)])
        if not finite.any():
            return
        times, points = times[: len(points)][finite], points[finite]
        smooth = _low_pass(times, points, FOLLOW_SMOOTHING)
        animation = self.visualizer.get_mutable_recording()
        fps = animation.frames_per_second()
        last = math.ceil(times[-1] * fps)
        for frame in range(last + 1):
            t = frame / fps
            p = np.array([np.interp(t, times, smooth[:, i]) for i in range(3)])
            animation.SetTransform(frame, CAMERA_TARGET_PATH, RigidTransform(p))
        self._follow_extent = (points.min(axis=0), points.max(axis=0))
        self.draw_ground(*self._follow_extent)

    def add_arrow(
        self,
        name: str,
        start: float,
        end: float,
        tip: Callable[[float], np.ndarray],
        direction: np.ndarray,
        length: float,
    ) -> None:
        """Show a red arrow in the recording from ``start`` to ``end`` (s).

        The arrow points along ``direction`` (world frame) and ends at
        ``tip(t)`` (world position, m); ``length`` in m. Call after the
        simulation, before :meth:`save`.
        """
        d = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(d))
        if norm == 0.0:
            return
        d = d / norm
        path = f"/disturbances/{name}"
        red = Rgba(0.9, 0.1, 0.1, 1.0)
        self.meshcat.SetObject(f"{path}/shaft", Cylinder(0.02, length), red)
        self.meshcat.SetObject(f"{path}/tip", Sphere(0.04), red)
        self.meshcat.SetTransform(f"{path}/tip", RigidTransform([0.0, 0.0, 0.5 * length]))
        animation = self.visualizer.get_mutable_recording()
        fps = animation.frames_per_second()
        first, last = math.floor(start * fps), math.ceil(end * fps)
        R = RotationMatrix.MakeFromOneVector(d, 2)  # z along the force
        animation.SetProperty(0, path, "visible", False)
        for frame in range(first, last + 1):
            t = frame / fps
            centre = np.asarray(tip(t), dtype=float) - 0.5 * length * d
            animation.SetTransform(frame, path, RigidTransform(R, centre))
        animation.SetProperty(first, path, "visible", True)
        animation.SetProperty(last, path, "visible", False)

    def publish(self) -> None:
        """Stop recording and send the looping animation to the Meshcat server.

        A live viewer then replays the run at real speed with Meshcat's
        animation controls. Called by :meth:`save`; calling it again does nothing.
        """
        if self._published:
            return
        self.visualizer.StopRecording()
        animation = self.visualizer.get_mutable_recording()
        animation.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
        animation.set_repetitions(LOOP_REPETITIONS)
        self.visualizer.PublishRecording()
        self._published = True

    def save(self, path: str | pathlib.Path) -> pathlib.Path:
        """Publish the recording (:meth:`publish`) and write the HTML file.

        Returns:
            The path written.
        """
        self.publish()
        return write_static_html(self.meshcat, path, follow=self._follow_extent is not None)

    def _place_live_camera(self, target: np.ndarray) -> None:
        target = np.asarray(target, dtype=float) + np.array([0.0, 0.0, 0.8])
        self.meshcat.SetCameraPose(target + np.asarray(CAMERA_OFFSET), target)


def _low_pass(times: np.ndarray, points: np.ndarray, time_constant: float) -> np.ndarray:
    """First-order low-pass of ``points`` (n, d) sampled at ``times`` (n,), s."""
    out = np.empty_like(points)
    out[0] = points[0]
    for k in range(1, len(points)):
        a = 1.0 - math.exp(-max(times[k] - times[k - 1], 0.0) / time_constant)
        out[k] = out[k - 1] + a * (points[k] - out[k - 1])
    return out


def follow_script(offset: tuple[float, float, float] = CAMERA_OFFSET) -> str:
    """The inline script that keeps the page's camera on :data:`CAMERA_TARGET_PATH`.

    Args:
        offset: The camera's starting position relative to the target (world
            frame, m).
    """
    x, y, z = (float(v) for v in offset)
    return _FOLLOW_SCRIPT.replace("PATH", repr(CAMERA_TARGET_PATH)).replace(
        "OFFSET", f"{x!r}, {z!r}, {-y!r}"
    )


def write_static_html(
    meshcat: Meshcat, path: str | pathlib.Path, *, follow: bool = False
) -> pathlib.Path:
    """Write ``meshcat.StaticHtml()`` to ``path`` and check it is self-contained.

    Args:
        meshcat: The Meshcat whose scene and animation to write.
        path: The HTML file.
        follow: Add :func:`follow_script`, so the camera follows
            :data:`CAMERA_TARGET_PATH`.

    Raises:
        RwalkError: The page references an external script or stylesheet, or the
            file cannot be written.
    """
    html = meshcat.StaticHtml()
    if _EXTERNAL_SCRIPT.search(html) or _EXTERNAL_STYLESHEET.search(html):
        raise RwalkError("Meshcat's static HTML references an external script or stylesheet")
    if follow:
        end = html.rfind("</body>")
        if end < 0:
            raise RwalkError("Meshcat's static HTML has no </body> to add the camera script to")
        html = html[:end] + follow_script() + html[end:]
    path = pathlib.Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(html, encoding="utf-8")
    except OSError as err:
        raise RwalkError(f"cannot write the replay to '{path}': {err}") from err
    return path
