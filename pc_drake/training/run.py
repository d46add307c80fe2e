"""Train a time field end to end: data, trainer, evaluation, model file with manifest."""

from __future__ import annotations

import time
from pathlib import Path

from pc_drake.model.io import default_model_path, save_time_field
from pc_drake.paths import REPO_ROOT
from pc_drake.planning.evaluate import evaluate_planner, make_test_pairs
from pc_drake.planning.planner import PlannerConfig, TimeFieldPlanner
from pc_drake.planning.plots import plot_training_curve
from pc_drake.training.config import train_config_for
from pc_drake.training.trainer import Trainer, git_commit, machine_info

__all__ = ["train"]


def train(scene, method: str = "pc", *, minutes: float | None = None, steps: int | None = None,
          resume: bool = False, out: str | Path | None = None, run_dir: str | Path | None = None,
          overrides: dict | None = None, device=None, progress: bool = True) -> tuple[Path, dict]:
    """Train ``method`` on ``scene`` and write the model (default ``models/<scene>/<method>.pt``).

    Returns:
        (model path, manifest).
    """
    settings = dict(overrides or {})
    if minutes is not None:
        settings["minutes"] = minutes
    if steps is not None:
        settings["steps"] = steps
    config = train_config_for(scene, method, settings)
    run_dir = Path(run_dir or REPO_ROOT / "runs" / scene.name / method)
    trainer = Trainer(scene, config, run_dir, device=device, progress=progress)
    resumed = trainer.load_checkpoint() if resume else False
    summary = trainer.fit()
    pairs = make_test_pairs(scene, config.eval_pairs)
    evaluation = {}
    for adaptive in (False, True):
        planner = TimeFieldPlanner(scene, trainer.model, PlannerConfig(adaptive=adaptive), device=trainer.device)
        stats, _ = evaluate_planner(planner, pairs)
        evaluation["adaptive" if adaptive else "no_adaptive"] = stats
    manifest = {
        "trained_at": time.strftime("%Y-%m-%d %H:%M:%S"),
        "git_commit": git_commit(),
        "machine": machine_info(),
        "device": str(trainer.device),
        "resumed": resumed,
        "training": summary,
        "settings": config.to_dict(),
        "evaluation": {"pairs": config.eval_pairs, "seed": 12345, **evaluation},
    }
    trainer.write_log({**summary, "evaluation": evaluation})
    path = save_time_field(out or default_model_path(scene.name, method), trainer.model, scene=scene,
                           method=method, manifest=manifest)
    plot_training_curve(trainer.history, path.with_name(f"{path.stem}_loss.png"),
                        title=f"{method} on {scene.name}: {summary['steps']} steps, {summary['wall_time_s'] / 60:.1f} min")
    return path, manifest
