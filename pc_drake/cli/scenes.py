"""Scene commands: ``scenes``, ``check``, ``view``, ``cell``."""

from __future__ import annotations

import argparse
import json

import numpy as np

from pc_drake.cli.common import (_COUNT, _NON_NEGATIVE_INT, _scene, command, parse_vector)


def _scenes_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true")


@command("scenes", help="list the built-in scenes", arguments=_scenes_arguments)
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


def _check_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="built-in scene name or path to a scene .yaml")
    p.add_argument("--q", nargs="+", required=True, help="joint positions (rad), space- or comma-separated")
    p.add_argument("--json", action="store_true")


@command("check", help="collision status and exact clearance of one configuration", arguments=_check_arguments)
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


def _view_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene")
    p.add_argument("--q", nargs="+", help="joint positions (rad); default: zero clipped to the box")
    p.add_argument("--html", required=True, help="output HTML file")


@command("view", help="write a self-contained meshcat HTML page of the scene", arguments=_view_arguments)
def _cmd_view(args) -> int:
    from pc_drake.scene.viewer import SceneViewer

    scene = _scene(args)
    q = scene.validate_q(parse_vector(args.q), name="--q") if args.q else np.clip(np.zeros(scene.dof), scene.q_min, scene.q_max)
    viewer = SceneViewer(scene)
    viewer.show(q)
    path = viewer.save_html(args.html)
    print(f"wrote {path} ({scene.name} at q = {np.round(q, 4).tolist()})")
    return 0


def _cell_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("seed", type=_NON_NEGATIVE_INT, help="the cell's seed (the same seed, the same cell)")
    p.add_argument("--out", default=".", help="folder for cell_<seed>.yaml, .sdf and _tasks.json (default: here)")
    p.add_argument("--poses", type=_COUNT, default=1,
                   help="reach poses per target, each from its own IK guesses (default 1; more: more task queries)")


@command("cell", help="write a random UR5 work cell (scene file, obstacles, task queries) for testing", arguments=_cell_arguments)
def _cmd_cell(args) -> int:
    from pc_drake.scene.cells import CellConfig, generate_cell

    cell = generate_cell(args.seed, args.out, CellConfig(poses_per_target=args.poses))
    kinds = ", ".join(p["kind"] for p in cell.parts)
    print(f"wrote {cell.scene_file} ({kinds}), its obstacles {cell.sdf_file.name} and {cell.tasks_file.name}: "
          f"{len(cell.targets)} reach poses, the home pose and the task queries between them "
          f"(train it: pc-drake train {cell.scene_file})")
    return 0
