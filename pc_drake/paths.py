"""Where the project's data lives: built-in scenes, shipped models, trained files, the user cache.

Two roots:

- the **shipped data** (read only): the built-in scene files (``systems/``) and the shipped models,
  robots and environments (``models/``). In a source checkout (an editable install) they are the
  repository's folders beside the package; an installed wheel carries them inside the package, as
  ``pc_drake/_shipped/{systems,models}``.
- the **data home** (written): where trainings of built-in scenes put their models and runs.
  ``$PC_DRAKE_HOME`` when set; else the repository in a source checkout; else a user folder
  (``$XDG_DATA_HOME/pc_drake``, by default ``~/.local/share/pc_drake``), never the installed package.

A trained file of a built-in scene is read from the data home when it is there and from the shipped
models otherwise; a user's scene keeps its trained files beside its scene file.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["SOURCE_CHECKOUT", "SHIPPED_ROOT", "REPO_ROOT", "SYSTEMS_DIR", "SHIPPED_MODELS_DIR", "DATA_HOME",
           "MODELS_DIR", "cache_dir", "scene_models_dir", "scene_model_file", "scene_runs_dir"]

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parent
SOURCE_CHECKOUT: bool = (_CHECKOUT / "systems").is_dir() and (_CHECKOUT / "pyproject.toml").is_file()
"""Whether the package runs from a source checkout (the repository's folders sit beside it)."""
SHIPPED_ROOT = _CHECKOUT if SOURCE_CHECKOUT else _PACKAGE / "_shipped"
REPO_ROOT = _CHECKOUT
"""The repository (benchmarks, suites, results): meaningful in a source checkout only."""
SYSTEMS_DIR = SHIPPED_ROOT / "systems"
SHIPPED_MODELS_DIR = SHIPPED_ROOT / "models"


def _data_home() -> Path:
    if os.environ.get("PC_DRAKE_HOME"):
        return Path(os.environ["PC_DRAKE_HOME"])
    if SOURCE_CHECKOUT:
        return _CHECKOUT
    return Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share") / "pc_drake"


DATA_HOME = _data_home()
MODELS_DIR = DATA_HOME / "models"
"""Where trainings of built-in scenes write (the shipped models folder itself in a source checkout)."""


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


def _name(scene) -> str:
    return scene if isinstance(scene, str) else scene.name


def scene_models_dir(scene) -> Path:
    """Where a scene's trained files are written (models, roadmap, SADF): ``models/<name>/`` of the data
    home for a built-in scene (or a scene name), ``models/<name>/`` beside the scene file for a user's
    scene, never inside the installed package."""
    folder = _user_scene_folder(scene)
    return (MODELS_DIR if folder is None else folder / "models") / _name(scene)


def scene_model_file(scene, filename: str) -> Path:
    """Where a scene's trained file ``filename`` is read from: the written one (``scene_models_dir``)
    when it exists, else, for a built-in scene, the shipped one when that exists; otherwise the
    written one's path (which does not exist: callers report it)."""
    written = scene_models_dir(scene) / filename
    if written.is_file() or _user_scene_folder(scene) is not None:
        return written
    shipped = SHIPPED_MODELS_DIR / _name(scene) / filename
    return shipped if shipped.is_file() else written


def scene_runs_dir(scene) -> Path:
    """Where a scene's training runs (checkpoints, logs) go: ``runs/<name>/`` of the data home for a
    built-in scene, ``runs/<name>/`` beside the scene file for a user's scene."""
    folder = _user_scene_folder(scene)
    return (DATA_HOME / "runs" if folder is None else folder / "runs") / _name(scene)
