"""Reading a training checkpoint (``run_dir/checkpoint.pt``) and checking that it fits the run:
the format, the scene version, the method and the objective's settings (anchors, directions, the
contact speed); any mismatch is a one-line ``CheckpointError``."""

from __future__ import annotations

from pathlib import Path

import torch

from pc_drake.errors import CheckpointError
from pc_drake.files import load_tensors

__all__ = ["FORMAT", "read_checkpoint"]

FORMAT = "pc_drake.checkpoint/1"


def read_checkpoint(path: Path, scene, config) -> dict:
    """The checkpoint's state, checked against ``scene`` and the run's ``TrainConfig``."""
    # on the CPU: RNG states must stay CPU tensors; load_state_dict moves the weights
    state = load_tensors(path, CheckpointError, "checkpoint")
    fields = {"config": dict, "model": dict, "optimizer": dict, "step": int, "elapsed": (int, float),
              "generator": torch.Tensor, "torch_rng": torch.Tensor, "history": list, "rollbacks": int}
    if state.get("format") != FORMAT or not all(
            isinstance(state.get(k), t) for k, t in fields.items()) or "method" not in state["config"]:
        raise CheckpointError(f"{path} is not a pc_drake training checkpoint")
    if state.get("scene_hash") != scene.hash:
        raise CheckpointError(f"checkpoint {path} was trained for another scene (hash {state.get('scene_hash')} "
                              f"!= {scene.hash})")
    if state["config"]["method"] != config.method:
        raise CheckpointError(f"checkpoint {path} is for method {state['config']['method']!r}, "
                              f"not {config.method!r}")
    # each roadmap term: (its weight, its logged loss, the settings that must match when it is on)
    terms = (("anchor_weight", "anchor_loss", ("anchor_slack", "anchor_batch", "anchor_source")),
             ("direction_weight", "direction_loss", ("direction_batch",)),
             ("bellman_weight", "bellman_loss", ("bellman_batch",)))
    old = [_used_weight(state, weight, loss) for weight, loss, _ in terms]
    same_objective = all(w == getattr(config, weight) and (w == 0 or all(
        state["config"].get(k, _BEFORE_SETTING.get(k)) == getattr(config, k) for k in keys))
        for w, (weight, _, keys) in zip(old, terms))
    if not same_objective:
        raise CheckpointError(f"checkpoint {path} was trained with other anchor settings (anchor_weight "
                              f"{old[0]}, direction_weight {old[1]}, bellman_weight {old[2]}, not "
                              f"{config.anchor_weight}, {config.direction_weight}, {config.bellman_weight}); resume "
                              "with the same settings or use another --run-dir")
    trained = state["config"].get("contact_speed", _BEFORE_SETTING["contact_speed"])
    if trained != config.contact_speed:
        raise CheckpointError(f"checkpoint {path} was trained with contact_speed {trained}, not "
                              f"{config.contact_speed}; resume with the same settings or use another --run-dir")
    return state


_BEFORE_SETTING = {"anchor_source": "roadmap", "contact_speed": None}
"""What a checkpoint written before a setting existed trained with."""


def _used_weight(state: dict, name: str, loss: str) -> float:
    """A roadmap term's weight in a checkpoint's run: as recorded (0 in checkpoints from before the
    term), except that a weight recorded for a term whose loss every logged block shows as exactly 0
    was never used (the trainer once recorded the weight of a term it had no data for)."""
    weight = float(state["config"].get(name, 0.0))
    logged = [h[loss] for h in state["history"] if loss in h]
    return 0.0 if weight and logged and not any(logged) else weight
