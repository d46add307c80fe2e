"""Where the project's data lives: built-in scenes, shipped models, the user cache."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["REPO_ROOT", "SYSTEMS_DIR", "MODELS_DIR", "cache_dir"]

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
