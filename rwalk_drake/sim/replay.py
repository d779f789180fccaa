"""Offline Meshcat replays: record a simulation and write one self-contained HTML file.

Drake's :class:`~pydrake.geometry.Meshcat` serves a live viewer; after
``StartRecording`` / ``PublishRecording`` its ``StaticHtml()`` returns the
scene and the animation embedded in one page that opens without a server or
network access. :class:`ReplayRecorder` wraps that life cycle for a diagram
that contains a :class:`~pydrake.geometry.SceneGraph`.
"""

from __future__ import annotations

import math
import pathlib
import re
from collections.abc import Callable

import numpy as np
from pydrake.geometry import (
    Cylinder,
    Meshcat,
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

_EXTERNAL_SCRIPT = re.compile(r"<script[^>]*\bsrc\s*=\s*[\"']?https?://", re.IGNORECASE)
_EXTERNAL_STYLESHEET = re.compile(r"<link[^>]*\bhref\s*=\s*[\"']?https?://", re.IGNORECASE)


def create_meshcat() -> Meshcat:
    """A headless Meshcat server on the first free localhost port from 7000."""
    return Meshcat(MeshcatParams(host="localhost"))


class ReplayRecorder:
    """Adds a MeshcatVisualizer to a diagram and saves its recording as HTML.

    Args:
        builder: The builder of the diagram to record (before ``Build``).
        scene_graph: The SceneGraph in ``builder``.
        meshcat: An existing Meshcat to draw into; a new headless one if None.
        publish_period: Recording frame period, s (1/32 s by default).
    """

    def __init__(
        self,
        builder: DiagramBuilder,
        scene_graph: SceneGraph,
        meshcat: Meshcat | None = None,
        publish_period: float = 1.0 / 32.0,
    ) -> None:
        self.meshcat = meshcat if meshcat is not None else create_meshcat()
        params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=publish_period)
        self.visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, self.meshcat, params)

    def start(self) -> None:
        """Start recording; call before ``Simulator.AdvanceTo``."""
        self.visualizer.StartRecording(set_transforms_while_recording=False)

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
        self.meshcat.SetObject(f"{path}/shaft", Cylinder(0.012, length), red)
        self.meshcat.SetObject(f"{path}/tip", Sphere(0.03), red)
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

    def save(self, path: str | pathlib.Path) -> pathlib.Path:
        """Stop recording, publish the animation and write the HTML file.

        Returns:
            The path written.
        """
        self.visualizer.StopRecording()
        self.visualizer.PublishRecording()
        return write_static_html(self.meshcat, path)


def write_static_html(meshcat: Meshcat, path: str | pathlib.Path) -> pathlib.Path:
    """Write ``meshcat.StaticHtml()`` to ``path`` and check it is self-contained.

    Raises:
        RwalkError: The page references an external script or stylesheet, or the
            file cannot be written.
    """
    html = meshcat.StaticHtml()
    if _EXTERNAL_SCRIPT.search(html) or _EXTERNAL_STYLESHEET.search(html):
        raise RwalkError("Meshcat's static HTML references an external script or stylesheet")
    path = pathlib.Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(html, encoding="utf-8")
    except OSError as err:
        raise RwalkError(f"cannot write the replay to '{path}': {err}") from err
    return path
