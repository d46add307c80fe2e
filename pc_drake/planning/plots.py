"""Pictures of what a person wants to see: time-field slices with paths, rigid-body paths."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.figures import pyplot as _pyplot, save_figure as _save
from pc_drake.sadf.shapes import shape_mesh
from pc_drake.scene.geometry import default_query_object, environment_geometry_ids

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["plot_time_field_slice", "plot_rigid_paths"]


def plot_time_field_slice(planner, q_start, q_goal, path: str | Path, *, joints=(0, 1), resolution: int = 80,
                          plan=None) -> Path:
    """T(start, x) over a 2-D slice through the start (two joints varied, the others fixed),
    with the exact collision map of that slice and, if given, a plan's path projected on it.

    Args:
        planner: a ``TimeFieldPlanner``.
        q_start, q_goal: configurations (rad).
        path: output PNG.
        joints: the two joint indices spanned by the slice.
        plan: an optional ``PlanResult`` whose path is drawn.
    """
    plt = _pyplot()
    scene = planner.scene
    i, j = joints
    xs = scene.to_normalized(np.asarray(q_start, float))
    grid = np.linspace(-0.5, 0.5, resolution)
    A, B = np.meshgrid(grid, grid)
    pts = np.repeat(xs[None], A.size, 0)
    pts[:, i], pts[:, j] = A.ravel(), B.ravel()
    T = planner.travel_time(np.repeat(xs[None], len(pts), 0), pts).reshape(A.shape)
    free = np.asarray(scene.is_free(scene.from_normalized(pts))).reshape(A.shape)
    fig, ax = plt.subplots(figsize=(5.5, 5), dpi=110)
    extent = [scene.q_min[i], scene.q_max[i], scene.q_min[j], scene.q_max[j]]
    im = ax.imshow(T, origin="lower", extent=extent, cmap="viridis", aspect="auto")
    ax.contour(scene.from_normalized(pts)[:, i].reshape(A.shape), scene.from_normalized(pts)[:, j].reshape(A.shape),
               free.astype(float), levels=[0.5], colors="white", linewidths=1.2)
    ax.imshow(np.where(free, np.nan, 1.0), origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.5,
              alpha=0.55, aspect="auto")
    fig.colorbar(im, ax=ax, label="T(start, x)")
    if plan is not None and len(plan.path):
        ax.plot(plan.path[:, i], plan.path[:, j], color="tab:red", lw=2, label="plan (projected)")
    ax.plot(q_start[i], q_start[j], "o", color="white", mec="k", label="start")
    ax.plot(q_goal[i], q_goal[j], "*", color="gold", mec="k", ms=12, label="goal")
    units = scene.coordinate_units
    ax.set_xlabel(f"{scene.joint_names[i]} ({units[i]})")
    ax.set_ylabel(f"{scene.joint_names[j]} ({units[j]})")
    ax.set_title(f"{scene.name}: time field slice (grey: in collision)")
    ax.legend(loc="upper right", fontsize=7)
    return _save(plt, fig, path)


def _world_geometries(scene: Scene, robot: bool):
    """``(name, vertices (V, 3))`` of every proximity geometry of the robot (in its body frames) or
    of the environment (``pc_drake.scene.geometry``; in the world frame)."""
    from pydrake.geometry import Role


    inspector = scene.diagram.scene_graph().model_inspector()
    out = []
    if not robot:
        query = default_query_object(scene)
        for gid in environment_geometry_ids(scene):
            X = query.GetPoseInWorld(gid).GetAsMatrix4()
            out.append((inspector.GetName(gid), shape_mesh(inspector.GetShape(gid)).vertices @ X[:3, :3].T + X[:3, 3]))
        return out
    plant = scene.plant
    for index in plant.GetBodyIndices(scene.robot_instance):
        body = plant.get_body(index)
        frame_id = plant.GetBodyFrameIdIfExists(index)
        if frame_id is None:
            continue
        for gid in inspector.GetGeometries(frame_id, Role.kProximity):
            X = inspector.GetPoseInFrame(gid).GetAsMatrix4()
            out.append((body.name(), shape_mesh(inspector.GetShape(gid)).vertices @ X[:3, :3].T + X[:3, 3]))
    return out


def _hull_xy(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    xy = points[:, :2]
    try:
        return xy[ConvexHull(xy).vertices]
    except Exception:  # degenerate (a flat shape seen edge-on): its bounding segment
        return xy[[int(np.argmin(xy[:, 0])), int(np.argmax(xy[:, 0]))]]


def plot_rigid_paths(scene: Scene, paths: list, path: str | Path, *, footprints: int = 12, title: str = "",
                     colors=None) -> Path:
    """Top-down view of a rigid-robot scene (SE(2)/SE(3)): the obstacles' footprints (those that
    reach the robot's height band; the floor is left out), each path of the robot's origin, and
    the robot's outline at ``footprints`` poses along each path (start white, goal green)."""
    import torch
    from matplotlib.patches import Polygon

    plt = _pyplot()
    robot_parts = _world_geometries(scene, robot=True)  # in the body frame
    if not robot_parts:
        raise ValueError(f"scene {scene.name!r}: the robot has no collision geometry to draw")
    kin = scene.torch_kinematics(dtype=torch.float64)
    body = kin.body_names[-1]
    planar = scene.dof == 3
    z_band = (-np.inf, np.inf)
    if planar:  # SE(2): the robot's height band at its fixed height
        X0 = scene.body_poses(np.clip(np.zeros(scene.dof), scene.q_min, scene.q_max))[body]
        zs = np.concatenate([v[:, 2] for _, v in robot_parts]) + X0[2, 3]
        z_band = (zs.min(), zs.max())
    fig, ax = plt.subplots(figsize=(7, 7 * scene.q_span[1] / scene.q_span[0] if scene.q_span[0] > 0 else 7))
    for _, v in _world_geometries(scene, robot=False):
        if v[:, 2].max() <= 1e-6 or v[:, 2].max() < z_band[0] or v[:, 2].min() > z_band[1]:
            continue  # the floor, or out of the robot's reach in height
        ax.add_patch(Polygon(_hull_xy(v), closed=True, facecolor="0.55", edgecolor="0.3", lw=0.5, alpha=0.8))
    colors = colors or plt.cm.tab10.colors
    for k, p in enumerate(paths):
        p = np.atleast_2d(np.asarray(p, dtype=float))
        poses = kin(torch.as_tensor(p))[:, kin.body_names.index(body)].numpy()
        color = colors[k % len(colors)]
        ax.plot(poses[:, 0, 3], poses[:, 1, 3], "-", color=color, lw=1.8)
        picks = np.unique(np.linspace(0, len(p) - 1, max(2, footprints)).round().astype(int))
        for i in picks:
            face = "white" if i == 0 else ("#4c4" if i == len(p) - 1 else "none")
            for _, v in robot_parts:
                w = v @ poses[i, :3, :3].T + poses[i, :3, 3]
                ax.add_patch(Polygon(_hull_xy(w), closed=True, facecolor=face, edgecolor=color, lw=0.8,
                                     alpha=0.9 if face != "none" else 0.6))
    lo, hi = scene.q_min[:2], scene.q_max[:2]
    pad = 0.05 * (hi - lo)
    ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
    ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{scene.name}: {len(paths)} path(s), top view")
    return _save(plt, fig, path)
