"""Random work cells for testing the own-scene path: a UR5 on a pedestal among shelves, a table, a
cage, boxes and cylinders, seeded, with the task queries a user would make.

``generate_cell(seed, folder)`` writes ``cell_<seed>.yaml`` (a scene file), ``cell_<seed>.sdf`` (its
obstacles) and ``cell_<seed>_tasks.json``: a free home pose, reach poses inside the shelves'
compartments, the cage and above the table (inverse kinematics of the tool flange on target
points, kept only where the exact checker finds them free and inside the planning box), and the
task queries: home to every reach pose and back, and between reach poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pc_drake.errors import PcDrakeError, SceneError
from pc_drake.files import read_json_object, write_json_atomic, write_text_atomic
from pc_drake.scene import Scene


__all__ = ["CellConfig", "Cell", "generate_cell", "cell_sdf", "reach_poses", "load_tasks"]

UR5_URDF = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
UR5_SRDF = "package://example-robot-data/robots/ur_description/srdf/ur5.srdf"
HOME = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
"""The UR5's home pose: upper arm up, forearm forward, tool down."""
_GAP = 0.12
"""The robot's base sits this far above the pedestal's top (as ur5_single_cabinet above its floor):
right on it, the shoulder would stay a constant few cm from it and cap every clearance below d_max."""


@dataclass
class CellConfig:
    """What a random cell may hold (lengths in metres)."""

    pedestal_height: tuple[float, float] = (0.5, 0.95)
    """Height of the robot's base above the floor."""
    shelves: tuple[int, int] = (1, 2)
    """Bookshelves (sides, back, 2-4 boards) facing the robot."""
    tables: tuple[int, int] = (0, 1)
    cages: tuple[int, int] = (0, 1)
    """Cages of four bars and a top frame, open to the robot's side."""
    boxes: tuple[int, int] = (0, 3)
    cylinders: tuple[int, int] = (0, 3)
    reach: float = 0.8
    """Targets farther than this from the shoulder are not tried (the UR5 reaches about 0.85 m)."""
    ik_tries: int = 40
    """Random initial guesses per target."""
    max_targets: int = 8
    poses_per_target: int = 1
    """Reach poses per target (each from its own IK guesses): more task queries per cell."""
    d_min: float = 0.01
    d_max: float = 0.1


@dataclass
class Cell:
    """A generated cell: its files and what it holds."""

    scene_file: Path
    sdf_file: Path
    tasks_file: Path
    parts: list[dict] = field(default_factory=list)
    targets: list[dict] = field(default_factory=list)


def _box(name: str, center, size, yaw: float = 0.0) -> str:
    pose = f"{center[0]:.4f} {center[1]:.4f} {center[2]:.4f} 0 0 {yaw:.4f}"
    geometry = f"<box><size>{size[0]:.4f} {size[1]:.4f} {size[2]:.4f}</size></box>"
    return _element(name, pose, geometry)


def _cylinder(name: str, center, radius: float, length: float) -> str:
    pose = f"{center[0]:.4f} {center[1]:.4f} {center[2]:.4f} 0 0 0"
    return _element(name, pose, f"<cylinder><radius>{radius:.4f}</radius><length>{length:.4f}</length></cylinder>")


def _element(name: str, pose: str, geometry: str) -> str:
    return (f'      <collision name="{name}"><pose>{pose}</pose><geometry>{geometry}</geometry></collision>\n'
            f'      <visual name="{name}_visual"><pose>{pose}</pose><geometry>{geometry}</geometry>'
            "<material><diffuse>0.6 0.5 0.4 1</diffuse></material></visual>\n")


def _local(origin, yaw: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """A point given in a frame at ``origin`` turned by ``yaw`` about z, in the world."""
    c, s = math.cos(yaw), math.sin(yaw)
    return origin[0] + c * x - s * y, origin[1] + s * x + c * y, z


def cell_sdf(seed: int, config: CellConfig | None = None) -> tuple[str, list[dict], list[dict], float]:
    """The SDF text of a random cell, its parts, its target points and the robot's base height."""
    config = config or CellConfig()
    rng = np.random.default_rng([seed, 77])
    base_z = float(rng.uniform(*config.pedestal_height))
    elements = [_cylinder("pedestal", (0.0, 0.0, (base_z - _GAP) / 2), 0.12, base_z - _GAP)]
    parts = [{"kind": "pedestal", "height": base_z}]
    targets: list[dict] = []
    sectors = list(rng.permutation(6))  # 60-degree sectors, one per large part

    def next_yaw() -> float:
        return float((sectors.pop() + rng.uniform(0.2, 0.8)) * math.pi / 3)

    for i in range(int(rng.integers(config.shelves[0], config.shelves[1] + 1))):
        yaw, dist = next_yaw(), float(rng.uniform(0.5, 0.7))
        width, depth, height = float(rng.uniform(0.6, 0.9)), 0.3, float(rng.uniform(1.2, 1.8))
        origin = (dist * math.cos(yaw), dist * math.sin(yaw))  # the middle of its front
        boards = np.sort(rng.uniform(0.15, height - 0.25, size=int(rng.integers(2, 5))))
        boards = boards[np.concatenate([[True], np.diff(boards) > 0.25])]  # boards at least 25 cm apart
        name = f"shelf{i}"
        elements.append(_box(f"{name}_back", _local(origin, yaw, depth, 0.0, height / 2), (0.02, width, height), yaw))
        for side, y in (("left", width / 2), ("right", -width / 2)):
            elements.append(_box(f"{name}_{side}", _local(origin, yaw, depth / 2, y, height / 2),
                                 (depth, 0.02, height), yaw))
        levels = [0.0, *boards.tolist(), height]
        for k, z in enumerate(levels[1:], 1):
            elements.append(_box(f"{name}_board{k}", _local(origin, yaw, depth / 2, 0.0, z), (depth, width, 0.02), yaw))
        for k in range(len(levels) - 1):  # a target in each compartment, a third of the way in
            z = 0.5 * (levels[k] + levels[k + 1])
            targets.append({"name": f"{name}_compartment{k}", "point": list(_local(origin, yaw, depth / 3, 0.0, z))})
        parts.append({"kind": "shelf", "yaw": yaw, "distance": dist, "width": width, "height": height,
                      "boards": boards.tolist()})
    for i in range(int(rng.integers(config.tables[0], config.tables[1] + 1))):
        yaw, dist = next_yaw(), float(rng.uniform(0.45, 0.65))
        top_z, size = float(rng.uniform(0.4, base_z + 0.1)), (float(rng.uniform(0.5, 0.8)), float(rng.uniform(0.5, 0.9)))
        origin = (dist * math.cos(yaw), dist * math.sin(yaw))
        name = f"table{i}"
        elements.append(_box(f"{name}_top", _local(origin, yaw, size[0] / 2, 0.0, top_z), (size[0], size[1], 0.03), yaw))
        for k, (lx, ly) in enumerate(((0.05, 0.4), (0.95, 0.4), (0.05, -0.4), (0.95, -0.4))):
            elements.append(_box(f"{name}_leg{k}", _local(origin, yaw, lx * size[0], ly * size[1], top_z / 2),
                                 (0.04, 0.04, top_z), yaw))
        targets.append({"name": f"{name}_above", "point": list(_local(origin, yaw, size[0] / 3, 0.0, top_z + 0.15))})
        parts.append({"kind": "table", "yaw": yaw, "distance": dist, "height": top_z})
    for i in range(int(rng.integers(config.cages[0], config.cages[1] + 1))):
        yaw, dist = next_yaw(), float(rng.uniform(0.45, 0.6))
        side, bottom = float(rng.uniform(0.35, 0.5)), float(rng.uniform(max(0.0, base_z - 0.4), base_z))
        height = float(rng.uniform(0.4, 0.6))
        origin = (dist * math.cos(yaw), dist * math.sin(yaw))
        name = f"cage{i}"
        for k, (lx, ly) in enumerate(((0.0, 0.5), (1.0, 0.5), (0.0, -0.5), (1.0, -0.5))):
            elements.append(_box(f"{name}_bar{k}", _local(origin, yaw, lx * side, ly * side, bottom + height / 2),
                                 (0.03, 0.03, height), yaw))
        for k, (lx, ly, sx, sy) in enumerate(((0.5, 0.5, 1.0, 0.0), (0.5, -0.5, 1.0, 0.0), (1.0, 0.0, 0.0, 1.0))):
            elements.append(_box(f"{name}_rail{k}", _local(origin, yaw, lx * side, ly * side, bottom + height),
                                 (max(0.03, sx * side), max(0.03, sy * side), 0.03), yaw))
        elements.append(_box(f"{name}_floor", _local(origin, yaw, side / 2, 0.0, bottom), (side, side, 0.02), yaw))
        targets.append({"name": f"{name}_inside", "point": list(_local(origin, yaw, side / 2, 0.0, bottom + height / 2))})
        parts.append({"kind": "cage", "yaw": yaw, "distance": dist, "bottom": bottom, "height": height})
    for kind, count in (("box", config.boxes), ("cylinder", config.cylinders)):
        for i in range(int(rng.integers(count[0], count[1] + 1))):
            yaw, dist = float(rng.uniform(0, 2 * math.pi)), float(rng.uniform(0.4, 0.9))
            center = (dist * math.cos(yaw), dist * math.sin(yaw), float(rng.uniform(0.1, base_z + 0.7)))
            if kind == "box":
                size = tuple(float(v) for v in rng.uniform(0.05, 0.2, size=3))
                elements.append(_box(f"box{i}", center, size, float(rng.uniform(0, math.pi))))
            else:
                elements.append(_cylinder(f"cylinder{i}", center, float(rng.uniform(0.02, 0.06)),
                                          float(rng.uniform(0.1, 0.4))))
            parts.append({"kind": kind, "center": list(center)})
    shoulder = np.array([0.0, 0.0, base_z + 0.09])
    targets = [t for t in targets if np.linalg.norm(np.array(t["point"]) - shoulder) <= config.reach]
    text = ('<?xml version="1.0"?>\n<!-- A random work cell generated by pc_drake.scene.cells (seed '
            f'{seed}). -->\n<sdf version="1.9">\n  <model name="cell">\n    <link name="base">\n'
            + "".join(elements) + "    </link>\n  </model>\n</sdf>\n")
    return text, parts, targets, base_z


def _scene_text(seed: int, base_z: float, config: CellConfig) -> str:
    return f"""description: random UR5 cell {seed} (pc_drake.scene.cells), base {base_z:.2f} m above the floor
package_paths: {{cell_{seed}: .}}
robot:
  model_instance: ur5
  srdf: {UR5_SRDF}
  end_effector: tool0
planning:
  q_min: [-3.14159, -3.14159, -3.14159, -3.14159, -3.14159, -3.14159]
  q_max: [3.14159, 3.14159, 3.14159, 3.14159, 3.14159, 3.14159]
  d_min: {config.d_min}
  d_max: {config.d_max}
  path_resolution: 0.01
directives:
  - add_model:
      name: ur5
      file: {UR5_URDF}
  - add_weld:
      parent: world
      child: ur5::base_link
      X_PC:
        translation: [0.0, 0.0, {base_z:.4f}]
  - add_model:
      name: cell
      file: package://cell_{seed}/cell_{seed}.sdf
  - add_weld:
      parent: world
      child: cell::base
"""


def reach_poses(scene: Scene, targets: list[dict], rng: np.random.Generator, *, tries: int = 40,
                tolerance: float = 0.01, frame: str = "tool0") -> list[dict]:
    """For each target point, a free configuration inside the planning box whose ``frame`` lies
    within ``tolerance`` of it (inverse kinematics from random initial guesses); targets that no
    guess reaches are left out."""
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    plant = scene.plant
    tool = plant.GetFrameByName(frame, scene.robot_instance)
    out = []
    for target in targets:
        point = np.asarray(target["point"], dtype=float)
        for _ in range(tries):
            ik = InverseKinematics(plant, with_joint_limits=True)
            ik.AddPositionConstraint(tool, np.zeros(3), plant.world_frame(), point - tolerance, point + tolerance)
            guess = rng.uniform(scene.q_min, scene.q_max)
            ik.prog().SetInitialGuess(ik.q(), guess)
            result = Solve(ik.prog())
            if not result.is_success():
                continue
            q = np.asarray(result.GetSolution(ik.q()), dtype=float)
            # a revolute joint turned by 2 pi is the same pose: wrap into a box that spans 2 pi
            spans = np.isclose(scene.q_max - scene.q_min, 2 * np.pi, atol=1e-4)
            q = np.where(spans, scene.q_min + np.mod(q - scene.q_min, 2 * np.pi), q)
            if np.all(q >= scene.q_min) and np.all(q <= scene.q_max) and bool(scene.is_free(q[None])[0]):
                out.append({**target, "q": q.tolist()})
                break
    return out


def _home(scene: Scene, rng: np.random.Generator) -> np.ndarray:
    """The UR5's home pose, or the nearest free configuration found around it."""
    home = np.array(HOME)
    if bool(scene.is_free(home[None])[0]):
        return home
    for scale in (0.1, 0.2, 0.4, 0.8):
        cand = np.clip(home + scale * rng.normal(size=(200, scene.dof)), scene.q_min, scene.q_max)
        free = np.nonzero(scene.is_free(cand))[0]
        if len(free):
            return cand[free[np.argmin(np.linalg.norm(cand[free] - home, axis=1))]]
    raise SceneError("no free configuration near the home pose")


def generate_cell(seed: int, folder: str | Path, config: CellConfig | None = None) -> Cell:
    """Write a random cell's scene file, obstacles and task queries into ``folder``."""

    config = config or CellConfig()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    text, parts, targets, base_z = cell_sdf(seed, config)
    sdf_file = write_text_atomic(folder / f"cell_{seed}.sdf", text)
    scene_file = write_text_atomic(folder / f"cell_{seed}.yaml", _scene_text(seed, base_z, config))
    scene = Scene.load(scene_file)
    rng = np.random.default_rng([seed, 78])
    home = _home(scene, rng)
    reached = reach_poses(scene, targets[: config.max_targets], rng, tries=config.ik_tries)
    for k in range(1, config.poses_per_target):  # further poses of the same targets, named #1, #2, ...
        more = reach_poses(scene, targets[: config.max_targets], rng, tries=config.ik_tries)
        reached += [{**t, "name": f"{t['name']}#{k}"} for t in more]
    queries = []
    for t in reached:
        queries.append({"name": f"home->{t['name']}", "start": home.tolist(), "goal": t["q"]})
        queries.append({"name": f"{t['name']}->home", "start": t["q"], "goal": home.tolist()})
    for a, b in zip(reached, reached[1:] + reached[:1]):
        if a is not b:
            queries.append({"name": f"{a['name']}->{b['name']}", "start": a["q"], "goal": b["q"]})
    tasks = {"scene": scene.name, "scene_hash": scene.hash, "seed": seed, "home": home.tolist(),
             "targets": reached, "targets_tried": len(targets[: config.max_targets]), "queries": queries,
             "parts": parts}
    tasks_file = write_json_atomic(folder / f"cell_{seed}_tasks.json", tasks, indent=1)
    return Cell(scene_file, sdf_file, tasks_file, parts, reached)


def load_tasks(path: str | Path, scene) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Task queries of a tasks file written for ``scene``: names, starts and goals ``(N, dof)``."""

    data = read_json_object(Path(path), SceneError, "tasks file")
    if data.get("scene_hash") != scene.hash:
        raise SceneError(f"{path}: task queries written for another scene or scene version "
                         f"(hash {data.get('scene_hash')} != {scene.hash})")
    queries = data.get("queries") or []
    try:
        names = [str(q["name"]) for q in queries]
        starts = np.array([q["start"] for q in queries], dtype=float).reshape(len(queries), scene.dof)
        goals = np.array([q["goal"] for q in queries], dtype=float).reshape(len(queries), scene.dof)
    except (KeyError, TypeError, ValueError):
        raise SceneError(f"{path}: every task query needs a name, a start and a goal of {scene.dof} numbers") from None
    for name, qs, qg in zip(names, starts, goals):
        try:
            scene.validate_q(qs, name=f"task {name!r} start")
            scene.validate_q(qg, name=f"task {name!r} goal")
        except PcDrakeError as exc:
            raise SceneError(f"{path}: {exc}") from None
    return names, starts, goals
