"""The neural time field T(s, g) = |g - s| / tau(s, g) (NTFields' factorized form).

Architecture (configurable): a c-space encoder f (optional fixed random Fourier features,
then residual MLP blocks), the symmetric operator [max(f(s), f(g)), min(f(s), f(g))]
(or its LogSumExp smoothing, as in P-NTFields), a residual generator, and
tau = v_max * sigmoid(0.1 * y), so T is finite at s = g and tau lies in (0, v_max).
Inputs are normalized configurations in [-0.5, 0.5]^dof.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import torch
from torch import nn

from pc_drake.model.grid_encoding import MultiResolutionGrid

__all__ = ["TimeFieldConfig", "TimeField"]


@dataclass
class TimeFieldConfig:
    """Network shape; saved with every trained model."""

    dof: int = 6
    """Configuration dimension."""
    width: int = 64
    """Hidden width of the encoder (the generator is twice as wide)."""
    encoder_blocks: int = 2
    """Residual blocks in the c-space encoder."""
    generator_blocks: int = 2
    """Residual blocks in the generator."""
    fourier_features: int = 32
    """Random Fourier frequencies of the input (0 = raw coordinates)."""
    fourier_scale: float = 1.0
    """Std of the Fourier frequencies (input box has side 1)."""
    activation: Literal["elu", "softplus"] = "elu"
    """'elu' or 'softplus' (beta 10)."""
    smooth_symmetric: bool = False
    """LogSumExp (temperature 10) max/min instead of hard max/min (P-NTFields)."""
    grid_levels: int = 0
    """Levels of learned multi-resolution feature grids in the encoder's input
    (``model.grid_encoding``; 0 = none, the paper's network): local features that can tell the two
    sides of a thin wall apart."""
    grid_base_resolution: int = 4
    """Cells per axis of the coarsest grid level."""
    grid_growth: float = 1.6
    """Resolution ratio between successive levels."""
    grid_features: int = 2
    """Features per level."""
    grid_table_size: int = 2 ** 17
    """Entries per level above which a level hashes its vertices into a table of this size."""
    v_max: float = 1.0
    """Speed scale: tau = v_max * sigmoid(0.1 y)."""
    seed: int = 0
    """Seed of the Fourier frequencies and the initial weights."""

    def to_dict(self) -> dict:
        return asdict(self)


def _activation(name: str) -> nn.Module:
    if name == "elu":
        return nn.ELU()
    if name == "softplus":
        return nn.Softplus(beta=10.0)
    raise ValueError(f"unknown activation {name!r} (use 'elu' or 'softplus')")


class _ResBlock(nn.Module):
    def __init__(self, width: int, activation: str):
        super().__init__()
        self.lin1 = nn.Linear(width, width)
        self.lin2 = nn.Linear(width, width)
        self.act = _activation(activation)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(x + self.lin2(self.act(self.lin1(x))))


class TimeField(nn.Module):
    """tau(s, g) and T(s, g) for batches of normalized configurations ``(B, dof)``."""

    def __init__(self, config: TimeFieldConfig):
        super().__init__()
        self.config = config
        generator = torch.Generator().manual_seed(config.seed)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(config.seed)
            if config.fourier_features > 0:
                freqs = torch.randn(config.dof, config.fourier_features, generator=generator) * config.fourier_scale
                self.register_buffer("freqs", 2 * math.pi * freqs)
                in_dim = 2 * config.fourier_features + config.dof
            else:
                self.register_buffer("freqs", torch.zeros(config.dof, 0))
                in_dim = config.dof
            if config.grid_levels > 0:
                self.grid = MultiResolutionGrid(
                    config.dof, levels=config.grid_levels, base_resolution=config.grid_base_resolution,
                    growth=config.grid_growth, features=config.grid_features, table_size=config.grid_table_size,
                    generator=generator)
                in_dim += self.grid.out_features
            else:
                self.grid = None
            w = config.width
            self.encoder = nn.Sequential(
                nn.Linear(in_dim, w), _activation(config.activation),
                *[_ResBlock(w, config.activation) for _ in range(config.encoder_blocks)],
                nn.Linear(w, w),
            )
            self.generator = nn.Sequential(
                nn.Linear(2 * w, 2 * w), _activation(config.activation),
                *[_ResBlock(2 * w, config.activation) for _ in range(config.generator_blocks)],
                nn.Linear(2 * w, w), _activation(config.activation),
                nn.Linear(w, 1),
            )

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """c-space encoder f: ``(B, dof)`` -> ``(B, width)``."""
        parts = [x]
        if self.freqs.shape[1] > 0:
            proj = x @ self.freqs
            parts += [torch.sin(proj), torch.cos(proj)]
        if self.grid is not None:
            parts.append(self.grid(x))
        return self.encoder(torch.cat(parts, dim=-1) if len(parts) > 1 else x)

    def symmetric(self, fs: torch.Tensor, fg: torch.Tensor) -> torch.Tensor:
        if self.config.smooth_symmetric:
            stacked = torch.stack([fs, fg], 0) * 10.0
            hi = torch.logsumexp(stacked, 0) / 10.0
            lo = -torch.logsumexp(-stacked, 0) / 10.0
            return torch.cat([hi, lo], -1)
        return torch.cat([torch.maximum(fs, fg), torch.minimum(fs, fg)], -1)

    def tau(self, xs: torch.Tensor, xg: torch.Tensor) -> torch.Tensor:
        """Factorized time field tau(s, g) in (0, v_max), shape ``(B,)``; symmetric in (s, g)."""
        y = self.generator(self.symmetric(self.encode(xs), self.encode(xg))).squeeze(-1)
        return self.config.v_max * torch.sigmoid(0.1 * y)

    def travel_time(self, xs: torch.Tensor, xg: torch.Tensor) -> torch.Tensor:
        """T(s, g) = |g - s| / tau(s, g), shape ``(B,)``."""
        return torch.linalg.norm(xg - xs, dim=-1) / self.tau(xs, xg)

    forward = travel_time

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())
