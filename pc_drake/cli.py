"""The ``pc-drake`` command line.

Every bad input ends in one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import re
import sys
from pathlib import Path
from typing import Callable

import numpy as np

from pc_drake.errors import ConfigurationError, PcDrakeError
from pc_drake.files import write_json_atomic, write_text_atomic
from pc_drake.settings import COUNT, NON_NEGATIVE_INT, POSITIVE, cli_type

_COUNT, _NON_NEGATIVE_INT, _POSITIVE = cli_type(COUNT), cli_type(NON_NEGATIVE_INT), cli_type(POSITIVE)

__all__ = ["main", "parse_vector", "COMMANDS"]

COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {}


def command(name: str):
    def register(fn):
        COMMANDS[name] = fn
        return fn

    return register


def parse_vector(tokens, name: str = "--q") -> np.ndarray:
    """``["0.1,0.2", "0.3"]`` or ``["0.1 0.2"]`` -> ``array([0.1, 0.2, 0.3])``."""
    if tokens is None:
        raise ConfigurationError(f"{name} is required")
    text = " ".join(tokens).replace(",", " ").split()
    try:
        return np.asarray([float(t) for t in text], dtype=float)
    except ValueError:
        raise ConfigurationError(f"{name}: expected numbers, got {' '.join(tokens)!r}") from None


def _quiet_drake() -> None:
    import pydrake.common  # noqa: F401  (installs the "drake" logger first)

    logging.getLogger("drake").setLevel(logging.WARNING)


def _scene(args):
    from pc_drake.scene import Scene

    return Scene.load(args.scene)


@command("scenes")
def _cmd_scenes(args) -> int:
    from pc_drake.scene import Scene, list_scenes

    rows = [Scene.load(name).summary() for name in list_scenes()]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    print(f"{'name':<{width}}  {'robot':<6} dof  description")
    for r in rows:
        print(f"{r['name']:<{width}}  {r['robot']:<6} {r['dof']:>3}  {r['description']}")
    return 0


@command("check")
def _cmd_check(args) -> int:
    from pc_drake.scene.margin import margin_guarantee
    from pc_drake.training.config import METHODS as TRAINING_METHODS, train_config_for

    scene = _scene(args)
    for method in TRAINING_METHODS:  # the scene file's training: section, as `train` would read it
        train_config_for(scene, method)
    q = scene.validate_q(parse_vector(args.q), name="--q")
    clear = scene.clearance(q)
    result = {
        "scene": scene.name,
        "q": q.tolist(),
        "free": bool(scene.is_free(q)),
        "in_contact": bool(clear.environment[0] < 0 or clear.self[0] < 0),
        "environment_clearance_m": float(clear.environment[0]),
        "self_clearance_m": float(clear.self[0]),
        "d_min_m": scene.d_min,
        "speed": float(scene.speed(q)[0]),
        "margin": margin_guarantee(scene).to_dict(),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        state = "free" if result["free"] else ("IN CONTACT" if result["in_contact"] else f"closer than d_min = {scene.d_min} m")
        print(f"{scene.name}: {state}; clearance to environment {result['environment_clearance_m']:.4f} m, "
              f"to itself {result['self_clearance_m']:.4f} m, speed S* = {result['speed']:.3f}")
    return 0


@command("view")
def _cmd_view(args) -> int:
    from pc_drake.scene.viewer import SceneViewer

    scene = _scene(args)
    q = scene.validate_q(parse_vector(args.q), name="--q") if args.q else np.clip(np.zeros(scene.dof), scene.q_min, scene.q_max)
    viewer = SceneViewer(scene)
    viewer.show(q)
    path = viewer.save_html(args.html)
    print(f"wrote {path} ({scene.name} at q = {np.round(q, 4).tolist()})")
    return 0


def parse_setting(item: str) -> dict:
    """``--set model.fourier_scale=6`` -> ``{"model": {"fourier_scale": "6"}}`` (values are coerced
    to the setting's type by the training config, which also rejects unknown names)."""
    key, sep, value = item.partition("=")
    names, value = [n.strip() for n in key.split(".")], value.strip()
    if not sep or not all(names) or not value:
        raise ConfigurationError(f"--set expects NAME=VALUE (dotted names for sections, e.g. model.width=128), got {item!r}")
    out: dict = {names[-1]: value}
    for name in reversed(names[:-1]):
        out = {name: out}
    return out


def merge_settings(into: dict, extra: dict) -> None:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            merge_settings(into[key], value)
        else:
            into[key] = value


DEFAULT_TRAIN_MINUTES = 15.0
"""`pc-drake train`'s budget when neither the command nor the scene file sets --minutes or --steps."""


@command("train")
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
    minutes = args.minutes
    from_file = set(scene.config.training) | set((scene.config.training.get("methods") or {}).get(args.method) or {})
    if minutes is None and args.steps is None and not args.resume and not {"minutes", "steps"} & (set(overrides) | from_file):
        from pc_drake.training.config import train_config_for

        train_config_for(scene, args.method, overrides)  # a bad setting is its one-line error before any note
        minutes = DEFAULT_TRAIN_MINUTES
        print(f"no --minutes or --steps: a {minutes:g}-minute budget for the roadmap and the fitting (data generation "
              "comes on top)", flush=True)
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


@command("plan")
def _cmd_plan(args) -> int:
    from pc_drake.planning.planner import Failure, PlannerConfig, TimeFieldPlanner

    scene = _scene(args)
    q_start = scene.validate_q(parse_vector(args.start, "--start"), name="--start")
    q_goal = scene.validate_q(parse_vector(args.goal, "--goal"), name="--goal")
    config = PlannerConfig.paper() if args.planner == "paper" else PlannerConfig()
    config.adaptive = not args.no_adaptive
    planner = TimeFieldPlanner.load(scene, args.method, path=args.model, config=config)
    result = planner.plan(q_start, q_goal)
    if result.failure in (Failure.START_IN_COLLISION, Failure.GOAL_IN_COLLISION):
        raise ConfigurationError(result.reason)
    if args.plot:
        from pc_drake.planning.plots import plot_time_field_slice

        plot_time_field_slice(planner, q_start, q_goal, args.plot, plan=result)
    if args.html:
        from pc_drake.scene.viewer import SceneViewer

        viewer = SceneViewer(scene)
        viewer.show(q_goal if result.success else q_start)
        if len(result.path) > 1 and scene.end_effector:
            viewer.draw_path(result.path, rgba=(0.1, 0.8, 0.2, 1) if result.success else (0.9, 0.2, 0.1, 1))
        if result.success:  # the robot moving along the plan, with ghosts at the start and the goal
            viewer.animate(result.path)
        viewer.save_html(args.html)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        state = "success" if result.success else f"FAILED ({result.reason})"
        source = {"": "", "straight": "; the straight segment is free"}.get(result.stage,
                                                                            f"; path from the {result.stage}")
        print(f"{scene.name}: {state}; {len(result.path)} waypoints, length {result.length:.3f} {scene.joint_units}, "
              f"{result.time_s * 1e3:.1f} ms, {result.iterations} iterations, adaptive replanning "
              f"{'used' if result.replanned else 'not needed'}{source}")
    return 0 if result.success else 1


@command("roadmap")
def _cmd_roadmap(args) -> int:
    from pc_drake.data.roadmap import RoadmapConfig, build_roadmap, save_roadmap
    from pc_drake.paths import scene_models_dir

    scene = _scene(args)
    if args.nodes is not None and args.nodes < 2:
        raise ConfigurationError("--nodes must be at least 2")
    if args.out is not None and not str(args.out).endswith(".npz"):
        raise PcDrakeError(f"--out must name a .npz file, got {args.out!r}")
    config = RoadmapConfig(**({"nodes": args.nodes} if args.nodes else {}),
                           **({"max_nodes": args.max_nodes} if args.max_nodes else {}), minutes=args.minutes)
    roadmap = build_roadmap(scene, config)
    path = save_roadmap(roadmap, args.out or scene_models_dir(scene) / "roadmap.npz")
    info = roadmap.info
    unchecked = f" ({info['unchecked_edges']} not checked yet: the planner checks them when used)" if info[
        "unchecked_edges"] else ""
    print(f"wrote {path}: {info['nodes']} nodes, {info['edges']} edges{unchecked}, {info['components']} components "
          f"(largest {100 * info['largest_component_share']:.1f} % of the nodes), {info['build_s']:.0f} s")
    return 0


@command("cell")
def _cmd_cell(args) -> int:
    from pc_drake.scene.cells import generate_cell

    cell = generate_cell(args.seed, args.out)
    kinds = ", ".join(p["kind"] for p in cell.parts)
    print(f"wrote {cell.scene_file} ({kinds}), its obstacles {cell.sdf_file.name} and {cell.tasks_file.name}: "
          f"{len(cell.targets)} reach poses, the home pose and the task queries between them "
          f"(train it: pc-drake train {cell.scene_file})")
    return 0


@command("train-sadf")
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


@command("demo")
def _cmd_demo(args) -> int:
    from pc_drake.execution.demo import run_demo
    from pc_drake.scene import Scene

    scene = Scene.load(args.scene)
    goals = None
    if args.goal:
        goals = [scene.validate_q(parse_vector(g, "--goal"), name="--goal") for g in args.goal]
    q_start = scene.validate_q(parse_vector(args.start, "--start"), name="--start") if args.start else None
    if q_start is not None and not scene.is_free(q_start):
        raise ConfigurationError("--start is in collision")
    for k, g in enumerate(goals or []):
        if not scene.is_free(g):
            raise ConfigurationError(f"--goal {k + 1} is in collision")
    meshcat = None
    if args.live:
        from pc_drake.scene.viewer import make_meshcat

        meshcat = make_meshcat()
        print(f"meshcat: {meshcat.web_url()}", flush=True)
    result = run_demo(scene, goals=goals, q_start=q_start, html=args.html, meshcat=meshcat, method=args.method,
                      model=args.model)
    if args.json:
        print(json.dumps({**result.report.to_dict(), "html": str(result.html) if result.html else None,
                          "total_time_s": result.total_time_s}, indent=2))
    else:
        print(f"{scene.name}: {result.summary()}")
    if args.live:
        import time

        print("serving meshcat (the recording plays there); Ctrl-C to stop", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0 if result.report.success else 1


@command("bench")
def _cmd_bench(args) -> int:
    from pc_drake.benchmark import METHODS, plot_results, run_benchmark, to_markdown

    import torch

    torch.set_num_threads(args.threads)
    methods = [m for m in ",".join(args.methods).replace(" ", ",").split(",") if m] if args.methods else list(METHODS)
    label = Path(args.scene).stem
    run_dir = args.run_dir or (f"runs/bench/{label}-tasks-{Path(args.tasks).stem}-t{args.time_limit:g}" if args.tasks
                               else f"runs/bench/{label}-n{args.pairs}-s{args.seed}-t{args.time_limit:g}")
    options = dict(pairs=args.pairs, seed=args.seed, time_limit=args.time_limit, run_dir=run_dir, first=args.first,
                   reuse=args.reuse, tasks=args.tasks)
    if args.ray is None:
        if args.workers is not None:
            raise ConfigurationError("--workers goes with --ray")
        result = run_benchmark(args.scene, methods, **options)
    else:
        from pc_drake.cluster import connect
        from pc_drake.cluster.bench import ray_planners

        with connect(args.ray) as ray:
            result = run_benchmark(args.scene, methods, planners=ray_planners(ray, workers=args.workers,
                                                                              threads=args.threads), **options)
    if args.json:
        write_json_atomic(args.json, result, indent=1)
    text = to_markdown(result)
    if args.markdown:
        write_text_atomic(args.markdown, text)
    if args.plot:
        plot_results(result, args.plot)
    print(text)
    return 0


def _names(items: list[str] | None) -> list[str] | None:
    """``["a,b", "c"]`` -> ``["a", "b", "c"]``; None stays None."""
    return [x for x in ",".join(items).replace(" ", ",").split(",") if x] if items else None


@command("bench-suite")
def _cmd_bench_suite(args) -> int:
    from pc_drake.benchmark.suites import SUITES_FILE, load_suites, run_suite

    import torch

    suites = load_suites(args.file or SUITES_FILE)
    if args.list or not args.name:
        for suite in suites.values():
            print(f"{suite.name}: {suite.description} ({len(suite.scenes)} scenes, {len(suite.methods)} methods, "
                  f"{suite.pairs} pairs, seed {suite.seed}, {suite.time_limit:g} s)")
        return 0
    if args.name not in suites:
        raise ConfigurationError(f"unknown suite {args.name!r}; suites: {', '.join(suites)}")
    torch.set_num_threads(args.threads)
    for path in run_suite(suites[args.name], scenes=_names(args.scenes), methods=_names(args.methods)):
        print(f"wrote {path} (.md, .png)")
    return 0


@command("train-many")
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
    tasks, outcomes = plan_tasks(args.scenes, methods, out_dir=args.out_dir, runs_dir=args.runs_dir, options=options)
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


TRAIN_METHODS = ("pc", "ntfields", "pntfields")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pc-drake", description="PC-Planner neural motion planning on Drake")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("scenes", help="list the built-in scenes")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("check", help="collision status and exact clearance of one configuration")
    p.add_argument("scene", help="built-in scene name or path to a scene .yaml")
    p.add_argument("--q", nargs="+", required=True, help="joint positions (rad), space- or comma-separated")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("view", help="write a self-contained meshcat HTML page of the scene")
    p.add_argument("scene")
    p.add_argument("--q", nargs="+", help="joint positions (rad); default: zero clipped to the box")
    p.add_argument("--html", required=True, help="output HTML file")

    p = sub.add_parser("train", help="train a time field (pc, ntfields or pntfields)")
    p.add_argument("scene")
    p.add_argument("--method", default="pc", choices=["pc", "ntfields", "pntfields"])
    p.add_argument("--minutes", type=_POSITIVE, help="wall-clock budget of the roadmap and the fitting (data "
                   "generation comes on top; default 15 unless --steps is given or the run resumes); with --resume the "
                   "total, the time already trained included")
    p.add_argument("--steps", type=_COUNT, help="optimizer steps (upper bound with --minutes)")
    p.add_argument("--init", metavar="MODEL.pt", help="warm start: begin from this model of the same robot and "
                   "network (for a scene whose obstacles changed)")
    p.add_argument("--resume", action="store_true", help="continue from the run's last checkpoint (a checkpoint "
                   "is written every 2 minutes, and at least ten times within a --minutes budget)")
    p.add_argument("--early-stop", type=_COUNT, metavar="N", help="stop once N probes in a row (one a minute, "
                   "the plain descent on 50 held-out pairs) have not raised the best SR by a point")
    p.add_argument("--batch-size", type=_COUNT)
    p.add_argument("--pairs", type=_COUNT, help="number of training pairs")
    p.add_argument("--seed", type=_NON_NEGATIVE_INT)
    p.add_argument("--out", help="model file (default models/<scene>/<method>.pt: in this repository for a built-in "
                   "scene, beside the scene file for yours)")
    p.add_argument("--run-dir", help="checkpoint folder (default runs/<scene>/<method>, beside the scene file for yours)")
    p.add_argument("--device", help="torch device (default: cuda when present, else cpu)")
    p.add_argument("--threads", type=_COUNT, help="CPU threads for torch (default 2)")
    p.add_argument("--speeds", choices=["exact", "points", "sadf"], default="exact",
                   help="distance behind the training speeds: Drake's exact clearance (default), the "
                        "environment's exact distance at 32 surface points per link, or the learned SADF")
    p.add_argument("--sadf-speeds", action="store_true", help="same as --speeds sadf (models/<scene>/sadf.pt)")
    p.add_argument("--sadf-waypoints", action="store_true", help="check constraint waypoints with the SADF")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a training setting (repeatable; dotted for sections: model.fourier_scale=6, "
                        "data.num_pairs=200000, lambda_m=0.1); the manifest records every setting")

    p = sub.add_parser("cell", help="write a random UR5 work cell (scene file, obstacles, task queries) for testing")
    p.add_argument("seed", type=_NON_NEGATIVE_INT, help="the cell's seed (the same seed, the same cell)")
    p.add_argument("--out", default=".", help="folder for cell_<seed>.yaml, .sdf and _tasks.json (default: here)")

    p = sub.add_parser("roadmap", help="build the scene's roadmap (the planner's roadmap tier; training builds it too)")
    p.add_argument("scene")
    p.add_argument("--nodes", type=_NON_NEGATIVE_INT, help="starting node count (default 1,000 per joint; doubles while that "
                   "merges components)")
    p.add_argument("--max-nodes", type=_COUNT, help="node cap of the doubling (default 24,000)")
    p.add_argument("--minutes", type=_POSITIVE, help="budget of the edge checks (default none); the edges left "
                   "unchecked are checked by the planner when a route first uses them")
    p.add_argument("--out", help="roadmap file (default models/<scene>/roadmap.npz)")

    p = sub.add_parser("plan", help="plan one query with a trained time field")
    p.add_argument("scene")
    p.add_argument("--start", nargs="+", required=True)
    p.add_argument("--goal", nargs="+", required=True)
    p.add_argument("--method", default="pc")
    p.add_argument("--model", help="model file (default models/<scene>/<method>.pt: the shipped one, or beside your scene file)")
    p.add_argument("--no-adaptive", action="store_true", help="plain bidirectional descent only")
    p.add_argument("--planner", choices=["default", "paper"], default="default",
                   help="default: straight segment, descent, adaptive rounds, roadmap route; paper: descent and the "
                        "paper's three adaptive rounds only")
    p.add_argument("--plot", help="PNG of the time field on a slice through the start, with the path")
    p.add_argument("--html", help="meshcat HTML page with the end-effector path")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("train-sadf", help="train the scene's shape-aware distance field (learned clearance)")
    p.add_argument("scene")
    p.add_argument("--configs", type=_COUNT, help="training configurations (default 12000)")
    p.add_argument("--steps", type=_COUNT)
    p.add_argument("--minutes", type=_POSITIVE)
    p.add_argument("--threads", type=_COUNT)
    p.add_argument("--seed", type=_NON_NEGATIVE_INT)
    p.add_argument("--out", help="model file (default models/<scene>/sadf.pt)")

    p = sub.add_parser("demo", help="plan, time, simulate and record a tour of goals (shipped model)")
    p.add_argument("scene", nargs="?", default="ur5_single_cabinet")
    p.add_argument("--goal", nargs="+", action="append",
                   help="a goal (rad); repeat for a sequence; default the scene's tour (systems/tours)")
    p.add_argument("--start", nargs="+", help="initial configuration (rad); default the tour's start")
    p.add_argument("--html", help="write the recorded animation as a self-contained HTML file")
    p.add_argument("--live", action="store_true", help="also serve meshcat live until Ctrl-C")
    p.add_argument("--method", default="pc")
    p.add_argument("--model", help="model file (default models/<scene>/<method>.pt: the shipped one, or beside your scene file)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("bench", help="compare planners on the same pairs (exact Drake verdicts)")
    p.add_argument("scene")
    p.add_argument("--methods", nargs="+", help="comma/space separated, default all: rrt_star rrt_connect "
                   "lazy_prm_star fmm ntfields pntfields pc_noadapt pc")
    p.add_argument("--pairs", type=_COUNT, default=100)
    p.add_argument("--seed", type=_NON_NEGATIVE_INT, default=12345)
    p.add_argument("--tasks", metavar="TASKS.json", help="plan these task queries (pc-drake cell's cell_<seed>_tasks.json) "
                   "instead of random pairs (--pairs and --seed then unused)")
    p.add_argument("--time-limit", type=_POSITIVE, default=5.0, help="seconds per query for the sampling planners")
    p.add_argument("--first", type=_COUNT, help="plan only the first K of the --pairs pairs (for slow methods: "
                   "RRT* spends its whole time limit on every query)")
    p.add_argument("--reuse", metavar="TABLE.json", help="carry the other methods over from an earlier --json result "
                   "of the same scene, pairs, seed and time limit (add or rerun one method alone)")
    p.add_argument("--run-dir", help="where per-method records go (resume/merge); default "
                   "runs/bench/<scene>-n<pairs>-s<seed>-t<limit>")
    p.add_argument("--threads", type=_COUNT, default=1, help="torch threads of the neural planners (default 1, so "
                   "that two benchmark processes can share two cores)")
    p.add_argument("--json")
    p.add_argument("--markdown")
    p.add_argument("--plot")
    p.add_argument("--ray", metavar="ADDRESS", help="shard the queries across a Ray cluster: local (this machine's "
                   "cores), auto (the cluster `ray start` runs here) or a head node's HOST:PORT")
    p.add_argument("--workers", type=_COUNT, help="with --ray: planner workers (default the cluster's CPUs / --threads)")

    p = sub.add_parser("bench-suite", help="run a declared benchmark suite (benchmarks/suites.yaml), resumable")
    p.add_argument("name", nargs="?", help="the suite (see --list)")
    p.add_argument("--list", action="store_true", help="list the suites")
    p.add_argument("--scenes", nargs="+", help="only these of the suite's scenes")
    p.add_argument("--methods", nargs="+", help="only these of the suite's methods (the table's others are carried over "
                   "from the table already written)")
    p.add_argument("--threads", type=_COUNT, default=1, help="torch threads of the neural planners (default 1)")
    p.add_argument("--file", help="another suites file (default benchmarks/suites.yaml)")

    p = sub.add_parser("train-many", help="train several scenes and methods as tasks of a Ray cluster")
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
    p.add_argument("--speeds", choices=["exact", "points", "sadf"], default="exact")
    p.add_argument("--out-dir", help="models go to OUT_DIR/<scene>/<method>.pt (default: where pc-drake train puts them)")
    p.add_argument("--runs-dir", help="run folders (checkpoints) go to RUNS_DIR/<scene>/<method> (default: as pc-drake train)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a training setting for every task "
                   "(as pc-drake train --set)")

    for register in _EXTRA_PARSERS:
        register(sub)
    return parser


# Later stages (training, planning, benchmarks) add their sub-commands here.
_EXTRA_PARSERS: list[Callable] = []


def main(argv: list[str] | None = None) -> int:
    _quiet_drake()
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # "-0.1,0.2" would read as an option: a leading space keeps it a value (parse_vector strips it)
    argv = [" " + a if re.match(r"^-(\.?\d|inf|infinity|nan)", a, re.I) else a for a in argv]
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except PcDrakeError as exc:
        print(f"pc-drake {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable output, missing folder, ...
        print(f"pc-drake {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
