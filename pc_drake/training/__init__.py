"""Training of time fields (PC-Planner and the NTFields / P-NTFields baselines)."""

from pc_drake.training.config import METHODS, TrainConfig, train_config_for
from pc_drake.training.trainer import Trainer

__all__ = ["TrainConfig", "train_config_for", "METHODS", "Trainer"]
