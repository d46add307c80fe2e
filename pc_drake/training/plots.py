"""The training curve: block-mean loss against step, rollbacks marked."""

from __future__ import annotations

from pathlib import Path

from pc_drake.figures import pyplot, save_figure

__all__ = ["plot_training_curve"]


def plot_training_curve(history: list[dict], path: str | Path, *, title: str = "") -> Path:
    """Block-mean loss against step (rollbacks marked) as a PNG."""
    plt = pyplot()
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
    return save_figure(plt, fig, path)
