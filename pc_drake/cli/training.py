"""Training commands: ``train``, ``roadmap``, ``train-sadf``, ``train-many``."""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

from pc_drake.cli.common import (_COUNT, _NON_NEGATIVE_INT, _POSITIVE, _scene, command, merge_settings,
                                 parse_setting)
from pc_drake.data.speed_sources import SPEED_SOURCES
from pc_drake.errors import ConfigurationError, PcDrakeError


DEFAULT_TRAIN_MINUTES = 15.0
"""`pc-drake train`'s budget when neither the command nor the scene file sets --minutes or --steps."""


TRAIN_METHODS = ("pc", "ntfields", "pntfields")
"""``pc_drake.training.config.METHODS`` (tested equal), named here so that the parser does not load torch."""


def _train_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene")
    p.add_argument("--method", default="pc", choices=TRAIN_METHODS)
    p.add_argument("--minutes", type=_POSITIVE, help="wall-clock budget of the roadmap and the fitting (data "
                   "generation comes on top; default 15, 3.5 with --init, unless --steps is given or the run resumes); "
                   "with --resume the total, the time already trained included")
    p.add_argument("--steps", type=_COUNT, help="optimizer steps (upper bound with --minutes)")
    p.add_argument("--init", metavar="MODEL.pt", help="warm start: begin from this model of the same robot and "
                   "network (for a scene whose obstacles changed); unless set, a 3.5-minute budget and 30%% of the "
                   "training pairs")
    p.add_argument("--resume", action="store_true", help="continue from the run's last checkpoint (a checkpoint "
                   "is written every 2 minutes, and at least ten times within a --minutes budget)")
    p.add_argument("--early-stop", type=_COUNT, metavar="N", help="stop once N probes in a row (one a minute, "
                   "the plain descent on 50 held-out pairs) have not raised the best SR by a point")
    p.add_argument("--batch-size", type=_COUNT)
    p.add_argument("--pairs", type=_COUNT, help="number of training pairs")
    p.add_argument("--seed", type=_NON_NEGATIVE_INT)
    p.add_argument("--out", help="model file (default models/<scene>/<method>.pt: in the data home for a built-in "
                   "scene, beside the scene file for yours)")
    p.add_argument("--run-dir", help="checkpoint folder (default runs/<scene>/<method>, beside the scene file for yours)")
    p.add_argument("--device", help="torch device (default: cuda when present, else cpu)")
    p.add_argument("--threads", type=_COUNT, help="CPU threads for torch (default 2)")
    p.add_argument("--speeds", choices=list(SPEED_SOURCES), default="exact",
                   help="distance behind the training speeds: Drake's exact clearance (default), the "
                        "environment's exact distance at 32 surface points per link, or the learned SADF")
    p.add_argument("--sadf-speeds", action="store_true", help="same as --speeds sadf (models/<scene>/sadf.pt)")
    p.add_argument("--sadf-waypoints", action="store_true", help="check constraint waypoints with the SADF")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a training setting (repeatable; dotted for sections: model.fourier_scale=6, "
                        "data.num_pairs=200000, lambda_m=0.1); the manifest records every setting")


def resolve_budget(scene, method: str, overrides: dict, *, minutes: float | None, steps: int | None, resume: bool,
                   warm: bool) -> tuple[float | None, dict, list[str]]:
    """What ``pc-drake train`` fills in where the command and the scene file are silent: the budget
    (``DEFAULT_TRAIN_MINUTES``; a warm start's ``training.config.WARM_START``; none on ``--resume``)
    and, for a warm start (``--init``, resumed or not, so that a resumed warm start keeps its pairs),
    its share of the training pairs. Returns (minutes, the overrides with the pairs, notes to print);
    a bad setting raises its one-line error here, before any note."""
    overrides = copy.deepcopy(overrides)
    sections = [scene.config.training, (scene.config.training.get("methods") or {}).get(method) or {}, overrides]
    budget_silent = (minutes is None and steps is None and not resume
                     and not any({"minutes", "steps"} & set(s) for s in sections))
    notes = []
    if not (budget_silent or warm):
        return minutes, overrides, notes
    from pc_drake.training.config import WARM_START, train_config_for

    config = train_config_for(scene, method, overrides)
    if warm and not any("num_pairs" in (s.get("data") or {}) for s in sections):
        pairs = max(1, round(WARM_START.pairs_share * config.data.num_pairs))
        merge_settings(overrides, {"data": {"num_pairs": pairs}})
        notes.append(f"warm start: {pairs:,} training pairs ({WARM_START.pairs_share:.0%} of "
                     f"{config.data.num_pairs:,}; --pairs sets them)")
    if budget_silent:
        minutes = WARM_START.minutes if warm else DEFAULT_TRAIN_MINUTES
        notes.append(f"no --minutes or --steps: a {minutes:g}-minute budget for the roadmap and the fitting (data "
                     f"generation comes on top{'; a warm start' if warm else ''})")
    return minutes, overrides, notes


def task_budget(*, resume: bool, warm: bool):
    """``plan_tasks``' ``options_for`` for ``pc-drake train-many``: each task's budget and warm-start
    pairs filled in as ``pc-drake train`` fills them (``resolve_budget``), its notes printed."""

    def options_for(scene, method: str, options: dict) -> dict:
        minutes, overrides, notes = resolve_budget(scene, method, options.get("overrides") or {},
                                                   minutes=options.get("minutes"), steps=options.get("steps"),
                                                   resume=resume, warm=warm)
        for note in notes:
            print(f"{scene.name} {method}: {note}", flush=True)
        return {**options, "minutes": minutes, "overrides": overrides}

    return options_for


@command("train", help="train a time field (pc, ntfields or pntfields)", arguments=_train_arguments)
def _cmd_train(args) -> int:
    from pc_drake.pipeline import train

    scene = _scene(args)
    overrides = {}
    if args.batch_size is not None:
        overrides["batch_size"] = args.batch_size
    if args.pairs is not None:
        overrides["data"] = {"num_pairs": args.pairs}
    if args.out is not None and not str(args.out).endswith(".pt"):
        raise PcDrakeError(f"--out must name a .pt file (its manifest goes beside it as .json), got {args.out!r}")
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.threads is not None:
        overrides["threads"] = args.threads
    if args.early_stop is not None:
        overrides["early_stop_patience"] = args.early_stop
    for item in args.set or []:
        merge_settings(overrides, parse_setting(item))
    minutes, overrides, notes = resolve_budget(scene, args.method, overrides, minutes=args.minutes, steps=args.steps,
                                               resume=args.resume, warm=args.init is not None)
    for note in notes:
        print(note, flush=True)
    path, manifest = train(scene, args.method, minutes=minutes, steps=args.steps, resume=args.resume,
                           out=args.out, run_dir=args.run_dir, overrides=overrides, device=args.device,
                           sadf_speeds=args.sadf_speeds, sadf_waypoints=args.sadf_waypoints,
                           speeds=args.speeds, init=args.init)
    ev = manifest["evaluation"]
    print(f"wrote {path}: {manifest['training']['steps']} steps in {manifest['training']['wall_time_s'] / 60:.1f} min; "
          f"on {ev['pairs']} test pairs SR {ev['adaptive']['sr']:.1%} CSR {ev['adaptive']['csr']:.1%} "
          f"(without adaptive replanning SR {ev['no_adaptive']['sr']:.1%} CSR {ev['no_adaptive']['csr']:.1%})")
    t = manifest["training"]
    if t.get("final_speed_loss") is not None:
        verdict = "" if t["learned_beyond_trivial"] else " -- WARNING: barely better than a field that learned nothing"
        print(f"final speed loss {t['final_speed_loss']:.3f}, trivial field (speed 1 everywhere) "
              f"{t['trivial_speed_loss']:.3f}{verdict}")
    if t.get("probes"):
        stop = f"; stopped early at step {t['early_stopped_at']}" if t.get("early_stopped_at") is not None else ""
        print("training probe (plain descent, held-out pairs), SR by minute: "
              + " ".join(f"{p['time_s'] / 60:.0f}:{p['sr']:.0%}" for p in t["probes"]) + stop)
    return 0


def _roadmap_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene")
    p.add_argument("--nodes", type=_NON_NEGATIVE_INT, help="starting node count (default 1,000 per joint; doubles while that "
                   "merges components)")
    p.add_argument("--max-nodes", type=_COUNT, help="node cap of the doubling (default 24,000)")
    p.add_argument("--minutes", type=_POSITIVE, help="budget of the edge checks (default none); the edges left "
                   "unchecked are checked by the planner when a route first uses them")
    p.add_argument("--complete", action="store_true", help="check the edges that the existing roadmap file "
                   "(--out, default models/<scene>/roadmap.npz) left unchecked and drop those that collide, "
                   "instead of building a new one")
    p.add_argument("--out", help="roadmap file (default models/<scene>/roadmap.npz)")


@command("roadmap", arguments=_roadmap_arguments,
         help="build the scene's roadmap (the planner's roadmap tier; training builds it too)")
def _cmd_roadmap(args) -> int:
    from pc_drake.data.roadmap import RoadmapConfig, build_roadmap, complete_roadmap, load_roadmap, save_roadmap
    from pc_drake.paths import scene_models_dir

    scene = _scene(args)
    if args.nodes is not None and args.nodes < 2:
        raise ConfigurationError("--nodes must be at least 2")
    if args.out is not None and not str(args.out).endswith(".npz"):
        raise PcDrakeError(f"--out must name a .npz file, got {args.out!r}")
    target = Path(args.out) if args.out else scene_models_dir(scene) / "roadmap.npz"
    if args.complete:
        if args.nodes is not None or args.max_nodes is not None or args.minutes is not None:
            raise ConfigurationError("--complete checks an existing roadmap: --nodes, --max-nodes and --minutes do not apply")
        if not target.is_file():
            raise ConfigurationError(f"--complete: no roadmap at {target}; build one with `pc-drake roadmap {scene.name}`")
        roadmap = complete_roadmap(scene, load_roadmap(target, scene))
    else:
        config = RoadmapConfig(**({"nodes": args.nodes} if args.nodes else {}),
                               **({"max_nodes": args.max_nodes} if args.max_nodes else {}), minutes=args.minutes)
        roadmap = build_roadmap(scene, config)
    path = save_roadmap(roadmap, target)
    info = roadmap.info
    unchecked = f" ({info['unchecked_edges']} not checked yet: the planner checks them when used)" if info[
        "unchecked_edges"] else ""
    print(f"wrote {path}: {info['nodes']} nodes, {info['edges']} edges{unchecked}, {info['components']} components "
          f"(largest {100 * info['largest_component_share']:.1f} % of the nodes), {info['build_s']:.0f} s"
          + (f" (the unchecked edges: {info['completion_s']:.0f} s)" if args.complete and "completion_s" in info else ""))
    return 0


def _train_sadf_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene")
    p.add_argument("--configs", type=_COUNT, help="training configurations (default 12000)")
    p.add_argument("--steps", type=_COUNT)
    p.add_argument("--minutes", type=_POSITIVE)
    p.add_argument("--threads", type=_COUNT)
    p.add_argument("--seed", type=_NON_NEGATIVE_INT)
    p.add_argument("--out", help="model file (default models/<scene>/sadf.pt)")


@command("train-sadf", help="train the scene's shape-aware distance field (learned clearance)", arguments=_train_sadf_arguments)
def _cmd_train_sadf(args) -> int:
    from pc_drake.sadf.train import SADFTrainConfig, train_sadf

    scene = _scene(args)
    config = SADFTrainConfig()
    for key in ("configs", "steps", "minutes", "threads", "seed"):
        value = getattr(args, key)
        if value is not None:  # checked by argparse (pc_drake.settings)
            setattr(config, key, value)
    if args.out is not None and not str(args.out).endswith(".pt"):
        raise ConfigurationError(f"--out must name a .pt file, got {args.out!r}")
    path, manifest = train_sadf(scene, config, out=args.out)
    ev = manifest["evaluation"]
    print(f"wrote {path}: {manifest['training']['steps']} steps in {manifest['training']['wall_time_s'] / 60:.1f} min; "
          f"held-out MAE {ev['mae_all_m'] * 100:.2f} cm (near obstacles {ev['mae_near_m'] * 100:.2f} cm), "
          f"collision agreement at d_min {ev['collision_agreement_at_d_min']:.1%}")
    return 0


def _train_many_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenes", nargs="+", metavar="SCENE", help="built-in scene names or scene .yaml files")
    p.add_argument("--methods", nargs="+", default=["pc"], help="comma/space separated: pc ntfields pntfields (default pc)")
    p.add_argument("--ray", metavar="ADDRESS", default="local", help="local (default: this machine's cores), auto (the "
                   "cluster `ray start` runs here) or a head node's HOST:PORT")
    p.add_argument("--minutes", type=_POSITIVE, help="wall-clock budget of each task (as pc-drake train --minutes)")
    p.add_argument("--steps", type=_COUNT, help="optimizer steps of each task")
    p.add_argument("--threads", type=_COUNT, default=1, help="CPUs (torch threads) per task (default 1)")
    p.add_argument("--resume", action="store_true", help="continue each task from its run folder's checkpoint")
    p.add_argument("--init", metavar="MODEL.pt", help="warm start every task from this model (pc-drake train --init)")
    p.add_argument("--pairs", type=_COUNT, help="training pairs per task")
    p.add_argument("--seed", type=_NON_NEGATIVE_INT)
    p.add_argument("--speeds", choices=list(SPEED_SOURCES), default="exact")
    p.add_argument("--out-dir", help="models go to OUT_DIR/<scene>/<method>.pt (default: where pc-drake train puts them)")
    p.add_argument("--runs-dir", help="run folders (checkpoints) go to RUNS_DIR/<scene>/<method> (default: as pc-drake train)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a training setting for every task "
                   "(as pc-drake train --set)")


@command("train-many", help="train several scenes and methods as tasks of a Ray cluster", arguments=_train_many_arguments)
def _cmd_train_many(args) -> int:
    from pc_drake.cluster import connect
    from pc_drake.cluster.train_many import plan_tasks, train_many

    overrides = {}
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.pairs is not None:
        overrides["data"] = {"num_pairs": args.pairs}
    for item in args.set or []:
        merge_settings(overrides, parse_setting(item))
    methods = [m for m in ",".join(args.methods).replace(" ", ",").split(",") if m]
    bad = [m for m in methods if m not in TRAIN_METHODS]
    if bad or not methods:
        raise ConfigurationError(f"--methods: choose from {', '.join(TRAIN_METHODS)}, got {' '.join(args.methods)!r}")
    if args.init is not None:
        from pc_drake.model.io import load_time_field

        load_time_field(args.init)  # a bad file fails here, before any task starts
    options = {"minutes": args.minutes, "steps": args.steps, "overrides": overrides, "speeds": args.speeds}
    tasks, outcomes = plan_tasks(args.scenes, methods, out_dir=args.out_dir, runs_dir=args.runs_dir, options=options,
                                 options_for=task_budget(resume=args.resume, warm=args.init is not None))
    if tasks:
        with connect(args.ray) as ray:
            outcomes += train_many(ray, tasks, threads=args.threads, resume=args.resume, init=args.init)
    for o in outcomes:
        name = f"{o.task.scene if o.task else o.spec} {o.method}"
        if not o.ok:
            print(f"pc-drake train-many: error: {name}: {o.error}", file=sys.stderr)
            continue
        m, ev = o.manifest, o.manifest["evaluation"]
        print(f"{name}: wrote {o.task.out}: {m['training']['steps']} steps in "
              f"{m['training']['wall_time_s'] / 60:.1f} min, SR {ev['adaptive']['sr']:.1%} on {ev['pairs']} test pairs"
              + (f" (resumed, attempt {o.attempts})" if o.resumed else ""))
    return 0 if all(o.ok for o in outcomes) else 2
