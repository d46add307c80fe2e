"""A NumPy copy of a trained ``TimeField`` with a hand-written backward pass: the fast path
of single-query planning on CPUs.

A descent step needs T(s, g) and its gradients for a handful of rows; in torch that is
~100 tiny kernels forward and backward whose dispatch overhead (several microseconds each)
dwarfs the arithmetic. Here the same network is evaluated with NumPy, with s and g stacked
through the encoder once, and the gradient written out layer by layer. It is tested against
torch autograd (``tests/test_fast_field.py``); ``backends.NumpyBackend`` runs the descent on it.
"""

from __future__ import annotations

import numpy as np

from pc_drake.planning.fast_grid import NumpyGrid

__all__ = ["NumpyTimeField", "velocity"]

_EPS = 1e-12


def _act(name: str):
    if name == "elu":
        def fwd(x):
            neg = np.expm1(np.minimum(x, 0.0))
            return np.where(x > 0, x, neg), np.where(x > 0, 1.0, neg + 1.0)
    elif name == "softplus":  # beta 10, torch's threshold 20 (linear above it)
        def fwd(x):
            bx = 10.0 * x
            soft = np.where(bx > 20.0, x, np.log1p(np.exp(np.minimum(bx, 20.0))) / 10.0)
            return soft, np.where(bx > 20.0, 1.0, 1.0 / (1.0 + np.exp(-np.minimum(bx, 20.0))))
    else:  # pragma: no cover - TimeFieldConfig validates this
        raise ValueError(name)
    return fwd


class NumpyTimeField:
    """T(s, g) and its gradients for normalized ``(B, dof)`` float64 arrays."""

    def __init__(self, model):
        import torch

        cfg = model.config
        self.config = cfg
        self.grid = NumpyGrid(model.grid) if getattr(model, "grid", None) is not None else None
        self.act = _act(cfg.activation)
        with torch.no_grad():
            self.freqs = model.freqs.detach().cpu().double().numpy()

            def lin(m):
                return m.weight.detach().cpu().double().numpy().copy(), m.bias.detach().cpu().double().numpy().copy()

            enc = list(model.encoder)
            self.enc_in = lin(enc[0])
            self.enc_blocks = [(lin(b.lin1), lin(b.lin2)) for b in enc[2:-1]]
            self.enc_out = lin(enc[-1])
            gen = list(model.generator)
            self.gen_in = lin(gen[0])
            self.gen_blocks = [(lin(b.lin1), lin(b.lin2)) for b in gen[2:-3]]
            self.gen_mid = lin(gen[-3])
            self.gen_out = lin(gen[-1])
        self.v_max = float(cfg.v_max)

    # -------------------------------------------------------------- pieces
    def _blocks_fwd(self, x, blocks, cache):
        for (w1, b1), (w2, b2) in blocks:
            a1, d1 = self.act(x @ w1.T + b1)
            y, dy = self.act(x + a1 @ w2.T + b2)
            cache.append((d1, dy))
            x = y
        return x

    @staticmethod
    def _blocks_bwd(grad, blocks, cache):
        for ((w1, _), (w2, _)), (d1, dy) in zip(reversed(blocks), reversed(cache)):
            g = grad * dy  # through the outer activation
            grad = g + ((g @ w2) * d1) @ w1  # skip + inner branch
        return grad

    def _encode(self, x):
        cache = {}
        parts = [x]
        if self.freqs.shape[1] > 0:
            p = x @ self.freqs
            sp, cp = np.sin(p), np.cos(p)
            parts += [sp, cp]
            cache["sin"], cache["cos"] = sp, cp
        if self.grid is not None:
            features, cache["grid"] = self.grid.forward(x)
            parts.append(features)
        z = np.concatenate(parts, axis=1) if len(parts) > 1 else x
        w, b = self.enc_in
        h, d0 = self.act(z @ w.T + b)
        cache["d0"] = d0
        blocks = []
        h = self._blocks_fwd(h, self.enc_blocks, blocks)
        cache["blocks"] = blocks
        w, b = self.enc_out
        return h @ w.T + b, cache

    def _encode_bwd(self, grad, cache, dof):
        grad = grad @ self.enc_out[0]
        grad = self._blocks_bwd(grad, self.enc_blocks, cache["blocks"])
        grad = (grad * cache["d0"]) @ self.enc_in[0]
        k = self.freqs.shape[1]
        gx = grad[:, :dof]
        if k > 0:
            gs, gc = grad[:, dof:dof + k], grad[:, dof + k:dof + 2 * k]
            gx = gx + (gs * cache["cos"] - gc * cache["sin"]) @ self.freqs.T
        if self.grid is not None:
            gx = gx + self.grid.backward(grad[:, dof + 2 * k:], cache["grid"])
        return gx

    # ----------------------------------------------------------------- API
    def tau(self, xs: np.ndarray, xg: np.ndarray) -> np.ndarray:
        return self._forward(xs, xg, need_grad=False)[0]

    def travel_time(self, xs: np.ndarray, xg: np.ndarray) -> np.ndarray:
        return np.linalg.norm(xg - xs, axis=1) / self.tau(xs, xg)

    def value_and_grad(self, xs: np.ndarray, xg: np.ndarray):
        """T ``(B,)`` and dT/ds, dT/dg ``(B, dof)``."""
        tau, grad_s_tau, grad_g_tau = self._forward(xs, xg, need_grad=True)
        d = xg - xs
        n = np.linalg.norm(d, axis=1)
        T = n / tau
        unit = d / np.maximum(n, _EPS)[:, None]
        # T = |D| / tau: dT/dx = dD/dx . D/(|D| tau) - |D|/tau^2 dtau/dx
        gs = -unit / tau[:, None] - (n / tau ** 2)[:, None] * grad_s_tau
        gg = unit / tau[:, None] - (n / tau ** 2)[:, None] * grad_g_tau
        return T, gs, gg

    def _forward(self, xs, xg, need_grad: bool):
        b = len(xs)
        dof = xs.shape[1]
        f, enc_cache = self._encode(np.concatenate([xs, xg], axis=0))
        fs, fg = f[:b], f[b:]
        if self.config.smooth_symmetric:
            st = np.stack([fs, fg]) * 10.0
            m = st.max(0)
            e = np.exp(st - m)
            hi = (m + np.log(e.sum(0))) / 10.0
            wh = e / e.sum(0)  # d hi / d (fs, fg)
            mn = (-st).max(0)
            e2 = np.exp(-st - mn)
            lo = -(mn + np.log(e2.sum(0))) / 10.0
            wl = e2 / e2.sum(0)
        else:
            mask = fs >= fg
            hi, lo = np.where(mask, fs, fg), np.where(mask, fg, fs)
        x = np.concatenate([hi, lo], axis=1)
        w, bb = self.gen_in
        h, d0 = self.act(x @ w.T + bb)
        blocks = []
        h = self._blocks_fwd(h, self.gen_blocks, blocks)
        w, bb = self.gen_mid
        h2, d1 = self.act(h @ w.T + bb)
        w, bb = self.gen_out
        y = (h2 @ w.T + bb)[:, 0]
        sig = 1.0 / (1.0 + np.exp(-0.1 * y))
        tau = self.v_max * sig
        if not need_grad:
            return tau, None, None
        gy = (self.v_max * 0.1 * sig * (1 - sig))[:, None]  # dtau/dy
        g = (gy @ self.gen_out[0]) * d1
        g = g @ self.gen_mid[0]
        g = self._blocks_bwd(g, self.gen_blocks, blocks)
        g = (g * d0) @ self.gen_in[0]
        w_ = g.shape[1] // 2
        ghi, glo = g[:, :w_], g[:, w_:]
        if self.config.smooth_symmetric:
            gfs = ghi * wh[0] + glo * wl[0]
            gfg = ghi * wh[1] + glo * wl[1]
        else:
            gfs = np.where(mask, ghi, glo)
            gfg = np.where(mask, glo, ghi)
        gx = self._encode_bwd(np.concatenate([gfs, gfg], axis=0), enc_cache, dof)
        return tau, gx[:b], gx[b:]


def velocity(grad):
    """The descent velocity ``-grad / |grad|^2`` per row, its norm capped at 1 (``model.velocity``)."""
    norm2 = np.maximum((grad * grad).sum(1, keepdims=True), _EPS)
    v = -grad / norm2
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1.0)
