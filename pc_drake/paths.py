"""Where the project's data lives: built-in scenes, shipped models, the user cache."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["REPO_ROOT", "SYSTEMS_DIR", "MODELS_DIR", "cache_dir", "scene_models_dir", "scene_runs_dir"]

# The package is installed in editable mode (see README); the data folders sit
# beside it at the repository root. PC_DRAKE_HOME overrides the root.
REPO_ROOT = Path(os.environ.get("PC_DRAKE_HOME", Path(__file__).resolve().parents[1]))
SYSTEMS_DIR = REPO_ROOT / "systems"
MODELS_DIR = REPO_ROOT / "models"


def cache_dir(*parts: str) -> Path:
    """Per-user cache folder (``$PC_DRAKE_CACHE`` or ``~/.cache/pc_drake``), created on demand."""
    root = Path(os.environ.get("PC_DRAKE_CACHE", Path.home() / ".cache" / "pc_drake"))
    path = root.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path


def _user_scene_folder(scene) -> Path | None:
    """The folder of a user's scene file (None for a built-in scene or a bare name)."""
    config = getattr(scene, "config", None)
    if config is None:
        return None
    folder = Path(config.path).resolve().parent
    return None if folder == SYSTEMS_DIR.resolve() else folder


def scene_models_dir(scene) -> Path:
    """Where a scene's trained files live (models, roadmap, SADF): ``models/<name>/`` of this
    repository for a built-in scene (or a scene name), ``models/<name>/`` beside the scene file for
    a user's scene, never inside the installed package."""
    folder = _user_scene_folder(scene)
    name = scene if isinstance(scene, str) else scene.name
    return (MODELS_DIR if folder is None else folder / "models") / name


def scene_runs_dir(scene) -> Path:
    """Where a scene's training runs (checkpoints, logs) go: ``runs/<name>/`` of this repository for a
    built-in scene, ``runs/<name>/`` beside the scene file for a user's scene."""
    folder = _user_scene_folder(scene)
    name = scene if isinstance(scene, str) else scene.name
    return (REPO_ROOT / "runs" if folder is None else folder / "runs") / name
