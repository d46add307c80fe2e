"""The ``pc-drake`` command line.

Every bad input ends in one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from typing import Callable

import numpy as np

from pc_drake.errors import ConfigurationError, PcDrakeError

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
    scene = _scene(args)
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

    for register in _EXTRA_PARSERS:
        register(sub)
    return parser


# Later stages (training, planning, benchmarks) add their sub-commands here.
_EXTRA_PARSERS: list[Callable] = []


def main(argv: list[str] | None = None) -> int:
    _quiet_drake()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except PcDrakeError as exc:
        print(f"pc-drake {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
