"""Pictures of what a person wants to see: training curves, time-field slices with paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_training_curve", "plot_time_field_slice"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: str | Path) -> Path:
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_training_curve(history: list[dict], path: str | Path, *, title: str = "") -> Path:
    """Block-mean loss against step (rollbacks marked) as a PNG."""
    plt = _pyplot()
    steps = [h["step"] for h in history if "loss" in h]
    losses = [h["loss"] for h in history if "loss" in h]
    rollbacks = [h["step"] for h in history if "rollback_to" in h]
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    ax.plot(steps, losses, lw=1.5)
    for s in rollbacks:
        ax.axvline(s, color="tab:red", alpha=0.3, lw=1)
    ax.set_xlabel("step")
    ax.set_ylabel("loss (block mean)")
    ax.set_yscale("log")
    ax.set_title(title or "training loss")
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)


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
    ax.set_xlabel(f"{scene.joint_names[i]} (rad)")
    ax.set_ylabel(f"{scene.joint_names[j]} (rad)")
    ax.set_title(f"{scene.name}: time field slice (grey: in collision)")
    ax.legend(loc="upper right", fontsize=7)
    return _save(plt, fig, path)
