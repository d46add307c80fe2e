"""The shape-aware distance field (SADF) networks.

Rigid SADF Phi_e(P, H): the sparse cloud P (32 body-frame surface points) is placed by the
pose H; each world point gets a distance feature g_i from a small MLP over Fourier features of
its position (the environment is baked into the weights: one network per environment); a
point-distance head reads g_i -> the environment's signed distance at that point (loss L_d);
a shape encoder gives each sparse point a local shape feature f_i from the dense cloud
(computed once per shape); the SADF head reads [g_i, f_i] -> e_i, and the shape's distance is
a soft minimum over the points (loss L_SADF).

The shape encoder (``ShapeEncoder``) is a local PointNet: for each sparse point, its k nearest
dense points (relative coordinates) pass a shared MLP and are max-pooled, and a global
max-pooled feature of the whole cloud is appended. The paper uses GenSDF's pretrained
tri-plane encoder, which cannot be downloaded here; ours is pretrained on the robots' own links
and random primitives to predict the shape's unsigned distance at points near each sparse
point from that point's feature (``pretrain_encoder``), then frozen.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import torch
from torch import nn

__all__ = ["SADFConfig", "ShapeEncoder", "SADFNet", "softmin"]


@dataclass
class SADFConfig:
    sparse_points: int = 32
    dense_points: int = 1024
    neighbours: int = 16
    """Dense points around each sparse point that the shape encoder looks at."""
    shape_dim: int = 16
    width: int = 64
    fourier_features: int = 24
    fourier_scale: float = 1.5
    """Std of the positional frequencies (1/m)."""
    temperature: float = 0.01
    """Soft-min temperature over the points (m)."""
    point_encoding: Literal["grid", "mlp"] = "grid"
    """'mlp': the paper's per-point MLP over Fourier features of the position; 'grid': a learned
    feature grid over the workspace, trilinearly interpolated (the environment is static, so
    its features can live in space: far cheaper per point on a CPU)."""
    grid_cell: float = 0.05
    grid_channels: int = 8
    bounds: list | None = None
    """Workspace box [[x, y, z] low, high] of the grid (set by the trainer from the data)."""
    seed: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


def softmin(values: torch.Tensor, temperature: float, dim: int = -1) -> torch.Tensor:
    return -temperature * torch.logsumexp(-values / temperature, dim=dim)


def _mlp(sizes, act=nn.ELU):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(act())
    return nn.Sequential(*layers)


class ShapeEncoder(nn.Module):
    def __init__(self, config: SADFConfig):
        super().__init__()
        self.k = config.neighbours
        self.local = _mlp([3, 32, 32], nn.ReLU)
        self.glob = _mlp([3, 32, 32], nn.ReLU)
        self.out = _mlp([64, 32, config.shape_dim], nn.ReLU)
        self.head = _mlp([config.shape_dim + 3, 32, 1], nn.ReLU)  # pretraining: local unsigned distance

    def forward(self, dense: torch.Tensor, sparse: torch.Tensor) -> torch.Tensor:
        """``dense (S, N, 3)``, ``sparse (S, P, 3)`` (body frame) -> features ``(S, P, shape_dim)``."""
        d = torch.cdist(sparse, dense)  # (S, P, N)
        idx = d.topk(self.k, dim=-1, largest=False).indices  # (S, P, k)
        s, p, _ = idx.shape
        neigh = torch.gather(dense.unsqueeze(1).expand(s, p, -1, 3), 2, idx.unsqueeze(-1).expand(-1, -1, -1, 3))
        local = self.local(neigh - sparse.unsqueeze(2)).max(dim=2).values  # (S, P, 32)
        centre = dense.mean(dim=1, keepdim=True)
        glob = self.glob(dense - centre).max(dim=1).values  # (S, 32)
        return self.out(torch.cat([local, glob.unsqueeze(1).expand(-1, p, -1)], -1))

    def local_distance(self, features: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
        """Pretraining head: unsigned distance to the shape at sparse point + offset ``(..., 3)``."""
        return self.head(torch.cat([features, offsets], -1)).squeeze(-1)


class GridFeatures(nn.Module):
    """A learned ``channels``-dimensional feature grid over an axis-aligned box."""

    def __init__(self, lo, hi, cell: float, channels: int):
        super().__init__()
        lo, hi = torch.as_tensor(lo, dtype=torch.float32), torch.as_tensor(hi, dtype=torch.float32)
        n = torch.clamp(torch.ceil((hi - lo) / cell).long() + 1, min=2)
        self.register_buffer("lo", lo)
        self.register_buffer("hi", lo + (n - 1).float() * cell)
        # grid_sample's layout: (1, C, D=z, H=y, W=x), sampled at (x, y, z) in [-1, 1]
        self.grid = nn.Parameter(0.01 * torch.randn(1, channels, int(n[2]), int(n[1]), int(n[0])))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        u = 2.0 * (x - self.lo) / (self.hi - self.lo) - 1.0
        flat = u.reshape(1, -1, 1, 1, 3)
        out = torch.nn.functional.grid_sample(self.grid, flat, mode="bilinear", padding_mode="border",
                                              align_corners=True)
        return out.reshape(self.grid.shape[1], -1).T.reshape(*x.shape[:-1], self.grid.shape[1])


class SADFNet(nn.Module):
    """One environment's SADF (see module docs)."""

    def __init__(self, config: SADFConfig):
        super().__init__()
        self.config = config
        g = torch.Generator().manual_seed(config.seed)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(config.seed)
            freqs = torch.randn(3, config.fourier_features, generator=g) * config.fourier_scale
            self.register_buffer("freqs", 2 * math.pi * freqs)
            w = config.width
            self.encoder = ShapeEncoder(config)
            if config.point_encoding == "grid":
                if config.bounds is None:
                    raise ValueError("a grid SADF needs config.bounds (the workspace box)")
                self.grid = GridFeatures(config.bounds[0], config.bounds[1], config.grid_cell, config.grid_channels)
                feat = config.grid_channels
                self.point = _mlp([feat, 16])
                feat = 16
            elif config.point_encoding == "mlp":
                self.point = _mlp([3 + 2 * config.fourier_features, w, w, w])
                feat = w
            else:
                raise ValueError(f"point_encoding must be 'grid' or 'mlp', got {config.point_encoding!r}")
            self.point_head = nn.Linear(feat, 1)
            self.feat = feat
            # the SADF head is Linear([g, f, d]) -> ELU -> Linear; its f-part is a per-point
            # constant of a shape (``shape_bias``), computed once per shape like f itself
            self.sadf_in = nn.Linear(feat + config.shape_dim + 1, 32)
            self.sadf_act = nn.ELU()
            self.sadf_out = nn.Linear(32, 1)

    def point_features(self, x: torch.Tensor) -> torch.Tensor:
        if self.config.point_encoding == "grid":
            return self.point(self.grid(x))
        proj = x @ self.freqs
        return self.point(torch.cat([x, torch.sin(proj), torch.cos(proj)], -1))

    def shape_bias(self, shape_features: torch.Tensor) -> torch.Tensor:
        """The SADF head's first layer applied to the shape features (plus its bias): ``(..., P, 32)``."""
        w = self.sadf_in.weight[:, self.feat:self.feat + self.config.shape_dim]
        return shape_features @ w.T + self.sadf_in.bias

    def _folded_head(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Grid encoding: the point layer, the point-distance head and the SADF head's first layer
        are all affine in the interpolated grid features, so they fold into one ``(C, 32)`` map."""
        point, head, w = self.point[0], self.point_head, self.sadf_in.weight
        wg, wd = w[:, :self.feat], w[:, -1]  # (32, 16), (32,)
        a = point.weight.T  # (C, 16)
        weight = a @ wg.T + (a @ head.weight.T) * wd  # (C, 32)
        bias = point.bias @ wg.T + (point.bias @ head.weight.T + head.bias) * wd  # (32,)
        return weight, bias

    def shape_distance(self, points_world: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        """The shape distance of ``forward`` alone (inference: no per-point distances), with the
        grid encoding's affine layers folded: ``points_world (..., P, 3)``, ``bias`` broadcast to
        ``(..., P, 32)`` -> ``(...)``."""
        if self.config.point_encoding != "grid":
            return self.forward(points_world, bias=bias)[0]
        weight, b = self._folded_head()
        h = self.grid(points_world) @ weight
        h += b
        h += bias
        e = torch.nn.functional.elu_(h) @ self.sadf_out.weight[0] + self.sadf_out.bias[0]
        return softmin(e, self.config.temperature)

    def forward(self, points_world: torch.Tensor, shape_features: torch.Tensor | None = None, *,
                bias: torch.Tensor | None = None):
        """``points_world (..., P, 3)`` with ``shape_features (..., P, F)`` or their precomputed
        ``bias = shape_bias(features)`` (broadcast) -> (shape distance ``(...)``, per-point
        environment distance ``(..., P)``)."""
        if bias is None:
            bias = self.shape_bias(shape_features)
        g = self.point_features(points_world)
        d = self.point_head(g)
        w = self.sadf_in.weight
        h = g @ w[:, :self.feat].T + d * w[:, -1] + bias
        e = self.sadf_out(self.sadf_act(h)).squeeze(-1)
        return softmin(e, self.config.temperature), d.squeeze(-1)
