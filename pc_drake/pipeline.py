"""`pc-drake train` end to end: roadmap, data, fitting, evaluation with the planner, model file.

It crosses stages (training, then planning to score the new field), so it sits above both.
"""

from __future__ import annotations

import copy
import hashlib
import time
from pathlib import Path
from typing import TYPE_CHECKING

from pc_drake.data.anchors import roadmap_anchors, roadmap_directions
from pc_drake.data.bellman import bellman_graph
from pc_drake.data.grid_times import MAX_GRID_DOF, grid_targets
from pc_drake.data.pairs import generate_pairs
from pc_drake.data.roadmap import RoadmapError, build_roadmap, default_roadmap_path, load_roadmap, save_roadmap
from pc_drake.data.speed_sources import SPEED_SOURCES, make_speed_source
from pc_drake.errors import CheckpointError, ConfigurationError
from pc_drake.model.io import load_time_field, model_output_path, save_time_field
from pc_drake.paths import scene_runs_dir
from pc_drake.planning.evaluate import evaluate_planner, make_test_pairs
from pc_drake.planning.planner import PlannerConfig, TimeFieldPlanner
from pc_drake.provenance import git_commit, machine_info
from pc_drake.sadf.train import load_sadf
from pc_drake.sadf.uses import sadf_waypoint_check
from pc_drake.training.config import train_config_for
from pc_drake.training.plots import plot_training_curve
from pc_drake.training.trainer import Trainer

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["train", "SPEED_SOURCES", "ANCHOR_SOURCES", "TRAINING_COSTS", "anchor_source_for"]

ANCHOR_SOURCES = {
    "roadmap": lambda scene, roadmap, config, progress: (roadmap_anchors(roadmap, config.anchors, progress=progress),
                                                         None),
    "grid": lambda scene, roadmap, config, progress: grid_targets(scene, config.grid_anchors, progress=progress,
                                                                  directions=config.direction_weight > 0),
}
"""The anchors' builders by ``TrainConfig.anchor_source`` ('auto' resolves to one: ``anchor_source_for``):
(anchors, direction anchors or None). The grid's give both from the same FMM runs; the roadmap's
direction anchors are drawn apart (``roadmap_directions``)."""


def anchor_source_for(scene: Scene, source: str) -> str:
    """The builder that ``source`` means for ``scene``: 'auto' is the grid up to ``MAX_GRID_DOF`` joints,
    else the roadmap; 'grid' on a scene with more joints is refused (one line)."""
    if source == "auto":
        return "grid" if scene.dof <= MAX_GRID_DOF else "roadmap"
    if source == "grid" and scene.dof > MAX_GRID_DOF:
        raise ConfigurationError(f"anchor_source 'grid' needs at most {MAX_GRID_DOF} joints ({scene.name!r} has "
                                 f"{scene.dof}): use 'roadmap' or 'auto'")
    return source



def train(scene: Scene, method: str = "pc", *, minutes: float | None = None, steps: int | None = None,
          resume: bool = False, out: str | Path | None = None, run_dir: str | Path | None = None,
          overrides: dict | None = None, device=None, progress: bool = True, sadf=None,
          sadf_speeds: bool = False, sadf_waypoints: bool = False, speeds: str = "exact",
          init: str | Path | None = None, on_checkpoint=None) -> tuple[Path, dict]:
    """Train ``method`` on ``scene`` and write the model (default ``models/<scene>/<method>.pt``).

    ``speeds`` picks the training speeds' distance (the paper's SADF ablation): ``exact`` (Drake's
    clearance), ``points`` (the environment's exact distance at 32 surface points per link,
    ``pc_drake.sadf.points``) or ``sadf`` (the learned field; ``sadf_speeds`` is the same).
    ``sadf`` (an ``ArticulatedSADF``) defaults to the scene's shipped field; with
    ``sadf_waypoints`` it checks the constraint waypoints. ``init`` (a model file of the same robot
    and network, e.g. of the scene before its obstacles moved) warm-starts the fitting.
    ``on_checkpoint`` is called with the checkpoint's path after each checkpoint (``Trainer``).

    Returns:
        (model path, manifest).
    """
    settings = dict(overrides or {})
    if minutes is not None:
        settings["minutes"] = minutes
    if steps is not None:
        settings["steps"] = steps
    if sadf_speeds:
        speeds = "sadf"
    if speeds not in SPEED_SOURCES:
        raise ConfigurationError(f"unknown speed source {speeds!r}; choose one of {', '.join(SPEED_SOURCES)}")
    sadf_speeds = speeds == "sadf"
    if (sadf_speeds or sadf_waypoints) and sadf is None:

        sadf = load_sadf(scene)
    source = make_speed_source(speeds, scene, sadf)
    if speeds != "exact":
        # the cache key changes with the source's fingerprint (the learned field's, for the SADF)
        settings["data"] = {**settings.get("data", {}), "source": source.fingerprint}
    config = train_config_for(scene, method, settings)
    run_dir = Path(run_dir or scene_runs_dir(scene) / method)
    out_path = Path(out or model_output_path(scene, method))
    source_name = anchor_source_for(scene, config.anchor_source)  # a bad choice fails before any work
    roadmap, roadmap_info, anchors, directions, bellman = None, None, None, None, None
    # a roadmap costed with the exact speeds would leak them into the ablation; without a roadmap
    # (build_roadmap false) there is nothing to anchor to
    if speeds != "exact" or not config.build_roadmap:
        config.drop_roadmap_terms()
    if method == "pc" and config.build_roadmap:
        if config.roadmap.minutes is None:  # the edge-check budget: bounded, the rest checked lazily
            caps = [config.roadmap_minutes, config.roadmap_share * config.minutes if config.minutes else None]
            caps = [c for c in caps if c is not None]
            config.roadmap.minutes = min(caps) if caps else None
        # the scene's own roadmap (a built-in scene's shipped one) serves too when the model goes
        # elsewhere (a data home, --out): it is checked against the scene version, and its build
        # time counts in the budget all the same
        shipped = default_roadmap_path(scene)
        roadmap, roadmap_info = _roadmap_for(scene, config, out_path.with_name("roadmap.npz"), progress, also=shipped)
        if config.anchor_weight > 0 or (source_name == "grid" and config.direction_weight > 0):
            t_anchor = time.perf_counter()
            anchors, directions = ANCHOR_SOURCES[source_name](scene, roadmap, config, progress)
            roadmap_info["anchor_source"] = source_name
            roadmap_info["anchors"] = len(anchors)
            if directions is not None:
                roadmap_info["directions"] = len(directions)
            roadmap_info["anchor_s"] = time.perf_counter() - t_anchor
        if config.direction_weight > 0 and directions is None:
            t_direction = time.perf_counter()
            directions = roadmap_directions(roadmap, config.directions, progress=progress)
            roadmap_info["directions"] = len(directions)
            roadmap_info["direction_s"] = time.perf_counter() - t_direction
        if config.bellman_weight > 0:
            t_bellman = time.perf_counter()
            bellman = bellman_graph(roadmap, config.bellman)
            roadmap_info["bellman_states"] = len(bellman)
            roadmap_info["bellman_s"] = time.perf_counter() - t_bellman
        if config.minutes is not None:
            # the roadmap and the anchors are part of the training budget (a reused roadmap's build
            # time too, so that a budget means the same with and without a roadmap on disk)
            spent = ((roadmap_info.get("build_s") or 0.0) + roadmap_info.get("anchor_s", 0.0)
                     + roadmap_info.get("direction_s", 0.0) + roadmap_info.get("bellman_s", 0.0))
            roadmap_info["budget_minutes"] = config.minutes
            config.minutes = max(0.05 * config.minutes, config.minutes - spent / 60.0)
    data, oracle = None, None
    if speeds != "exact":

        t_data = time.perf_counter()
        data = generate_pairs(scene, config.data, speed_source=source, progress=progress)
        t_data = time.perf_counter() - t_data
    if sadf_waypoints:

        oracle = sadf_waypoint_check(sadf)
    trainer = Trainer(scene, config, run_dir, device=device, progress=progress, data=data, collision_oracle=oracle,
                      anchors=anchors, directions=directions, bellman=bellman, on_checkpoint=on_checkpoint,
                      probe=descent_probe(scene, config.probe_pairs) if config.probe_pairs else None)
    resumed = trainer.load_checkpoint() if resume else False
    warm_start = None
    if init is not None and not resumed:
        warm_start = _warm_start(trainer, init)
    summary = trainer.fit()
    if data is not None:  # generated here, not by the trainer (or loaded from the cache)
        summary["data_seconds"] = t_data
    pairs = make_test_pairs(scene, config.eval_pairs)
    evaluation = {}
    for adaptive in (False, True):
        planner = TimeFieldPlanner(scene, trainer.model, PlannerConfig(adaptive=adaptive, straight_first=adaptive),
                                   device=trainer.device,
                                   roadmap=roadmap)
        stats, _ = evaluate_planner(planner, pairs)
        evaluation["adaptive" if adaptive else "no_adaptive"] = stats
    manifest = {
        "trained_at": time.strftime("%Y-%m-%d %H:%M:%S"),
        "git_commit": git_commit(),
        "machine": machine_info(),
        "device": str(trainer.device),
        "resumed": resumed,
        "training": summary,
        "settings": trainer.config.to_dict(),  # the weights the loss used
        "sadf": {"speeds": bool(sadf_speeds), "waypoints": bool(sadf_waypoints)},
        "speed_source": speeds,
        "band_sampler": getattr(trainer.data, "sampler", "rejection"),
        "roadmap": roadmap_info,
        "warm_start": warm_start,
        "evaluation": {"pairs": config.eval_pairs, "seed": 12345, **evaluation},
    }
    trainer.write_log({**summary, "evaluation": evaluation})
    path = save_time_field(out_path, trainer.model, scene=scene, method=method, manifest=manifest)
    plot_training_curve(trainer.history, path.with_name(f"{path.stem}_loss.png"),
                        title=f"{method} on {scene.name}: {summary['steps']} steps, {summary['wall_time_s'] / 60:.1f} min")
    return path, manifest


PROBE_SEED = 24680
"""Seed of the training probe's pairs: not the final evaluation's (12345) nor the benchmarks'."""


def descent_probe(scene: Scene, pairs: int):
    """``model -> {"sr", "csr"}``: the plain descent (no replanning, no straight-segment shortcut)
    on ``pairs`` held-out random free pairs, every success passing the exact check."""
    test_pairs = make_test_pairs(scene, pairs, seed=PROBE_SEED)

    def probe(model) -> dict:
        # a copy: the planner freezes its model's parameters, and this one is still training
        frozen = copy.deepcopy(model)
        planner = TimeFieldPlanner(scene, frozen, PlannerConfig(adaptive=False, straight_first=False, backend="torch"),
                                   device=next(frozen.parameters()).device)
        stats, _ = evaluate_planner(planner, test_pairs)
        return {"sr": stats["sr"], "csr": stats["csr"]}

    return probe


def _warm_start(trainer, init) -> dict:
    """Start the fitting from another model of the same robot (obstacles moved, say): its weights,
    whatever scene it was trained for; the network settings must match."""

    model, manifest = load_time_field(init)  # no scene check: the scene is allowed to differ
    if model.config.to_dict() != trainer.model.config.to_dict():
        raise CheckpointError(f"--init {init}: its network ({model.config.to_dict()}) is not the one this training "
                              f"builds ({trainer.model.config.to_dict()}); pass the same model settings")
    trainer.model.load_state_dict(model.state_dict())
    return {"file": str(init), "sha256": hashlib.sha256(Path(init).read_bytes()).hexdigest()[:16],
            "scene": manifest.get("scene"), "scene_hash": manifest.get("scene_hash"), **_training_before(manifest)}


TRAINING_COSTS = ("steps", "wall_time_s", "data_seconds")
"""What a training's manifest records of its cost (``training``), summed over its warm starts."""


def _training_before(manifest: dict) -> dict:
    """What the model a training warm-starts from cost (its fitting's steps and wall time and its data's
    seconds, those of the models it was warm-started from included) and its settings: a model refined from
    another records the whole recipe and its time (``benchmarks/shipped_models.py`` adds them up)."""
    t, before = manifest.get("training") or {}, manifest.get("warm_start") or {}
    costs = {k: (t.get(k) or 0) + (before.get(k) or 0) for k in TRAINING_COSTS}
    return {**costs, "settings": manifest.get("settings") or {}}


def _roadmap_for(scene: Scene, config, path: Path, progress: bool, also: Path | None = None):
    """The scene's roadmap at ``path`` (or at ``also``, a shipped one) when it was built with the same
    settings for this scene version, else a new one (written to ``path``). Returns (roadmap, info for
    the manifest)."""
    from dataclasses import asdict

    for found in dict.fromkeys(p for p in (path, also) if p is not None and p.is_file()):
        try:
            roadmap = load_roadmap(found, scene)
            if _serves(roadmap.info.get("settings") or {}, roadmap.fully_checked, asdict(config.roadmap)):
                build_s = roadmap.info.get("build_s") or 0.0
                if config.roadmap.minutes is not None:  # what building it under this budget would cost
                    edge_s = roadmap.info.get("edge_check_s") or build_s
                    build_s = min(build_s, 60.0 * config.roadmap.minutes + build_s - edge_s)
                return roadmap, {"file": str(found), "reused": True, "build_s": build_s,
                                 "nodes": len(roadmap), "edges": len(roadmap.edges),
                                 "unchecked_edges": int((~roadmap.checked).sum()),
                                 "largest_component_share": roadmap.largest_component_share()}
        except RoadmapError:
            pass  # stale or unreadable: rebuilt below
    roadmap = build_roadmap(scene, config.roadmap, progress=progress)
    save_roadmap(roadmap, path)
    return roadmap, {"file": str(path), "reused": False, "build_s": roadmap.info["build_s"], "nodes": len(roadmap),
                     "edges": len(roadmap.edges), "unchecked_edges": int((~roadmap.checked).sum()),
                     "largest_component_share": roadmap.largest_component_share()}


def _serves(built: dict, fully_checked: bool, wanted: dict) -> bool:
    """Whether a roadmap built with settings ``built`` serves a training that wants ``wanted``: the
    same recipe, and at least as many of its edges checked (all, or a budget no smaller)."""
    if {k: v for k, v in built.items() if k != "minutes"} != {k: v for k, v in wanted.items() if k != "minutes"}:
        return False
    if fully_checked or wanted.get("minutes") is None:
        return fully_checked
    return built.get("minutes") is not None and float(built["minutes"]) >= float(wanted["minutes"])
