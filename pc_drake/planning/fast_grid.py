"""``model.grid_encoding.MultiResolutionGrid`` in NumPy (float64), with its gradient in the input:
the feature grids of a ``TimeField`` for ``fast_field.NumpyTimeField``. Tested against torch autograd
(``tests/test_grid_encoding.py``)."""

from __future__ import annotations

import numpy as np

from pc_drake.model.grid_encoding import PRIMES

__all__ = ["NumpyGrid"]


class NumpyGrid:
    """Features ``(B, levels * features)`` of normalized rows, and the chain rule back to the rows."""

    def __init__(self, grid):
        self.dof, self.features = grid.dof, grid.features
        self.resolutions = list(grid.resolutions)
        self.hashed = list(grid.hashed)
        self.tables = [t.detach().cpu().double().numpy().copy() for t in grid.tables]
        self.bits = np.array([[(c >> d) & 1 for d in range(self.dof)] for c in range(2 ** self.dof)], dtype=np.int64)
        self.primes = np.array(PRIMES[: self.dof], dtype=np.uint64)

    def _index(self, cell: np.ndarray, r: int, size: int, hashed: bool) -> np.ndarray:
        if not hashed:
            return cell @ (r + 1) ** np.arange(self.dof, dtype=np.int64)
        h = np.zeros(cell.shape[:-1], dtype=np.uint64)
        for d in range(self.dof):
            h ^= cell[..., d].astype(np.uint64) * self.primes[d]  # wraps modulo 2^64 as torch's int64 does
        return (h.view(np.int64) % size).astype(np.int64)

    def forward(self, x: np.ndarray):
        """Features ``(B, L * F)`` and the cache ``backward`` needs."""
        u = np.clip(x + 0.5, 0.0, 1.0)
        inside = (x + 0.5 >= 0.0) & (x + 0.5 <= 1.0)  # beyond the box the clamp passes no gradient (as torch.clamp)
        out, cache = [], []
        for r, table, hashed in zip(self.resolutions, self.tables, self.hashed):
            pos = u * r
            base = np.minimum(np.floor(pos), r - 1).astype(np.int64)
            frac = pos - base
            idx = self._index(base[:, None, :] + self.bits, r, len(table), hashed)  # (B, C)
            factors = np.where(self.bits == 1, frac[:, None, :], 1.0 - frac[:, None, :])  # (B, C, dof)
            weight = factors.prod(-1)
            corner = table[idx]  # (B, C, F)
            out.append(np.einsum("bc,bcf->bf", weight, corner))
            cache.append((r, factors, corner))
        return np.concatenate(out, axis=1), (cache, inside)

    def backward(self, grad: np.ndarray, cache) -> np.ndarray:
        """d(features . grad)/dx ``(B, dof)`` for ``grad`` ``(B, L * F)``."""
        levels, inside = cache
        gx = np.zeros((len(grad), self.dof))
        sign = np.where(self.bits == 1, 1.0, -1.0)  # d factor / d frac
        for k, (r, factors, corner) in enumerate(levels):
            g = grad[:, k * self.features:(k + 1) * self.features]
            along = np.einsum("bcf,bf->bc", corner, g)  # (B, C): each corner's feature along the gradient
            for d in range(self.dof):
                others = np.delete(factors, d, axis=2).prod(-1) if self.dof > 1 else np.ones(factors.shape[:2])
                gx[:, d] += r * (along * sign[:, d] * others).sum(1)
        return gx * inside
