"""The scene: one robot in one environment, with Drake as the single source of truth.

``Scene.load(name_or_path)`` builds a MultibodyPlant + SceneGraph from the scene file's
model directives and wraps Drake's ``SceneGraphCollisionChecker`` for batched collision
checks, exact clearances, sampling and path validation.

Conventions:
    * ``q``: joint positions in radians, shape ``(dof,)`` or ``(B, dof)``.
    * ``x``: the same configuration normalized into the network's box [-0.5, 0.5]^dof,
      ``q = center + x * (q_max - q_min)``.
    * "free": no self-contact and at least ``d_min`` from the environment (the checker
      pads robot-environment pairs by ``d_min``), the notion used by every planner here.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_drake.errors import ConfigurationError, SceneError, first_line
from pc_drake.paths import SYSTEMS_DIR
from pc_drake.settings import NON_NEGATIVE_INT, check
from pc_drake.scene.assets import configure_package_map, example_robot_data_dirs
from pc_drake.scene.clearance import batched_clearance
from pc_drake.scene.config import SceneConfig, dump_directives, load_scene_config
from pc_drake.scene.fingerprint import scene_hash

__all__ = ["Scene", "Clearance", "PathCheck", "list_scenes"]

# Clearances further than this are reported as this value (m): "far from everything".
DEFAULT_INFLUENCE = 0.5


@dataclass
class Clearance:
    """Exact signed distances (m) for a batch of configurations, each of shape ``(B,)``.

    ``environment``: robot to obstacles; ``self``: robot to itself over the pairs that are
    not filtered (adjacent links and SRDF pairs are). Values above the query's influence
    distance are reported as the influence distance.
    """

    environment: np.ndarray
    self: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return np.minimum(self.environment, self.self)


@dataclass
class PathCheck:
    """Result of an exact path check."""

    free: bool
    first_collision: int | None
    """Index of the first densified sample in collision (None if free)."""
    segment: int | None
    """Index ``i`` of the path segment ``path[i] -> path[i+1]`` that holds it."""
    num_checked: int


RIGID_PREFIXES = ("se2_", "se3_", "manifold_")
"""Built-in scenes whose robot is a rigid body (SE(2)/SE(3), or a point on a manifold) are named
with these prefixes."""


def list_scenes(kind: str | None = None) -> list[str]:
    """Names of the built-in scenes (files in ``systems/``); ``kind`` = ``"manipulator"`` or
    ``"rigid"`` (named ``se2_*``/``se3_*``) keeps only those."""
    names = sorted(p.stem for p in SYSTEMS_DIR.glob("*.yaml"))
    if kind is None:
        return names
    if kind not in ("manipulator", "rigid"):
        raise ValueError(f"kind must be 'manipulator' or 'rigid', got {kind!r}")
    return [n for n in names if n.startswith(RIGID_PREFIXES) == (kind == "rigid")]


def _resolve_scene_path(name_or_path: str | Path) -> tuple[Path, str]:
    text = str(name_or_path)
    candidate = Path(text)
    if text.endswith((".yaml", ".yml")) or candidate.is_file():
        return candidate, candidate.stem
    builtin = SYSTEMS_DIR / f"{text}.yaml"
    if builtin.is_file():
        return builtin, text
    raise SceneError(f"unknown scene {text!r}; built-in scenes: {', '.join(list_scenes())} (or pass a .yaml path)")


class Scene:
    """A robot in an environment, built from a scene file.

    Use ``Scene.load("ur5_single_cabinet")`` or ``Scene.load("my_scene.yaml")``.
    """

    def __init__(self, config: SceneConfig):
        from pydrake.planning import SceneGraphCollisionChecker

        self.config = config
        self.name = config.name
        builder, self._parser = _start_builder(config)
        plant = builder.plant()
        if not plant.HasModelInstanceNamed(config.robot.model_instance):
            raise SceneError(f"{config.path}: robot.model_instance {config.robot.model_instance!r} is not in the directives")
        self.robot_instance = plant.GetModelInstanceByName(config.robot.model_instance)
        plant.Finalize()
        if plant.num_positions() != plant.num_positions(self.robot_instance):
            raise SceneError(
                f"{config.path}: the plant has {plant.num_positions()} positions but the robot only "
                f"{plant.num_positions(self.robot_instance)}; weld every other model to the world"
            )
        if plant.num_positions() == 0:
            raise SceneError(f"{config.path}: the robot has no joints to plan for")
        self.diagram = builder.Build()
        self.plant = plant
        self.dof = plant.num_positions()
        self.joint_names = self._joint_names()
        self._set_box()
        self.d_min = float(config.planning.d_min)
        self.d_max = float(config.planning.d_max)
        self.path_resolution = float(config.planning.path_resolution)
        # edge_step_size is mandatory: without it the checker aborts the process.
        self.checker = SceneGraphCollisionChecker(
            model=self.diagram,
            robot_model_instances=[self.robot_instance],
            edge_step_size=self.path_resolution,
            env_collision_padding=self.d_min,
            self_collision_padding=0.0,
        )
        self.disabled_pairs = self._apply_srdf() + self._apply_filtered_pairs()
        self.end_effector = config.robot.end_effector
        self.surface = None
        """The ``ManifoldSurface`` of a ``speed_model: manifold`` scene, else None."""
        if config.planning.speed_model == "manifold":
            from pc_drake.scene.manifold import ManifoldSurface

            if not self.end_effector:
                raise SceneError(f"{config.path}: a manifold scene needs robot.end_effector (the point kept on the surface)")
            self.surface = ManifoldSurface.load(self._manifold_path(), self.d_max, config.planning.manifold_beta)
        self._hash: str | None = None
        self.narrow_phase_failures = 0
        """Checks that Drake's narrow phase could not answer (reported as collisions)."""

    # ----------------------------------------------------------------- loading
    @classmethod
    def load(cls, name_or_path: str | Path) -> "Scene":
        """Load a built-in scene by name or a scene file by path."""
        path, name = _resolve_scene_path(name_or_path)
        return cls(load_scene_config(path, name))

    @property
    def source(self) -> str:
        """What ``Scene.load`` takes to build this scene again in another process: the built-in
        scene's name, or the absolute path of the scene file."""
        path = Path(self.config.path).resolve()
        return self.name if path == (SYSTEMS_DIR / f"{self.name}.yaml").resolve() else str(path)

    def _joint_names(self) -> list[str]:
        names = [""] * self.dof
        for index in self.plant.GetJointIndices(self.robot_instance):
            joint = self.plant.get_joint(index)
            for k in range(joint.num_positions()):
                names[joint.position_start() + k] = joint.name() if joint.num_positions() == 1 else f"{joint.name()}[{k}]"
        return names

    def _set_box(self) -> None:
        lower = np.asarray(self.plant.GetPositionLowerLimits(), dtype=float)
        upper = np.asarray(self.plant.GetPositionUpperLimits(), dtype=float)
        planning = self.config.planning
        q_min = np.asarray(planning.q_min, dtype=float) if planning.q_min is not None else lower
        q_max = np.asarray(planning.q_max, dtype=float) if planning.q_max is not None else upper
        where = self.config.path
        if q_min.shape != (self.dof,) or q_max.shape != (self.dof,):
            raise SceneError(f"{where}: planning.q_min/q_max must have {self.dof} entries (the robot's DoF)")
        if not (np.all(np.isfinite(q_min)) and np.all(np.isfinite(q_max))):
            raise SceneError(f"{where}: the planning box must be finite (set planning.q_min/q_max)")
        if np.any(q_min >= q_max):
            raise SceneError(f"{where}: planning.q_min must be below q_max in every joint")
        if np.any(q_min < lower - 1e-9) or np.any(q_max > upper + 1e-9):
            raise SceneError(f"{where}: the planning box must lie inside the joint limits")
        self.q_min, self.q_max = q_min, q_max
        self.periodic: list[int] = []
        """Indices of the joints whose inputs wrap into the box (``planning.periodic``)."""
        for joint in planning.periodic or []:
            if joint not in self.joint_names:
                raise SceneError(f"{where}: planning.periodic names {joint!r}, not one of the joints {self.joint_names}")
            j = self.joint_names.index(joint)
            if abs((q_max[j] - q_min[j]) - 2 * np.pi) > 1e-4:
                raise SceneError(f"{where}: periodic joint {joint!r} must span 2 pi in the planning box, "
                                 f"got [{q_min[j]:.5g}, {q_max[j]:.5g}]")
            self.periodic.append(j)
        self.q_center = 0.5 * (q_min + q_max)
        self.q_span = q_max - q_min

    def _resolve_body(self, name: str):
        if "::" in name:
            model, body = name.split("::", 1)
            if self.plant.HasModelInstanceNamed(model):
                instance = self.plant.GetModelInstanceByName(model)
                if self.plant.HasBodyNamed(body, instance):
                    return self.plant.GetBodyByName(body, instance)
        elif self.plant.HasBodyNamed(name, self.robot_instance):
            return self.plant.GetBodyByName(name, self.robot_instance)
        raise SceneError(f"{self.config.path}: robot.filtered_pairs names unknown body {name!r}")

    def _apply_filtered_pairs(self) -> list[tuple[str, str]]:
        pairs = []
        for pair in self.config.robot.filtered_pairs or []:
            if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(n, str) for n in pair):
                raise SceneError(f"{self.config.path}: robot.filtered_pairs entries must be [body, body]")
            a, b = (self._resolve_body(n) for n in pair)
            self.checker.SetCollisionFilteredBetween(a.index(), b.index(), True)
            pairs.append((pair[0], pair[1]))
        return pairs

    def _srdf_path(self) -> Path:
        url = self.config.robot.srdf
        if url.startswith("package://"):
            return Path(self._parser.package_map().ResolveUrl(url))
        return Path(url[len("file://"):] if url.startswith("file://") else url)

    def _apply_srdf(self) -> list[tuple[str, str]]:
        url = self.config.robot.srdf
        if not url:
            return []
        try:
            path = self._srdf_path()
            root = ET.parse(path).getroot()
        except Exception as exc:
            raise SceneError(f"{self.config.path}: cannot read robot.srdf {url!r}: {first_line(exc)}") from None
        pairs = []
        for item in root.iter("disable_collisions"):
            names = (item.get("link1"), item.get("link2"))
            bodies = []
            for link in names:
                if not link or not self.plant.HasBodyNamed(link, self.robot_instance):
                    raise SceneError(f"{path}: disable_collisions names unknown link {link!r}")
                bodies.append(self.plant.GetBodyByName(link, self.robot_instance).index())
            # Bodies welded to a named link (e.g. UR5's ee_link on wrist_3_link) move with
            # it, so the pair's filter applies to the whole welded groups.
            # Only the robot's own bodies: a base welded to the world must not drag the
            # environment into the filter.
            group_a = [b for b in self.plant.GetBodiesWeldedTo(self.plant.get_body(bodies[0]))
                       if b.model_instance() == self.robot_instance]
            group_b = [b for b in self.plant.GetBodiesWeldedTo(self.plant.get_body(bodies[1]))
                       if b.model_instance() == self.robot_instance]
            for body_a in group_a:
                for body_b in group_b:
                    if body_a.index() != body_b.index():
                        self.checker.SetCollisionFilteredBetween(body_a.index(), body_b.index(), True)
            pairs.append(names)  # type: ignore[arg-type]
        return pairs

    def _manifold_path(self) -> Path:
        url = self.config.planning.manifold_mesh
        if url.startswith("package://"):
            try:
                return Path(self._parser.package_map().ResolveUrl(url))
            except Exception as exc:  # noqa: BLE001 - Drake's unknown-package error
                raise SceneError(f"{self.config.path}: cannot resolve planning.manifold_mesh {url}: {first_line(exc)}") from None
        return Path(url[len("file://"):] if url.startswith("file://") else url)

    @property
    def hash(self) -> str:
        """SHA-256 (16 hex digits) of everything a trained model depends on (``scene_hash``)."""
        if self._hash is None:
            self._hash = scene_hash(self)
        return self._hash

    # ------------------------------------------------------------- validation
    def validate_q(self, q, *, name: str = "configuration", check_limits: bool = True) -> np.ndarray:
        """Return ``q`` as a float array ``(dof,)`` or ``(B, dof)`` or raise ``ConfigurationError``."""
        try:
            raw = np.asarray(q)
            if raw.dtype.kind not in "biuf":  # complex, strings, objects: no silent cast to float
                raise TypeError
            arr = raw.astype(float)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{name} must be real numbers, got {str(q)[:80]!r}") from None
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.dof:
            raise ConfigurationError(f"{name} must have {self.dof} values for scene {self.name!r}, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ConfigurationError(f"{name} contains NaN or infinity")
        if check_limits:
            if self.periodic:  # angles given outside the box are the same poses as inside it
                from pc_drake.scene.rigid import wrap_into_box

                arr = wrap_into_box(arr, self.periodic, self.q_min, self.q_max)
            tol = 1e-9
            bad = (arr < self.q_min - tol) | (arr > self.q_max + tol)
            if np.any(bad):
                row = np.argwhere(bad)[0]
                j = int(row[-1])
                value = arr[tuple(row)]
                raise ConfigurationError(
                    f"{name}: joint {j} ({self.joint_names[j]}) = {value:.4g} is outside the planning box "
                    f"[{self.q_min[j]:.4g}, {self.q_max[j]:.4g}]"
                )
        return arr

    # ---------------------------------------------------------- normalization
    def to_normalized(self, q) -> np.ndarray:
        """Joint positions (rad) -> network box [-0.5, 0.5]^dof."""
        return (np.asarray(q, dtype=float) - self.q_center) / self.q_span

    def from_normalized(self, x) -> np.ndarray:
        """Network box [-0.5, 0.5]^dof -> joint positions (rad)."""
        return self.q_center + np.asarray(x, dtype=float) * self.q_span

    # ------------------------------------------------------------- collisions
    def is_free(self, q, *, parallel: bool = True) -> np.ndarray | bool:
        """Boolean collision check (self-contact or closer than ``d_min`` to obstacles = not free).

        Args:
            q: ``(dof,)`` or ``(B, dof)``; not limit-checked.
        Returns:
            a bool for one configuration, else a bool array ``(B,)``.
        """
        arr = self.validate_q(q, check_limits=False)
        if arr.ndim == 1:
            return self._free_one(arr)
        try:
            result = self.checker.CheckConfigsCollisionFree(list(arr), parallelize=parallel)
        except RuntimeError:  # one configuration tripped Drake's narrow phase: check one by one
            return np.array([self._free_one(x) for x in arr], dtype=bool)
        return np.asarray(result, dtype=bool)

    def _free_one(self, q: np.ndarray) -> bool:
        """One boolean check. Drake's narrow phase (FCL's GJK/EPA) can throw on near-touching
        shapes ("The origin is outside of the polytope by 8e-15 ..."); such a configuration is
        reported as not free, which is the safe answer for a planner."""
        try:
            return bool(self.checker.CheckConfigCollisionFree(q))
        except RuntimeError:
            self.narrow_phase_failures += 1
            return False

    def clearance(self, q, *, influence: float = DEFAULT_INFLUENCE, workers: int | None = None) -> Clearance:
        """Exact signed distances from Drake's geometry queries (see ``Clearance``).

        Args:
            q: ``(dof,)`` or ``(B, dof)`` configurations.
            influence: distances above this (m) are not computed and reported as ``influence``.
            workers: worker processes for large batches (default: all cores for B >= 2000).
        """
        arr = np.atleast_2d(self.validate_q(q, check_limits=False))
        env, slf = batched_clearance(self, arr, influence=influence, workers=workers)
        return Clearance(environment=env, self=slf)

    def _clearance_serial(self, q: np.ndarray, influence: float) -> tuple[np.ndarray, np.ndarray]:
        from pydrake.planning import RobotCollisionType

        n = len(q)
        env = np.full(n, influence)
        slf = np.full(n, influence)
        d_pad = self.d_min  # the checker reports distances minus padding; add it back
        for i in range(n):
            try:
                result = self.checker.CalcRobotClearance(q[i], influence)
            except RuntimeError:  # a narrow-phase failure (see _free_one): report contact, the safe side
                self.narrow_phase_failures += 1
                env[i] = slf[i] = 0.0
                continue
            if result.size() == 0:
                continue
            dist = np.asarray(result.distances())
            types = np.asarray([t == RobotCollisionType.kEnvironmentCollision for t in result.collision_types()])
            if types.any():
                env[i] = min(influence, float(dist[types].min()) + d_pad)
            if (~types).any():
                slf[i] = min(influence, float(dist[~types].min()))
        return env, slf

    def speed(self, q, *, workers: int | None = None) -> np.ndarray:
        """Ground-truth speed, shape ``(B,)``: S*(q) = clip(d_env, d_min, d_max) / d_max, or the
        manifold model of a ``speed_model: manifold`` scene (``pc_drake.scene.manifold``)."""
        if self.surface is not None:
            return self.surface.speed(self.end_effector_positions(q))
        clear = self.clearance(q, influence=self.d_max * 1.5, workers=workers)
        # Self-contact makes a configuration as slow as touching an obstacle.
        distance = np.where(clear.self < 0.0, self.d_min, clear.environment)
        return speed_from_distance(distance, self.d_min, self.d_max)

    # --------------------------------------------------------------- sampling
    @property
    def joint_units(self) -> str:
        """Units of joint-space lengths: ``rad`` for an arm of revolute joints, ``m/rad`` when
        some coordinates are positions (rigid robots: lengths are L2 over metres and radians)."""
        return "m/rad" if "m" in self.coordinate_units else "rad"

    @property
    def coordinate_units(self) -> list[str]:
        """Unit of each coordinate: ``m`` for a prismatic joint's, ``rad`` otherwise."""
        from pydrake.multibody.tree import PrismaticJoint

        if not hasattr(self, "_coordinate_units"):
            units = ["rad"] * self.dof
            for index in self.plant.GetJointIndices(self.robot_instance):
                joint = self.plant.get_joint(index)
                if isinstance(joint, PrismaticJoint):
                    start = joint.position_start()
                    units[start:start + joint.num_positions()] = ["m"] * joint.num_positions()
            self._coordinate_units = units
        return list(self._coordinate_units)

    def speed_range(self) -> tuple[float, float]:
        """(slowest, fastest) value of the speed model."""
        if self.surface is not None:
            return self.surface.speed_range()
        return self.d_min / self.d_max, 1.0

    def end_effector_positions(self, q) -> np.ndarray:
        """World positions ``(B, 3)`` of the end-effector body's origin (batched torch kinematics)."""
        import torch

        arr = np.atleast_2d(self.validate_q(q, check_limits=False))
        if not hasattr(self, "_kin64"):
            self._kin64 = self.torch_kinematics(dtype=torch.float64)
            if self.end_effector not in self._kin64.body_names:
                raise SceneError(f"scene {self.name!r}: end_effector {self.end_effector!r} is not a robot body")
        poses = self._kin64(torch.as_tensor(arr))
        return poses[:, self._kin64.body_names.index(self.end_effector), :3, 3].numpy()

    def sample_uniform(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` configurations uniform in the planning box, shape ``(n, dof)``."""
        check("number of configurations", n, NON_NEGATIVE_INT)
        return self.q_min + rng.random((n, self.dof)) * self.q_span

    def sample_free(self, n: int, rng: np.random.Generator, *, max_tries: int = 200) -> np.ndarray:
        """``n`` free configurations, uniform over the free part of the planning box."""
        check("number of configurations", n, NON_NEGATIVE_INT)
        if n == 0:
            return np.zeros((0, self.dof))
        out: list[np.ndarray] = []
        have = 0
        for _ in range(max_tries):
            batch = self.sample_uniform(max(64, 2 * (n - have)), rng)
            free = batch[self.is_free(batch)]
            out.append(free)
            have += len(free)
            if have >= n:
                return np.concatenate(out)[:n]
        raise SceneError(f"scene {self.name!r}: could not sample {n} free configurations (the box is almost all obstacle)")

    def sample_pairs(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``n`` random (start, goal) pairs of free configurations, each ``(n, dof)``."""
        check("number of pairs", n, NON_NEGATIVE_INT)
        both = self.sample_free(2 * n, rng)
        return both[:n], both[n:]

    # ------------------------------------------------------------------ paths
    def densify(self, path, resolution: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Linearly densify waypoints so consecutive samples are at most ``resolution`` apart (L2, rad).

        Returns:
            (samples ``(M, dof)``, segment index of each sample ``(M,)``).
        """
        path = np.atleast_2d(np.asarray(path, dtype=float))
        res = self.path_resolution if resolution is None else float(resolution)
        if res <= 0:
            raise ConfigurationError("path resolution must be positive")
        pieces, segs = [path[:1]], [np.zeros(1, dtype=int)]
        for i in range(len(path) - 1):
            a, b = path[i], path[i + 1]
            steps = max(1, int(np.ceil(np.linalg.norm(b - a) / res)))
            t = np.arange(1, steps + 1)[:, None] / steps
            pieces.append(a + t * (b - a))
            segs.append(np.full(steps, i))
        return np.concatenate(pieces), np.concatenate(segs)

    def check_path(self, path, resolution: float | None = None) -> PathCheck:
        """Exact check of a path densified at ``resolution`` (default: the scene's ``path_resolution``).

        Every sample must be free (no self-contact, ``d_min`` from the environment); between samples
        the clearance is at least ``pc_drake.scene.margin.margin_guarantee(scene).clearance``.
        """
        path = self.validate_q(np.atleast_2d(path), name="path", check_limits=False)
        samples, segs = self.densify(path, resolution)
        free = self.is_free(samples)
        if np.all(free):
            return PathCheck(True, None, None, len(samples))
        first = int(np.argmin(free))
        return PathCheck(False, first, int(segs[first]), len(samples))

    def paths_free(self, paths, resolution: float | None = None, *, first_stride: int = 16) -> np.ndarray:
        """Exact check of many paths, coarse to fine: ``(len(paths),)`` bool.

        Every ``first_stride``-th densified sample of every path is checked first, then the samples
        in between (the stride halving each pass), each pass skipping the paths already found in
        collision. The verdict is the full check's (a path is free exactly when all its samples at
        ``resolution`` are); a colliding path usually costs a fraction of its samples.
        """
        samples = [self.densify(self.validate_q(np.atleast_2d(p), name="path", check_limits=False), resolution)[0]
                   for p in paths]
        return coarse_to_fine_free(samples, self.is_free, first_stride)

    def segment_collides(self, q_a: np.ndarray, q_b: np.ndarray, resolution: float | None = None) -> np.ndarray:
        """For ``(B, dof)`` endpoint arrays, whether each straight segment leaves free space, ``(B,)``."""
        res = self.path_resolution if resolution is None else float(resolution)
        q_a, q_b = np.atleast_2d(q_a), np.atleast_2d(q_b)
        steps = np.maximum(1, np.ceil(np.linalg.norm(q_b - q_a, axis=1) / res).astype(int))
        samples, owner = [], []
        for i, k in enumerate(steps):
            t = np.linspace(0.0, 1.0, k + 1)[:, None]
            samples.append(q_a[i] + t * (q_b[i] - q_a[i]))
            owner.append(np.full(k + 1, i))
        free = self.is_free(np.concatenate(samples))
        owner_arr = np.concatenate(owner)
        collides = np.zeros(len(q_a), dtype=bool)
        np.logical_or.at(collides, owner_arr, ~free)
        return collides

    @staticmethod
    def path_length(path) -> float:
        """Sum of L2 distances between consecutive waypoints (same units as ``path``)."""
        path = np.atleast_2d(np.asarray(path, dtype=float))
        return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0

    def path_length_normalized(self, path) -> float:
        """Path length in the network's normalized units."""
        return self.path_length(self.to_normalized(path))

    # ------------------------------------------------------------- kinematics
    def torch_kinematics(self, *, device="cpu", dtype=None):
        """A ``TorchKinematics`` built from this plant (see ``pc_drake.scene.kinematics``)."""
        from pc_drake.scene.kinematics import TorchKinematics

        return TorchKinematics.from_scene(self, device=device, dtype=dtype)

    def body_poses(self, q) -> dict[str, np.ndarray]:
        """Drake's world poses of the robot bodies at one configuration: name -> 4x4 matrix."""
        q = self.validate_q(q, check_limits=False)
        context = self.plant.CreateDefaultContext()
        self.plant.SetPositions(context, q)
        poses = {}
        for index in self.plant.GetBodyIndices(self.robot_instance):
            body = self.plant.get_body(index)
            poses[body.name()] = self.plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4()
        return poses

    def make_builder(self, time_step: float = 0.0):
        """A fresh ``RobotDiagramBuilder`` holding this scene's models (for viewers and simulation)."""
        return _start_builder(self.config, time_step)

    def summary(self) -> dict:
        """Name, robot, DoF and description, for listings."""
        return {
            "name": self.name,
            "robot": self.config.robot.model_instance,
            "dof": self.dof,
            "description": self.config.description,
        }


def _weld_joint(plant, instance, name: str, position: float, where) -> None:
    """Replace the robot's revolute or prismatic joint ``name`` by a weld at ``position``."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RigidTransform

    if not plant.HasJointNamed(name, instance):
        raise SceneError(f"{where}: robot.fixed_joints: the robot has no joint {name!r}")
    joint = plant.GetJointByName(name, instance)
    kind = joint.type_name()
    if kind == "revolute":
        X_FM = RigidTransform(AngleAxis(position, np.asarray(joint.revolute_axis(), dtype=float)), np.zeros(3))
    elif kind == "prismatic":
        X_FM = RigidTransform(position * np.asarray(joint.translation_axis(), dtype=float))
    else:
        raise SceneError(f"{where}: robot.fixed_joints: {name!r} is a {kind} joint (only revolute and prismatic)")
    parent, child = joint.frame_on_parent(), joint.frame_on_child()
    plant.RemoveJoint(joint)
    plant.WeldFrames(parent, child, X_FM)


def _start_builder(config: SceneConfig, time_step: float = 0.0):
    """A ``RobotDiagramBuilder`` with the scene's directives loaded (plant not finalized)."""
    from pydrake.multibody.parsing import LoadModelDirectivesFromString, ProcessModelDirectives
    from pydrake.planning import RobotDiagramBuilder

    builder = RobotDiagramBuilder(time_step=time_step)
    parser = builder.parser()
    uses_erd = "package://example-robot-data" in config.text  # convert its meshes only when needed
    configure_package_map(parser, example_robot_data=uses_erd, robot_dirs=example_robot_data_dirs(config.text),
                          package_paths=config.package_paths)
    try:
        directives = LoadModelDirectivesFromString(dump_directives(config.directives))
        ProcessModelDirectives(directives, builder.plant(), parser)
    except (Exception, SystemExit) as exc:  # RuntimeError, or SystemExit for a missing key
        raise SceneError(f"{config.path}: Drake could not load the directives: {first_line(exc)}") from None
    plant = builder.plant()
    if config.robot.fixed_joints and plant.HasModelInstanceNamed(config.robot.model_instance):
        instance = plant.GetModelInstanceByName(config.robot.model_instance)
        # a URDF's <mimic> tags become coupler constraints, which forbid removing joints; the
        # planner ignores constraints anyway (every position is planned for independently)
        for constraint in plant.GetConstraintIds():
            plant.RemoveConstraint(constraint)
        for joint_name, position in config.robot.fixed_joints.items():
            _weld_joint(plant, instance, joint_name, float(position), config.path)
    return builder, parser


def speed_from_distance(distance, d_min: float, d_max: float):
    """The speed model S* = clip(d, d_min, d_max) / d_max (numpy or torch)."""
    try:
        import torch

        if isinstance(distance, torch.Tensor):
            return distance.clamp(d_min, d_max) / d_max
    except ImportError:  # pragma: no cover
        pass
    return np.clip(distance, d_min, d_max) / d_max


def coarse_to_fine_free(samples: list[np.ndarray], free_fn, first_stride: int = 16) -> np.ndarray:
    """Whether every sample of each path is free, ``(len(samples),)`` bool, checking coarse to fine.

    ``samples``: one ``(M_i, dof)`` array per path; ``free_fn``: ``(N, dof) -> (N,)`` bool. Every
    ``first_stride``-th sample of every path goes first, then the samples in between (the stride
    halving each pass); a path found in collision is not checked further.
    """
    if first_stride < 1:
        raise ConfigurationError(f"first_stride must be at least 1, got {first_stride}")
    ok = np.ones(len(samples), dtype=bool)
    if not samples:
        return ok
    owner = np.concatenate([np.full(len(x), i) for i, x in enumerate(samples)])
    local = np.concatenate([np.arange(len(x)) for x in samples])
    flat = np.concatenate(samples)
    done = np.zeros(len(flat), dtype=bool)
    stride = int(first_stride)
    while True:
        sel = np.nonzero(~done & (local % stride == 0) & ok[owner])[0]
        if len(sel):
            free = np.asarray(free_fn(flat[sel]), dtype=bool)
            done[sel] = True
            ok[owner[sel[~free]]] = False
        if stride == 1:
            return ok
        stride //= 2
