"""Saving and loading trained time fields (weights + manifest)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import torch

from pc_drake.errors import CheckpointError, first_line
from pc_drake.files import atomic_path, load_tensors, read_json_object, write_json_atomic
from pc_drake.model.time_field import TimeField, TimeFieldConfig
from pc_drake.paths import scene_model_file, scene_models_dir

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["save_time_field", "load_time_field", "default_model_path", "model_output_path"]

FORMAT = "pc_drake.time_field/1"


def default_model_path(scene: Scene | str, method: str = "pc") -> Path:
    """The ``<method>.pt`` to load for a ``Scene`` or a built-in scene's name
    (``pc_drake.paths.scene_model_file``: a built-in scene's trained model in the data home, else its
    shipped model; beside the scene file for a user's scene)."""
    return scene_model_file(scene, f"{method}.pt")


def model_output_path(scene: Scene | str, method: str = "pc") -> Path:
    """Where a training of ``scene`` writes its ``<method>.pt`` by default (``scene_models_dir``: the
    data home for a built-in scene, never the installed package)."""
    return scene_models_dir(scene) / f"{method}.pt"


def save_time_field(path: str | Path, model: TimeField, *, scene, method: str, manifest: dict) -> Path:
    """Write weights (``.pt``, float32) and the manifest (``.json`` beside it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to("cpu", torch.float32) for k, v in model.state_dict().items()}
    payload = {"format": FORMAT, "scene": scene.name, "scene_hash": scene.hash, "method": method,
               "model_config": model.config.to_dict(), "state_dict": state}
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    full = {"scene": scene.name, "scene_hash": scene.hash, "method": method,
            "model_config": model.config.to_dict(), "parameters": model.num_parameters(), **manifest}
    write_json_atomic(path.with_suffix(".json"), full, indent=2, default=str)
    return path


def load_time_field(path: str | Path, *, scene=None, device="cpu") -> tuple[TimeField, dict]:
    """Load a model file; with ``scene``, its hash must match.

    Raises:
        CheckpointError: the file is missing, not a time-field model, or for another scene.
    """
    path = Path(path)
    payload = load_tensors(path, CheckpointError, "model file", map_location=device)
    fields = {"scene_hash": str, "method": str, "model_config": dict, "state_dict": dict}
    if payload.get("format") != FORMAT or not all(isinstance(payload.get(k), t) for k, t in fields.items()):
        raise CheckpointError(f"{path} is not a pc_drake time-field model")
    if scene is not None and payload["scene_hash"] != scene.hash:
        raise CheckpointError(
            f"{path} was trained for scene {payload.get('scene')!r} with hash {payload['scene_hash']}, but scene "
            f"{scene.name!r} has hash {scene.hash}: retrain with 'pc-drake train {scene.name}'"
        )
    try:
        model = TimeField(TimeFieldConfig(**payload["model_config"]))
        model.load_state_dict(payload["state_dict"])
    except Exception as exc:
        raise CheckpointError(f"{path}: weights do not fit the network ({first_line(exc, 200)})") from None
    if not all(isinstance(t, torch.Tensor) and bool(torch.isfinite(t).all()) for t in payload["state_dict"].values()):
        raise CheckpointError(f"{path}: the weights contain NaN or infinity")
    model.to(device).eval()
    manifest_path = path.with_suffix(".json")
    manifest = read_json_object(manifest_path, CheckpointError, "model manifest") if manifest_path.exists() else {}
    return model, {"method": payload["method"], **manifest}
