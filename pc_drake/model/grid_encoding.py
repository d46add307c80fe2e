"""Multi-resolution feature grids over the configuration box (Instant-NGP's encoding, in torch).

A smooth network of a few Fourier frequencies sees a thin wall as a soft bump, so T(s, g) across
the wall stays near the straight-line time and the descent stalls against it. A grid of learned
feature vectors at several resolutions gives the encoder local features: on which side of a wall a
configuration lies is a property of its cell, which one cell's features can carry without bending
the whole network. Each level interpolates its corner features multilinearly; a level whose dense
grid would exceed ``table_size`` entries hashes its corners into a table of that size (the
spatial hash of Instant-NGP, Mueller et al. 2022), so memory stays bounded for any dof.

Everything is plain tensor arithmetic (gathers and products), so the Eikonal loss's double
backward runs through it. The interpolation is linear in each cell: T is continuous and its
gradient is piecewise smooth.
"""

from __future__ import annotations

import math

import torch
from torch import nn

__all__ = ["MultiResolutionGrid", "grid_resolutions", "PRIMES"]

PRIMES = (1, 2654435761, 805459861, 3674653429, 2097192037, 1434869437, 2165219737, 1674653429, 3344651749)


def grid_resolutions(levels: int, base: int, growth: float) -> list[int]:
    """Cells per axis of each level: ``base * growth**l``, rounded down, strictly increasing."""
    out: list[int] = []
    for level in range(levels):
        r = int(math.floor(base * growth ** level))
        out.append(max(r, out[-1] + 1 if out else 1))
    return out


class MultiResolutionGrid(nn.Module):
    """``(B, dof)`` normalized configurations in [-0.5, 0.5] -> ``(B, levels * features)``."""

    def __init__(self, dof: int, *, levels: int, base_resolution: int, growth: float, features: int,
                 table_size: int, generator: torch.Generator | None = None):
        super().__init__()
        if dof > len(PRIMES):
            raise ValueError(f"feature grids support up to {len(PRIMES)} joints, not {dof}")
        self.dof, self.features = dof, features
        self.resolutions = grid_resolutions(levels, base_resolution, growth)
        corners = torch.tensor([[(c >> d) & 1 for d in range(dof)] for c in range(2 ** dof)], dtype=torch.long)
        self.register_buffer("corners", corners, persistent=False)  # (2^dof, dof) of 0/1
        tables, hashed = [], []
        for r in self.resolutions:
            dense = (r + 1) ** dof
            size = min(dense, table_size)
            hashed.append(dense > table_size)
            t = (torch.rand(size, features, generator=generator) * 2 - 1) * 1e-4
            tables.append(nn.Parameter(t))
        self.tables = nn.ParameterList(tables)
        self.hashed = hashed

    @property
    def out_features(self) -> int:
        return len(self.resolutions) * self.features

    def _index(self, cell: torch.Tensor, r: int, size: int, hashed: bool) -> torch.Tensor:
        """Flat table index of integer vertex coordinates ``(..., dof)``."""
        if not hashed:
            strides = torch.tensor([(r + 1) ** d for d in range(self.dof)], dtype=torch.long, device=cell.device)
            return (cell * strides).sum(-1)
        h = torch.zeros(cell.shape[:-1], dtype=torch.long, device=cell.device)
        for d in range(self.dof):
            h = h ^ (cell[..., d] * PRIMES[d])
        return h % size

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        u = (x + 0.5).clamp(0.0, 1.0)
        out = []
        for r, table, hashed in zip(self.resolutions, self.tables, self.hashed):
            pos = u * r
            base = torch.clamp(pos.detach().floor(), max=r - 1).long()  # (B, dof)
            frac = pos - base.to(pos.dtype)  # (B, dof), carries the gradient in x
            cell = base.unsqueeze(1) + self.corners  # (B, C, dof)
            idx = self._index(cell, r, table.shape[0], hashed)  # (B, C)
            bits = self.corners.to(frac.dtype)  # (C, dof)
            f = frac.unsqueeze(1)
            weight = torch.prod(bits * f + (1 - bits) * (1 - f), dim=-1)  # (B, C)
            out.append(torch.einsum("bc,bcf->bf", weight, table[idx]))
        return torch.cat(out, dim=-1)
