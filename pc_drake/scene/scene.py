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

import contextlib
import logging
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_drake.errors import SceneError, first_line
from pc_drake.paths import SYSTEMS_DIR
from pc_drake.scene.box import ConfigurationBox
from pc_drake.scene.builder import start_builder
from pc_drake.scene.clearance import batched_clearance
from pc_drake.scene.config import SceneConfig, load_scene_config
from pc_drake.scene.fingerprint import scene_hash
from pc_drake.scene.path_check import PathCheck, PathChecks

__all__ = ["Scene", "Clearance", "PathCheck", "list_scenes"]

# Clearances further than this are reported as this value (m): "far from everything".
DEFAULT_INFLUENCE = 0.5


class _UnsupportedTagFilter(logging.Filter):
    """Drops the parser's notes on URDF tags that Drake ignores and planning never needs
    (``safety_controller``, ``transmission``, ...): seven lines for every Panda load."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "is currently unsupported and will be ignored" not in record.getMessage()


logging.getLogger("drake").addFilter(_UnsupportedTagFilter())


@dataclass(kw_only=True)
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


class Scene(ConfigurationBox, PathChecks):
    """A robot in an environment, built from a scene file.

    Use ``Scene.load("ur5_single_cabinet")`` or ``Scene.load("my_scene.yaml")``.
    """

    def __init__(self, config: SceneConfig):
        from pydrake.planning import SceneGraphCollisionChecker

        self.config = config
        self.name = config.name
        builder, self._parser = start_builder(config)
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
        self._drake_lock = threading.RLock()
        """Held around every checker query: Drake releases the GIL there, and its implicit contexts are
        per OpenMP thread, not per Python thread (the planner's workers share one scene)."""
        self._certifier = None
        self._prover = None
        self._build_lock = threading.Lock()
        """Held while the certifier or the collision prover is built (once per scene)."""
        self._certificates = False
        self._collision_proofs = False
        self._thread = threading.local()
        """This thread's ``check_settings`` (none: the scene's own)."""
        self.end_effector = config.robot.end_effector
        self.surface = None
        """The ``ManifoldSurface`` of a ``speed_model: manifold`` scene, else None."""
        if config.planning.speed_model == "manifold":
            from pc_drake.scene.manifold import ManifoldSurface  # trimesh loads only for a manifold scene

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

    # ------------------------------------------------------------- collisions
    @property
    def certificates(self) -> bool:
        """Whether ``is_free`` uses clearance certificates (``enable_certificates``; on this thread,
        ``check_settings`` where it set them)."""
        local = getattr(self._thread, "settings", None)
        return self._certificates if local is None else local[0]

    @certificates.setter
    def certificates(self, on: bool) -> None:
        self.enable_certificates(on)

    @property
    def collision_proofs(self) -> bool:
        """With certificates enabled, whether the checks also skip Drake for configurations that a
        collision proof shows not free (``pc_drake.scene.collision_proof``; the verdicts stay Drake's);
        on this thread, ``check_settings`` where it set them."""
        local = getattr(self._thread, "settings", None)
        return self._collision_proofs if local is None else local[1]

    @collision_proofs.setter
    def collision_proofs(self, on: bool) -> None:
        self._collision_proofs = bool(on)

    def _has_certifier(self) -> bool:
        """Build the certifier on first use (one thread at a time); whether the scene has one."""
        with self._build_lock:
            if self._certifier is None:
                from pc_drake.scene.certify import Certifier

                self._certifier = Certifier.for_scene(self) or False
        return bool(self._certifier)

    def enable_certificates(self, on: bool = True) -> bool:
        """Let ``is_free`` skip Drake for configurations that clearance certificates prove free
        (``pc_drake.scene.certify``; the verdicts stay Drake's). Returns whether the scene has
        certificates (a scene with a shape they cannot cover has none: every check goes to Drake).
        The scene's own setting, for every thread without ``check_settings``."""
        self._certificates = bool(on and self._has_certifier())
        return self._certificates

    @contextlib.contextmanager
    def check_settings(self, certificates: bool, collision_proofs: bool):
        """Within the block and on this thread alone, the exact checks use certificates and collision
        proofs as given (where the scene has them; the verdicts are Drake's either way), whatever other
        threads use: two planners with different settings may check on one scene at once. The thread's
        previous settings come back after it."""
        local = self._thread
        was = getattr(local, "settings", None)
        local.settings = (bool(certificates and self._has_certifier()), bool(collision_proofs))
        try:
            yield self
        finally:
            local.settings = was

    def fast_checks(self):
        """Within the block (on this thread), the exact checks use certificates and collision proofs
        (where the scene has them); the verdicts are Drake's either way."""
        return self.check_settings(True, True)

    @property
    def certifier(self):
        """The scene's ``certify.Certifier`` while certificates are enabled, else None."""
        return self._certifier if self.certificates else None

    @property
    def prover(self):
        """The scene's ``collision_proof.CollisionProver`` while certificates and ``collision_proofs``
        are enabled (built on first use), else None."""
        if not (self.certificates and self.collision_proofs):
            return None
        if self._prover is None:
            with self._build_lock:
                if self._prover is None:
                    from pc_drake.scene.collision_proof import CollisionProver

                    self._prover = CollisionProver(self, self._certifier)
        return self._prover

    def is_free(self, q, *, parallel: bool = True, exact: bool = False) -> np.ndarray | bool:
        """Boolean collision check (self-contact or closer than ``d_min`` to obstacles = not free).

        Args:
            q: ``(dof,)`` or ``(B, dof)``; not limit-checked.
            exact: ask Drake about every configuration even where certificates are enabled
                (``enable_certificates``; the verdicts are the same, only their cost differs).
        Returns:
            a bool for one configuration, else a bool array ``(B,)``.
        """
        arr = self.validate_q(q, check_limits=False)
        if self.certificates and not exact:
            flat = np.atleast_2d(arr)
            free = self._certifier.certified(flat)
            rest = np.nonzero(~free)[0]
            if len(rest):
                free[rest] = self.uncertified_free(flat[rest], parallel)
            return bool(free[0]) if arr.ndim == 1 else free
        return self._drake_free(arr, parallel)

    def uncertified_free(self, q: np.ndarray, parallel: bool = True) -> np.ndarray:
        """Drake's verdict on ``(B, dof)`` validated configurations that the certificates did not
        prove free: those that a collision proof shows not free (``collision_proof``, with
        certificates enabled) are not asked of Drake."""
        q = np.atleast_2d(q)
        prover = self.prover
        free = np.zeros(len(q), dtype=bool)
        ask = np.nonzero(~prover.proves_collision(q))[0] if prover is not None else np.arange(len(q))
        if len(ask):
            free[ask] = self._drake_free(q[ask], parallel)
        return free

    def _drake_free(self, arr: np.ndarray, parallel: bool) -> np.ndarray | bool:
        """Drake's boolean check of ``(dof,)`` or ``(B, dof)`` validated configurations."""
        if arr.ndim == 1:
            return self._free_one(arr)
        try:
            with self._drake_lock:
                result = self.checker.CheckConfigsCollisionFree(list(arr), parallelize=parallel)
        except RuntimeError:  # one configuration tripped Drake's narrow phase: check one by one
            return np.array([self._free_one(x) for x in arr], dtype=bool)
        return np.asarray(result, dtype=bool)

    def _free_one(self, q: np.ndarray) -> bool:
        """One boolean check. Drake's narrow phase (FCL's GJK/EPA) can throw on near-touching
        shapes ("The origin is outside of the polytope by 8e-15 ..."); such a configuration is
        reported as not free, which is the safe answer for a planner."""
        with self._drake_lock:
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
            with self._drake_lock:
                try:
                    result = self.checker.CalcRobotClearance(q[i], influence)
                except RuntimeError:  # a narrow-phase failure (see _free_one): report contact, the safe side
                    self.narrow_phase_failures += 1
                    result = None
            if result is None:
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
        """Ground-truth speed, shape ``(B,)``: S*(q) = clip(d_env, d_min, d_max) / d_max (d the smaller of
        d_env and the self-distance with ``planning.self_clearance``), or the
        manifold model of a ``speed_model: manifold`` scene (``pc_drake.scene.manifold``)."""
        if self.surface is not None:
            return self.surface.speed(self.end_effector_positions(q))
        clear = self.clearance(q, influence=self.d_max * 1.5, workers=workers)
        # Self-contact makes a configuration as slow as touching an obstacle (at once, or as the
        # links approach with planning.self_clearance).
        near = np.minimum(clear.environment, clear.self) if self.config.planning.self_clearance else clear.environment
        distance = np.where(clear.self < 0.0, self.d_min, near)
        return speed_from_distance(distance, self.d_min, self.d_max)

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

    # ------------------------------------------------------------- kinematics
    def torch_kinematics(self, *, device="cpu", dtype=None):
        """A ``TorchKinematics`` built from this plant (see ``pc_drake.scene.kinematics``)."""
        from pc_drake.scene.kinematics import TorchKinematics  # torch loads only when asked for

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
        return start_builder(self.config, time_step)

    def summary(self) -> dict:
        """Name, robot, DoF and description, for listings."""
        return {
            "name": self.name,
            "robot": self.config.robot.model_instance,
            "dof": self.dof,
            "description": self.config.description,
        }


def speed_from_distance(distance, d_min: float, d_max: float):
    """The speed model S* = clip(d, d_min, d_max) / d_max (numpy or torch)."""
    try:
        import torch

        if isinstance(distance, torch.Tensor):
            return distance.clamp(d_min, d_max) / d_max
    except ImportError:  # pragma: no cover
        pass
    return np.clip(distance, d_min, d_max) / d_max


