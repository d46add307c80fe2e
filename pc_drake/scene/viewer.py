"""Meshcat views of a scene: the robot at a configuration, optional paths, saved as HTML.

Meshcat always binds to localhost on a free port (never all interfaces).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.errors import PcDrakeError
from pc_drake.files import write_text_atomic

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["make_meshcat", "SceneViewer", "draw_ghost", "end_effector_points", "save_html"]


def make_meshcat():
    """A Drake ``Meshcat`` bound to localhost on a free port."""
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host = "localhost"
    params.port = 0
    return Meshcat(params)


class SceneViewer:
    """A scene drawn in meshcat: robot, environment, end-effector paths.

    Args:
        scene: a ``Scene``.
        meshcat: an existing ``Meshcat`` (default: a new one on localhost).
    """

    def __init__(self, scene: Scene, *, meshcat=None):
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

        self.scene = scene
        self.meshcat = meshcat or make_meshcat()
        builder, _ = scene.make_builder()
        builder.plant().Finalize()
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        self.visualizer = MeshcatVisualizer.AddToBuilder(builder.builder(), builder.scene_graph(), self.meshcat, params)
        self.diagram = builder.Build()
        self.plant = self.diagram.plant()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)

    def show(self, q) -> None:
        """Draw the robot at configuration ``q`` (rad)."""
        q = self.scene.validate_q(q, check_limits=False)
        self.plant.SetPositions(self.plant_context, q)
        self.diagram.ForcedPublish(self.context)

    def end_effector_points(self, path, body: str | None = None) -> np.ndarray:
        """World positions ``(3, N)`` of the end-effector body along a path ``(N, dof)``."""
        return end_effector_points(self.scene, path, body)

    def draw_path(self, path, *, name: str = "path", rgba=(0.1, 0.8, 0.2, 1.0), line_width: float = 4.0) -> None:
        """Draw the end-effector trace of a joint-space path as a line."""
        from pydrake.geometry import Rgba

        self.meshcat.SetLine(f"/pc_drake/{name}", self.end_effector_points(path), line_width, Rgba(*rgba))

    def animate(self, path, *, speed: float = 0.4, fps: float = 30.0, ghosts: bool = True) -> float:
        """Record the robot moving along a joint-space path ``(N, dof)`` as a meshcat animation
        (kinematic playback: no dynamics), at ``speed`` box-widths per second in the normalized
        planning box, with translucent ghosts at both ends; returns the duration (s).
        ``save_html`` then writes a page that plays it."""
        path = np.atleast_2d(self.scene.validate_q(path, name="path", check_limits=False))
        x = self.scene.to_normalized(path)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
        duration = max(1.0, float(s[-1]) / speed)
        times = np.linspace(0.0, duration, max(2, int(duration * fps) + 1))
        along = times / duration * s[-1]
        frames = np.stack([np.interp(along, s, path[:, j]) for j in range(self.scene.dof)], 1) if s[-1] > 0 else \
            np.repeat(path[:1], len(times), 0)
        if ghosts:
            draw_ghost(self.meshcat, self.scene, path[0], "start", rgba=(0.95, 0.95, 0.95, 0.3))
            draw_ghost(self.meshcat, self.scene, path[-1], "goal", rgba=(0.2, 0.9, 0.3, 0.3))
        self.visualizer.StartRecording(set_transforms_while_recording=False)
        for t, q in zip(times, frames):
            self.context.SetTime(float(t))
            self.plant.SetPositions(self.plant_context, q)
            self.diagram.ForcedPublish(self.context)
        self.visualizer.StopRecording()
        self.visualizer.PublishRecording()
        return duration

    def save_html(self, path: str | Path) -> Path:
        """Write the current view as a self-contained HTML page (``Meshcat.StaticHtml``)."""
        return save_html(self.meshcat, path)


def _ee_frame(scene: Scene, name: str | None = None):
    plant = scene.plant
    name = name or scene.end_effector
    if name is None:
        raise PcDrakeError(f"scene {scene.name!r} names no robot.end_effector")
    if plant.HasFrameNamed(name, scene.robot_instance):
        return plant.GetFrameByName(name, scene.robot_instance)
    if plant.HasBodyNamed(name, scene.robot_instance):
        return plant.GetBodyByName(name, scene.robot_instance).body_frame()
    raise PcDrakeError(f"scene {scene.name!r}: no frame or body {name!r} on the robot")


def end_effector_points(scene: Scene, path, frame: str | None = None) -> np.ndarray:
    """World positions ``(3, N)`` of the end effector along a joint-space path ``(N, dof)``."""
    plant = scene.plant
    ee = _ee_frame(scene, frame)
    ctx = plant.CreateDefaultContext()
    out = []
    for q in np.atleast_2d(np.asarray(path, dtype=float)):
        plant.SetPositions(ctx, q)
        out.append(ee.CalcPoseInWorld(ctx).translation())
    return np.asarray(out).T


def draw_ghost(meshcat, scene, q, name: str, rgba=(0.2, 0.6, 1.0, 0.25)) -> None:
    """The robot's collision geometry at ``q`` drawn translucent under ``/pc_drake/ghosts/<name>``."""
    from pydrake.geometry import Role, Rgba

    plant = scene.plant
    inspector = scene.diagram.scene_graph().model_inspector()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.asarray(q, dtype=float))
    for index in plant.GetBodyIndices(scene.robot_instance):
        body = plant.get_body(index)
        frame_id = plant.GetBodyFrameIdIfExists(index)
        if frame_id is None:
            continue
        X_WB = plant.EvalBodyPoseInWorld(ctx, body)
        for gid in inspector.GetGeometries(frame_id, Role.kProximity):
            path = f"/pc_drake/ghosts/{name}/{body.name()}/{gid.get_value()}"
            meshcat.SetObject(path, inspector.GetShape(gid), Rgba(*rgba))
            meshcat.SetTransform(path, X_WB @ inspector.GetPoseInFrame(gid))


def save_html(meshcat, path: str | Path) -> Path:
    """Write meshcat's scene (and recorded animation, if any) as one self-contained HTML file."""

    path = Path(path)
    try:
        write_text_atomic(path, meshcat.StaticHtml())
    except OSError as exc:
        raise PcDrakeError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path
