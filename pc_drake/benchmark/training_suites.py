"""Declared trainings (``benchmarks/trainings.yaml``) and their resumable runner.

A training suite names scenes and the recipe each is trained with: the method, the wall-clock
budget (or step count), the training pairs, the torch threads and any training settings (as
``pc-drake train --set``). ``run_training_suite`` trains the scenes one after another through
``pipeline.train``, each with a run folder of its own (``runs/train_suites/<suite>/<scene>``): a
killed run resumes from its checkpoint, and a scene whose model was already made by the same
recipe for the same scene version is skipped (its record, ``done.json`` in the run folder, holds
the recipe, the scene hash and the model file's digest). A recipe with ``refine`` trains in two
stages: the first as declared, to ``stage1/<method>.pt`` in the run folder, then a second
warm-started from it (``pc-drake train --init``) with the refinement's budget and settings, whose
model is the one shipped (its manifest records the first stage's settings and cost). ``pc-drake train-suite NAME`` runs one;
the benchmark tables of the new models come from ``pc-drake bench-suite`` (a table's records of
an older model are never reused: the harness keys them by the model file).
"""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from pc_drake.errors import ConfigurationError
from pc_drake.files import write_json_atomic
from pc_drake.paths import DATA_HOME, REPO_ROOT, SOURCE_CHECKOUT
from pc_drake.scene import Scene, list_scenes
from pc_drake.settings import COUNT, OPTIONAL_COUNT, OPTIONAL_POSITIVE, check_fields
from pc_drake.training.config import METHODS as TRAIN_METHODS

__all__ = ["TrainingRecipe", "TrainingSuite", "TRAININGS_FILE", "load_training_suites", "run_training_suite"]

TRAININGS_FILE = REPO_ROOT / "benchmarks" / "trainings.yaml"

_RECIPE_KEYS = {"method", "minutes", "steps", "pairs", "threads", "set", "refine"}
_REFINE_KEYS = {"minutes", "steps", "pairs", "threads", "set"}


@dataclass(kw_only=True)
class TrainingRecipe:
    """How one scene is trained (the suite's defaults with the scene's own keys over them)."""

    method: str = "pc"
    minutes: float | None = None
    steps: int | None = None
    pairs: int | None = None
    """Training pairs (``data.num_pairs``); None: the scene's default."""
    threads: int = 2
    set: dict = field(default_factory=dict)
    """Training settings, nested as the scene file's ``training:`` section (``{model: {width: 128}}``)."""
    refine: dict | None = None
    """A second stage warm-started from the first's model: its ``minutes`` and/or ``steps``, and its
    ``pairs``, ``threads`` and ``set`` where they differ from the first's (``refined``)."""

    def validate(self, where: str) -> None:
        check_fields(self, {"minutes": OPTIONAL_POSITIVE, "steps": OPTIONAL_COUNT, "pairs": OPTIONAL_COUNT,
                            "threads": COUNT}, f"{where} ")
        if self.method not in TRAIN_METHODS:
            raise ConfigurationError(f"{where} method must be one of {', '.join(TRAIN_METHODS)}, got {self.method!r}")
        if self.minutes is None and self.steps is None:
            raise ConfigurationError(f"{where} give minutes or steps")
        if not isinstance(self.set, dict):
            raise ConfigurationError(f"{where} set must be a mapping of training settings")
        if self.refine is not None:
            if not isinstance(self.refine, dict) or set(self.refine) - _REFINE_KEYS:
                raise ConfigurationError(f"{where} refine: expected a mapping of {', '.join(sorted(_REFINE_KEYS))}")
            self.refined().validate(f"{where} refine:")

    def first_stage(self) -> "TrainingRecipe":
        """A copy of the recipe without its refinement."""
        return TrainingRecipe(**{**self.to_dict(), "refine": None})

    def refined(self) -> "TrainingRecipe":
        """The refinement as a recipe of its own: the first stage's pairs, threads and settings under
        the refinement's (its ``set`` over the first's), its own budget."""
        r = self.refine or {}
        return TrainingRecipe(method=self.method, minutes=r.get("minutes"), steps=r.get("steps"),
                              pairs=r.get("pairs", self.pairs), threads=r.get("threads", self.threads),
                              set={**self.set, **(r.get("set") or {})})

    def overrides(self) -> dict:
        """The settings ``pipeline.train`` takes as ``overrides``."""
        out = copy.deepcopy(self.set)
        out["threads"] = self.threads
        if self.pairs is not None:
            out["data"] = {**out.get("data", {}), "num_pairs": self.pairs}
        return out

    def to_dict(self) -> dict:
        out = {"method": self.method, "minutes": self.minutes, "steps": self.steps, "pairs": self.pairs,
               "threads": self.threads, "set": self.set}
        if self.refine is not None:
            out["refine"] = self.refine
        return out


@dataclass
class TrainingSuite:
    """One declared training suite (see ``benchmarks/trainings.yaml``)."""

    name: str
    recipes: dict[str, TrainingRecipe]
    """Scene name -> its recipe, in the file's order."""
    description: str = ""

    @property
    def scenes(self) -> list[str]:
        return list(self.recipes)


def load_training_suites(path: str | Path = TRAININGS_FILE) -> dict[str, TrainingSuite]:
    """The suites of a trainings file, validated (a bad entry is a one-line ``ConfigurationError``)."""
    import yaml

    if not SOURCE_CHECKOUT and Path(path) == TRAININGS_FILE:
        raise ConfigurationError("the declared trainings (benchmarks/trainings.yaml) live in the source repository: "
                                 "run train-suite from a checkout, or pass --file")
    try:
        raw = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigurationError(f"cannot read the trainings file {path}: {str(exc).splitlines()[0]}") from None
    if not isinstance(raw, dict):
        raise ConfigurationError(f"{path}: expected a mapping of suite names to suites")
    known_scenes = set(list_scenes())
    suites = {}
    for name, body in raw.items():
        where = f"{Path(path).name}: suite {name!r}:"
        if not isinstance(body, dict) or not isinstance(body.get("scenes"), dict) or not body["scenes"]:
            raise ConfigurationError(f"{where} needs scenes: a mapping of scene names to their recipe keys")
        defaults = {k: v for k, v in body.items() if k not in ("scenes", "description")}
        unknown = set(defaults) - _RECIPE_KEYS
        if unknown:
            raise ConfigurationError(f"{where} unknown keys {sorted(unknown)} (known: description, scenes, "
                                     f"{', '.join(sorted(_RECIPE_KEYS))})")
        recipes = {}
        for scene, own in body["scenes"].items():
            own = own or {}
            if scene not in known_scenes:
                raise ConfigurationError(f"{where} unknown scene {scene!r}")
            if not isinstance(own, dict) or set(own) - _RECIPE_KEYS:
                raise ConfigurationError(f"{where} scene {scene!r}: expected a mapping of "
                                         f"{', '.join(sorted(_RECIPE_KEYS))}")
            merged = {**copy.deepcopy(defaults), **own}
            if "set" in defaults and "set" in own:  # the scene's settings over the suite's
                merged["set"] = {**defaults["set"], **own["set"]}
            recipe = TrainingRecipe(**merged)
            recipe.validate(f"{where} scene {scene!r}:")
            recipes[scene] = recipe
        suites[str(name)] = TrainingSuite(name=str(name), recipes=recipes, description=str(body.get("description", "")))
    return suites


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _done(record: Path, recipe: TrainingRecipe, scene_hash: str) -> Path | None:
    """The model a finished record names, when it is still the one this recipe made."""
    if not record.is_file():
        return None
    try:
        done = json.loads(record.read_text())
        model = Path(done["model"])
        if done["recipe"] == recipe.to_dict() and done["scene_hash"] == scene_hash and _digest(model) == done["digest"]:
            return model
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def run_training_suite(suite: TrainingSuite, *, scenes: list[str] | None = None, out_dir: str | Path | None = None,
                       run_root: str | Path | None = None, progress: bool = True, train=None) -> list[tuple[str, Path, bool]]:
    """Train the suite's scenes (or only ``scenes`` of it) one after another; returns
    ``(scene, model path, trained now)`` per scene. ``out_dir``: models go to
    ``OUT_DIR/<scene>/<method>.pt`` instead of where ``pc-drake train`` puts them."""
    if train is None:
        from pc_drake.pipeline import train
    chosen = scenes or suite.scenes
    bad = [s for s in chosen if s not in suite.recipes]
    if bad:
        raise ConfigurationError(f"suite {suite.name!r} has no {', '.join(bad)} (scenes: {', '.join(suite.scenes)})")
    root = Path(run_root) if run_root is not None else DATA_HOME / "runs" / "train_suites" / suite.name
    results = []
    for name in chosen:
        recipe = suite.recipes[name]
        scene = Scene.load(name)
        run_dir = root / name / recipe.method
        record = root / name / "done.json"
        model = _done(record, recipe, scene.hash)
        if model is not None:
            results.append((name, model, False))
            continue
        out = Path(out_dir) / name / f"{recipe.method}.pt" if out_dir is not None else None
        started = root / name / "recipe.json"
        if started.is_file() and json.loads(started.read_text()) != recipe.to_dict():
            raise ConfigurationError(f"{run_dir} holds a run of another recipe ({started}): remove that folder to "
                                     "start this one afresh")
        run_dir.mkdir(parents=True, exist_ok=True)
        write_json_atomic(started, recipe.to_dict())
        if recipe.refine is None:
            path = _train_stage(train, scene, recipe, run_dir, out, progress)
        else:  # the first stage (skipped when made already), then the refinement from its model
            first, first_record = recipe.first_stage(), root / name / "stage1.json"
            init = _done(first_record, first, scene.hash)
            if init is None:
                init = _train_stage(train, scene, first, run_dir, root / name / "stage1" / f"{recipe.method}.pt", progress)
                _record(first_record, first, scene.hash, init)
            path = _train_stage(train, scene, recipe.refined(), root / name / f"{recipe.method}_refine", out, progress,
                                init=init)
        _record(record, recipe, scene.hash, path)
        results.append((name, path, True))
    return results


def _train_stage(train, scene: Scene, recipe: TrainingRecipe, run_dir: Path, out: Path | None, progress: bool,
                 init: Path | None = None) -> Path:
    """One ``pipeline.train`` of a recipe (resumable from ``run_dir``); the model's path."""
    path, _ = train(scene, recipe.method, minutes=recipe.minutes, steps=recipe.steps, resume=True, out=out,
                    run_dir=run_dir, overrides=recipe.overrides(), progress=progress, init=init)
    return Path(path)


def _record(record: Path, recipe: TrainingRecipe, scene_hash: str, model: Path) -> None:
    write_json_atomic(record, {"recipe": recipe.to_dict(), "scene_hash": scene_hash, "model": str(model),
                               "digest": _digest(model)}, indent=1)
