"""Training settings: one dataclass, defaults in one place, overridable per scene file."""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Literal

from pc_drake.data.anchors import AnchorConfig, DirectionConfig
from pc_drake.data.bellman import BellmanConfig
from pc_drake.data.grid_times import GridAnchorConfig
from pc_drake.data.pairs import PairDataConfig
from pc_drake.data.roadmap import RoadmapConfig, RoadmapError
from pc_drake.errors import ConfigurationError, PcDrakeError
from pc_drake.model.time_field import TimeFieldConfig
from pc_drake.settings import (COUNT, FRACTION, NON_NEGATIVE, NON_NEGATIVE_INT, OPTIONAL_POSITIVE, POSITIVE, Rule,
                               check_fields)

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["TrainConfig", "METHODS", "train_config_for", "check_contact_speed", "WarmStartRecipe", "WARM_START"]

METHODS = ("pc", "ntfields", "pntfields")
ANCHOR_SOURCE_NAMES = ("roadmap", "grid", "auto")
"""``TrainConfig.anchor_source``'s choices (their builders: ``pc_drake.pipeline.ANCHOR_SOURCES``)."""


@dataclass
class TrainConfig:
    """How a time field is trained (all three methods share one code path)."""

    method: Literal["pc", "ntfields", "pntfields"] = "pc"
    """'pc' (speed loss + monotonic/optimal constraints), 'ntfields' (speed loss only) or
    'pntfields' (speed loss with viscosity term, progressive speed, loss scaling)."""
    steps: int = 20_000
    """Optimizer steps (an upper bound when ``minutes`` is set)."""
    minutes: float | None = None
    """Wall-clock budget: ``steps`` is re-fixed from the measured step time after warm-up."""
    batch_size: int = 2000
    """Pairs per step (probes: more, smaller steps win at equal wall time)."""
    lr: float = 2e-3
    """Peak learning rate (AdamW)."""
    lr_min: float = 5e-5
    """Final learning rate (cosine decay)."""
    weight_decay: float = 0.1
    """AdamW weight decay (paper: 0.1)."""
    warmup_steps: int = 100
    """Linear learning-rate warm-up."""
    lambda_m: float = 0.08
    """Weight of the monotonic constraint (paper: 0.08)."""
    lambda_o: float = 0.001
    """Weight of the optimal constraint (paper: 0.001)."""
    constraint_start: float = 0.5
    """Fraction of training after which the physics constraints switch on."""
    constraint_batch: int = 256
    """Pairs per step used for the constraints (their waypoints are planned by the network)."""
    waypoint_alpha: float = 0.03
    """Planner step used to produce constraint waypoints (normalized units)."""
    waypoint_max_steps: int = 4
    """Waypoints are 1..this many planner steps from an end."""
    min_pair_distance: float = 0.12
    """Pairs closer than this (normalized) are skipped by the constraints (s = g is singular)."""
    viscosity_gamma: float = 0.001
    laplacian_probes: int = 1
    """pntfields: Hutchinson probes for the Laplacian of tau (0 = exact, one backward pass per
    joint: measured 1.07 s/step on arm4 with one thread, versus about 0.1 s/step with one probe)."""
    """P-NTFields' viscosity weight gamma."""
    progressive_start: float = 0.5
    """P-NTFields' progressive speed: S_train = a S* + 1 - a, a rising from this to 1."""
    rollback_ratio: float = 1.2
    """Loss-spike rollback: a block whose mean loss exceeds this times the previous block's
    is undone (reload a snapshot from two blocks back)."""
    block_steps: int = 100
    """Steps per block ("epoch") for the rollback test and the progress bar's loss."""
    checkpoint_minutes: float = 2.0
    """Write a checkpoint at least this often."""
    threads: int = 2
    """CPU threads for torch (set explicitly)."""
    seed: int = 0
    """Seed of data order, waypoints and initialization."""
    eval_pairs: int = 100
    """Random free pairs evaluated at the end of training (SR/CSR in the manifest)."""
    probe_pairs: int = 50
    """Held-out random free pairs (their own seed, not the final evaluation's) that the plain
    descent plans during training, every ``probe_minutes``: its SR shows in the progress bar and
    each probe in the history (0: no probe)."""
    probe_minutes: float = 1.0
    """Minutes between probes (with a ``minutes`` budget: at most a tenth of it)."""
    early_stop_patience: int = 0
    """Stop the fitting once this many probes in a row have not raised the probe's best SR by a
    point (after the physics constraints switched on; 0: never). CLI ``--early-stop N``."""
    anchor_weight: float = 0.5
    """pc: weight of the roadmap travel-time anchors (``pc_drake.data.anchors``), on from the first
    step (0: the paper's losses). At equal wall time and the default input frequencies the anchors
    raised the plain descent's SR by 5-55 points on the fixed and cluttered maps, the apartment's mobile
    base and bear, the toy car and arm4, and left the piano and the SE(3) bodies where they were; arm6
    and the UR5s trained on one thread with them did not beat their shipped two-thread fields
    (``docs/global_structure.md``). The shipped models' recipes say which were trained with them
    (``benchmarks/trainings.yaml``). Used with the exact speeds only (``--speeds exact``); the
    baselines (ntfields, pntfields) have none."""
    anchor_batch: int = 1024
    """Anchor pairs per step (one forward pass, no double backward: cheap beside the speed term)."""
    anchor_slack: float = 0.4
    """The anchors' lower bound is the roadmap time / (1 + slack). It must exceed the roadmap's
    stretch over the true travel time: measured against FMM, the shipped 3,000-node roadmaps of the
    2D maps are 1.07-1.36x longer (median per start), so 0.25 would push T above the truth there."""
    anchors: AnchorConfig = field(default_factory=AnchorConfig)
    """How anchor pairs are drawn from the roadmap."""
    anchor_source: Literal["roadmap", "grid", "auto"] = "roadmap"
    """Where the anchors' travel times come from (``pc_drake.pipeline.ANCHOR_SOURCES``): 'roadmap'
    (shortest paths of the scene's roadmap, any number of joints), 'grid' (FMM travel times between
    free cells of a grid of the configuration space, ``pc_drake.data.grid_times``; up to four joints,
    their own band ``grid_anchors.slack``; with ``direction_weight`` the direction anchors too: the FMM's
    -grad T* at reached cells) or 'auto' (the grid where it fits, else the roadmap). On the
    piano the grid's anchors bring the field's values within 3-4 % of the FMM's where the roadmap's
    leave them 49 % off, and its plain descent rises less (``docs/global_structure.md``); the
    shipped models were trained with the roadmap's."""
    grid_anchors: GridAnchorConfig = field(default_factory=GridAnchorConfig)
    """How grid anchors are drawn (``anchor_source`` 'grid')."""
    direction_weight: float = 0.0
    """pc: weight of the roadmap's direction anchors (``pc_drake.data.anchors.roadmap_directions``):
    1 - cos between the descent direction -grad_s T(s, g) and the direction in which the roadmap's
    shortest route from s to g leaves s, on from the first step (0: off). Opt-in (e.g. 0.5): at equal
    wall time it raised the plain descent's SR on the cluttered line map (32.7 -> 40.0 %) and left the
    triangle map and the piano within noise (``docs/global_structure.md``)."""
    direction_batch: int = 512
    """Direction anchors per step (one double backward, like the speed term's, on this many pairs)."""
    directions: DirectionConfig = field(default_factory=DirectionConfig)
    """How direction anchors are drawn from the roadmap."""
    bellman_weight: float = 0.0
    """pc: weight of the Bellman consistency over the roadmap's edges (``pc_drake.data.bellman``):
    T(i, g) at roadmap nodes fitted to min_j c_ij + T(j, g) over the node's checked edges, the
    field's own T as the target; on from the first step (0: off). Opt-in: at equal wall time it
    added nothing to the anchors on the 2D maps and the piano (``docs/global_structure.md``)."""
    bellman_batch: int = 256
    """Bellman states per step (one forward pass over their edges, without gradient, and one with)."""
    bellman: BellmanConfig = field(default_factory=BellmanConfig)
    """How the Bellman states are drawn from the roadmap."""
    build_roadmap: bool = True
    """pc: build (or reuse) the scene's roadmap first and save it beside the model as
    ``roadmap.npz``, for the planner's roadmap tier; its time is taken from ``minutes``.
    The anchors, the direction anchors and the Bellman term are drawn from it: false trains without
    them (their weights read 0, and the manifest records that)."""
    roadmap: RoadmapConfig = field(default_factory=RoadmapConfig)
    """How the roadmap is built."""
    roadmap_share: float = 0.15
    """With a ``minutes`` budget, the roadmap's edge checks get at most this share of it (unless
    ``roadmap.minutes`` is set); edges left unchecked are checked by the planner when a route
    first uses them (``pc_drake.data.roadmap``)."""
    roadmap_minutes: float | None = 5.0
    """And at most this many minutes, with or without a budget (unless ``roadmap.minutes`` is set;
    None: no cap)."""
    contact_speed: float | None = None
    """The speed the field is trained to where the speed model gives its floor d_min / d_max, i.e. in
    contact (self-contact or closer than ``d_min`` to the obstacles; with ``planning.self_clearance``
    also links closer than ``d_min`` to each other); below the floor (None: the floor, the paper's
    model). The floor (0.1 with the default d_min, d_max) makes crossing an obstacle only 10x slower
    than free motion, so where the way round is more than 10x longer the field's optimum goes through
    it; a lower contact speed makes such crossings dearer. A relabelling of the training data's speeds
    (the data cache is shared); ``speed_model: clearance`` scenes only. Opt-in: on arm6 and ur5_single
    0.02 turned most crossings into stalls and did not raise the plain descent (``docs/training.md``)."""
    data: PairDataConfig = field(default_factory=PairDataConfig)
    """Training pairs."""
    model: TimeFieldConfig = field(default_factory=TimeFieldConfig)
    """Network."""

    def to_dict(self) -> dict:
        return asdict(self)

    def drop_roadmap_terms(self) -> None:
        """Train without the roadmap's terms (anchors, direction anchors, Bellman): their weights read 0."""
        self.anchor_weight = self.direction_weight = self.bellman_weight = 0.0


@dataclass(frozen=True)
class WarmStartRecipe:
    """What ``pc-drake train --init`` uses where the command and the scene file are silent: a model
    of the same robot already holds most of the field, so the fine-tune gets a shorter budget and a
    share of the training pairs (their generation is most of a warm start's time otherwise:
    ``benchmarks/results/cells_warm.md``)."""

    minutes: float = 3.5
    """Budget of the roadmap and the fitting (from scratch: ``cli.training.DEFAULT_TRAIN_MINUTES``); with
    the data generation and the anchors on top, a generated cell's warm start took 5.1 minutes in all
    with 4 (``benchmarks/results/cells_warm.md``)."""
    pairs_share: float = 0.3
    """This share of ``data.num_pairs``."""


WARM_START = WarmStartRecipe()


def _apply(obj, overrides: dict, where: str):
    names = {f.name: f for f in dataclasses.fields(obj)}
    for key, value in overrides.items():
        if key not in names:
            raise PcDrakeError(f"{where}: unknown training setting {key!r}; allowed: {sorted(names)}")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            if not isinstance(value, dict):
                raise PcDrakeError(f"{where}: training setting {key!r} must be a mapping")
            _apply(current, value, f"{where}.{key}")
        else:
            setattr(obj, key, _coerce(current, value, f"{where}.{key}"))
    return obj


_OPTIONAL_FLOATS = ("minutes", "roadmap_minutes", "contact_speed")
"""Settings whose default is None but whose values are numbers (``minutes``, ``roadmap_minutes``,
``contact_speed``)."""


def _coerce(current, value, where: str):
    """YAML reads ``1e-3`` as a string: convert values to the type of the default."""
    if current is None and value is not None and where.rsplit(".", 1)[-1] in _OPTIONAL_FLOATS:
        current = 0.0  # coerce like a float setting
    if value is None or current is None or isinstance(current, str):
        return value
    try:
        if isinstance(current, bool):
            if isinstance(value, str) and value.strip().lower() in ("true", "false"):
                return value.strip().lower() == "true"
            if not isinstance(value, bool):
                raise ValueError
            return value
        if isinstance(current, int):
            if isinstance(value, bool) or float(value) != int(float(value)):
                raise ValueError
            return int(float(value))
        if isinstance(current, float):
            if isinstance(value, bool):
                raise ValueError
            return float(value)
    except (TypeError, ValueError, OverflowError):
        raise PcDrakeError(f"{where}: expected a {type(current).__name__}, got {value!r}") from None
    return value


_RULES = {
    "steps": COUNT, "batch_size": COUNT, "minutes": OPTIONAL_POSITIVE, "lr": POSITIVE, "lr_min": NON_NEGATIVE,
    "weight_decay": NON_NEGATIVE, "warmup_steps": NON_NEGATIVE_INT, "lambda_m": NON_NEGATIVE, "lambda_o": NON_NEGATIVE,
    "block_steps": COUNT, "threads": COUNT, "constraint_batch": COUNT, "waypoint_max_steps": COUNT,
    "constraint_start": FRACTION, "eval_pairs": COUNT, "rollback_ratio": POSITIVE, "checkpoint_minutes": POSITIVE,
    "seed": NON_NEGATIVE_INT, "data.num_pairs": COUNT, "data.seed": NON_NEGATIVE_INT, "model.width": COUNT,
    "anchor_weight": NON_NEGATIVE, "anchor_batch": COUNT, "anchor_slack": NON_NEGATIVE, "anchors.pairs": COUNT,
    "anchors.sources": COUNT, "anchors.detour_share": FRACTION, "grid_anchors.cells": COUNT,
    "grid_anchors.sources": COUNT, "grid_anchors.cell_visits": COUNT, "grid_anchors.goals": COUNT,
    "grid_anchors.slack": NON_NEGATIVE,
    "direction_weight": NON_NEGATIVE, "direction_batch": COUNT, "probe_pairs": NON_NEGATIVE_INT,
    "probe_minutes": POSITIVE, "early_stop_patience": NON_NEGATIVE_INT, "directions.pairs": COUNT,
    "directions.sources": COUNT, "directions.lookahead": POSITIVE, "directions.detour_share": FRACTION,
    "directions.seed": NON_NEGATIVE_INT, "bellman_weight": NON_NEGATIVE, "bellman_batch": COUNT,
    "bellman.max_edges": COUNT, "bellman.near_goals": COUNT, "bellman.near_share": FRACTION,
    "roadmap_share": Rule(low=0.0, low_inclusive=False, high=1.0),
    "roadmap_minutes": OPTIONAL_POSITIVE, "contact_speed": OPTIONAL_POSITIVE,
}
"""What each numeric training setting must be (``pc_drake.settings``)."""


def _validate(c: TrainConfig) -> None:
    try:
        check_fields(c, _RULES)
    except ConfigurationError as exc:
        raise PcDrakeError(f"training settings: {exc}") from None
    if c.anchor_source not in ANCHOR_SOURCE_NAMES:
        raise PcDrakeError(f"training settings: anchor_source must be one of {', '.join(ANCHOR_SOURCE_NAMES)}, "
                           f"got {c.anchor_source!r}")
    if c.early_stop_patience and not c.probe_pairs:
        raise PcDrakeError("training settings: early_stop_patience needs the probe (probe_pairs > 0)")
    try:
        c.data.validate()
    except ConfigurationError as exc:
        raise PcDrakeError(f"training settings: {exc}") from None

    try:
        c.roadmap.validate()
    except RoadmapError as exc:
        raise PcDrakeError(f"training settings: {exc}") from None


def check_contact_speed(scene: Scene, contact_speed: float) -> float:
    """The speed model's floor d_min / d_max, which ``contact_speed`` must lie below (a clearance
    scene's); else a one-line ``ConfigurationError``."""
    if scene.surface is not None:
        raise ConfigurationError("contact_speed applies to the clearance speed model; this scene's is the manifold's")
    floor = scene.speed_range()[0]
    if not contact_speed < floor:
        raise ConfigurationError(f"contact_speed ({contact_speed:g}) must lie below the speed model's floor "
                                 f"d_min / d_max = {floor:g}")
    return floor


def train_config_for(scene: Scene, method: str = "pc", overrides: dict | None = None) -> TrainConfig:
    """Defaults, then the scene file's ``training:`` section, then ``overrides``.

    The scene file may hold method-specific sections under ``training.methods.<method>``.
    """
    if method not in METHODS:
        raise PcDrakeError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    config = TrainConfig(method=method)
    config.model.dof = scene.dof
    scene_settings = dict(scene.config.training)
    per_method = scene_settings.pop("methods", {}) or {}
    _apply(config, scene_settings, f"{scene.config.path}: training")
    _apply(config, per_method.get(method, {}) or {}, f"{scene.config.path}: training.methods.{method}")
    _apply(config, overrides or {}, "overrides")
    config.method = method
    config.model.dof = scene.dof
    if config.contact_speed is not None:
        check_contact_speed(scene, config.contact_speed)
    if method != "pc":  # the roadmap's terms are pc's: the baselines are the papers' losses
        config.drop_roadmap_terms()
    if method == "pntfields":
        config.model.smooth_symmetric = True
    _validate(config)
    return config
