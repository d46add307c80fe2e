"""Demo tours: a start and a sequence of goals per scene (a pick-and-place style visit of the
cabinet shelves for the UR5 scenes), stored in ``systems/tours/<scene>.yaml``.

``find_tour`` builds one from regions the end effector should visit: it samples free
configurations, keeps those whose end effector lies in each region, and picks for each
region the one with the most clearance that the shipped planner reaches from the previous
stop (plain descent, exact check). ``python -m pc_drake.execution.tours`` regenerates the
committed files.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from pc_drake.errors import SceneError
from pc_drake.files import write_text_atomic
from pc_drake.paths import SYSTEMS_DIR
from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from pc_drake.scene import Scene, list_scenes
from pc_drake.scene.viewer import end_effector_points


__all__ = ["Tour", "load_tour", "find_tour", "REGIONS", "tour_path"]

TOURS_DIR = SYSTEMS_DIR / "tours"


def _cabinet_regions(x_sign: float, x_centre: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """End-effector boxes inside a cabinet's compartments (world frame), name -> (lo, hi)."""
    x_lo, x_hi = sorted((x_centre - x_sign * 0.15, x_centre + x_sign * 0.08))
    return [
        ("middle shelf, left", np.array([x_lo, 0.06, 0.46]), np.array([x_hi, 0.38, 0.70])),
        ("lower shelf", np.array([x_lo, -0.38, 0.08]), np.array([x_hi, 0.38, 0.35])),
        ("middle shelf, right", np.array([x_lo, -0.38, 0.46]), np.array([x_hi, -0.06, 0.70])),
        ("top shelf", np.array([x_lo, -0.38, 0.80]), np.array([x_hi, 0.38, 1.05])),
    ]


REGIONS = {
    "ur5_single_cabinet": _cabinet_regions(+1.0, 0.45),
    "panda_cabinet": _cabinet_regions(+1.0, 0.55),
    "ur5_dual_cabinet": [(f"front cabinet, {n}", lo, hi) for n, lo, hi in _cabinet_regions(+1.0, 0.45)[:2]]
    + [(f"back cabinet, {n}", lo, hi) for n, lo, hi in _cabinet_regions(-1.0, -0.5)[:2]],
}
"""Scenes whose tours visit end-effector regions; the others get well-spread free goals."""


@dataclass
class Tour:
    scene: str
    q_start: np.ndarray
    goals: np.ndarray
    names: list = field(default_factory=list)
    description: str = ""


def tour_path(scene_name: str) -> Path:
    return TOURS_DIR / f"{scene_name}.yaml"


def load_tour(scene: Scene | str) -> Tour:
    """The committed tour of a scene (``Scene`` or name)."""
    name = scene if isinstance(scene, str) else scene.name
    path = tour_path(name)
    if not path.is_file():
        raise SceneError(f"scene {name!r} has no demo tour ({path}); pass --goal")
    data = yaml.safe_load(path.read_text())
    return Tour(scene=name, q_start=np.asarray(data["q_start"], dtype=float),
                goals=np.asarray([g["q"] for g in data["goals"]], dtype=float),
                names=[g["name"] for g in data["goals"]], description=data.get("description", ""))


def find_tour(scene: Scene, planner, *, samples: int = 30000, seed: int = 0, spread_goals: int = 3) -> Tour:
    """A tour the planner can drive (see module docs)."""
    rng = np.random.default_rng(seed)
    cands = scene.sample_free(samples, rng)
    clearance = scene.clearance(cands, influence=0.3).environment
    ee = end_effector_points(scene, cands).T if scene.end_effector else None
    order = np.argsort(-clearance)
    start = cands[order[0]]
    stops, names, prev = [], [], start
    if scene.name in REGIONS:
        targets = [(name, np.all((ee >= lo) & (ee <= hi), axis=1)) for name, lo, hi in REGIONS[scene.name]]
    else:  # spread: far from the previous stop in joint space
        targets = [(f"pose {k + 1}", None) for k in range(spread_goals)]
    for name, inside in targets:
        if inside is None:
            far = np.linalg.norm(scene.to_normalized(cands) - scene.to_normalized(prev), axis=1) > 0.5
            pool = np.nonzero(far & (clearance > 0.05))[0]
            pool = rng.permutation(pool)[:40]
        else:
            pool = np.nonzero(inside)[0]
            pool = pool[np.argsort(-clearance[pool])][:40]
        chosen = None
        for i in pool:
            if planner.plan(prev, cands[i]).success:
                chosen = cands[i]
                break
        if chosen is None:
            continue
        stops.append(chosen)
        names.append(name)
        prev = chosen
    if planner.plan(prev, start).success:
        stops.append(start)
        names.append("back to the start")
    if not stops:
        raise SceneError(f"no reachable tour found for scene {scene.name!r}")
    return Tour(scene.name, start, np.asarray(stops), names,
                description=f"found by pc_drake.execution.tours.find_tour(samples={samples}, seed={seed})")


def save_tour(tour: Tour) -> Path:
    path = tour_path(tour.scene)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {
        "description": tour.description,
        "q_start": [round(float(v), 6) for v in tour.q_start],
        "goals": [{"name": n, "q": [round(float(v), 6) for v in g]} for n, g in zip(tour.names, tour.goals)],
    }
    write_text_atomic(path, "# Generated by `python -m pc_drake.execution.tours`; demo start and goals.\n"
                    + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=None)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    for name in args.scenes or list_scenes("manipulator"):
        scene = Scene.load(name)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False))
        tour = find_tour(scene, planner, seed=args.seed)
        print(f"{name}: {len(tour.goals)} goals ({', '.join(tour.names)}) -> {save_tour(tour)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
