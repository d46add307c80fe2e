"""Saving and loading trained time fields (weights + manifest)."""

from __future__ import annotations

import json
from pathlib import Path

import torch

from pc_drake.errors import CheckpointError
from pc_drake.model.time_field import TimeField, TimeFieldConfig
from pc_drake.paths import MODELS_DIR

__all__ = ["save_time_field", "load_time_field", "default_model_path"]

FORMAT = "pc_drake.time_field/1"


def default_model_path(scene_name: str, method: str = "pc") -> Path:
    """``models/<scene>/<method>.pt``: where shipped models live."""
    return MODELS_DIR / scene_name / f"{method}.pt"


def save_time_field(path: str | Path, model: TimeField, *, scene, method: str, manifest: dict) -> Path:
    """Write weights (``.pt``, float32) and the manifest (``.json`` beside it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to("cpu", torch.float32) for k, v in model.state_dict().items()}
    payload = {"format": FORMAT, "scene": scene.name, "scene_hash": scene.hash, "method": method,
               "model_config": model.config.to_dict(), "state_dict": state}
    tmp = path.with_suffix(".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)
    full = {"scene": scene.name, "scene_hash": scene.hash, "method": method,
            "model_config": model.config.to_dict(), "parameters": model.num_parameters(), **manifest}
    path.with_suffix(".json").write_text(json.dumps(full, indent=2, default=str))
    return path


def load_time_field(path: str | Path, *, scene=None, device="cpu") -> tuple[TimeField, dict]:
    """Load a model file; with ``scene``, its hash must match.

    Raises:
        CheckpointError: the file is missing, not a time-field model, or for another scene.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"model file not found: {path}")
    try:
        payload = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:
        raise CheckpointError(f"cannot read model file {path}: {str(exc).splitlines()[0][:200]}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT or "scene_hash" not in payload:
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
        raise CheckpointError(f"{path}: weights do not fit the network ({str(exc).splitlines()[0][:200]})") from None
    if not all(bool(torch.isfinite(t).all()) for t in payload["state_dict"].values()):
        raise CheckpointError(f"{path}: the weights contain NaN or infinity")
    model.to(device).eval()
    manifest_path = path.with_suffix(".json")
    try:
        manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    except (OSError, ValueError):
        raise CheckpointError(f"{manifest_path}: the manifest is not valid JSON") from None
    return model, {"method": payload["method"], **manifest}
