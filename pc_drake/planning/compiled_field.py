"""The descent compiled with numba: ``NumpyTimeField``'s network and ``descent.bidirectional_descent``'s
loop in one machine-code function, for the few rows of single-query planning.

For one query the NumPy path spends most of each descent step dispatching ~100 small array
operations; here the forward pass, the hand-written backward pass (the same as ``fast_field``'s),
the velocity and the step are one loop with no Python in it. The weights are packed once per model
(blocks of equal width stacked into 3-D arrays); a field with feature grids (``model.grid_encoding``) passes its
levels' tables concatenated into one array with each level's offset, resolution and size. Tested against
``NumpyTimeField`` and
``descent.bidirectional_descent`` (``tests/test_compiled_field.py``). numba is optional: without it
(or for another network shape) the planner uses the NumPy path.
"""

from __future__ import annotations

import numpy as np

from pc_drake.planning.descent import DescentResult

__all__ = ["KERNEL_VERSION", "available", "compiled_before", "mark_compiled", "CompiledTimeField"]

try:  # pragma: no cover - exercised where numba is installed (the default install)
    import numba

    _HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _HAVE_NUMBA = False

_EPS = 1e-12
KERNEL_VERSION = "grids-nogil-elu"
"""The kernel's version: in the compile marker (a changed kernel compiles again, and says so) and in the
benchmark records' model hash (``benchmark.methods.neural_model_sha256``: a change of its arithmetic, which
moves the paths of descents that wander by round-off, reruns the records)."""


def available() -> bool:
    """Whether numba is installed."""
    return _HAVE_NUMBA


def _marker(precision: str) -> str:
    """A file beside numba's cache index that says the descent was compiled for ``precision``
    (numba caches each precision's machine code separately, in one index)."""
    return f"{_descend._cache._cache_file._index_path}.pc_drake-{KERNEL_VERSION}-{np.dtype(precision).name}"


def compiled_before(precision: str = "float64") -> bool:
    """Whether numba's on-disk cache holds the descent for this network precision already (a first
    use compiles it: about 40 s)."""
    import os

    try:
        return os.path.exists(_marker(precision))
    except AttributeError:  # another numba version's internals (or no numba): say nothing is known
        return False


def mark_compiled(precision: str) -> None:
    """Record that the descent for ``precision`` is in numba's cache (``compiled_before``)."""
    try:
        with open(_marker(precision), "a"):
            pass
    except (AttributeError, OSError):  # no cache to mark: the notice is shown again next time
        pass


def _njit(fn):
    # without the GIL: the planner's worker threads run the descent side by side
    return numba.njit(cache=True, fastmath=False, nogil=True)(fn) if _HAVE_NUMBA else fn


_EXPM1_HALVINGS = 8
"""``_expm1_neg`` takes expm1 at ``v / 2**8`` and doubles back (|v / 256| <= 0.41 for v >= -104)."""


@_njit
def _expm1_neg(v):
    """expm1(v) for v <= 0 in float64 arithmetic without a library call, so that the loops around it
    vectorize (numba has no vector expm1 here): the Taylor series to the 13th power at w = v / 256
    (truncation below 1e-16 relative), then expm1(2w) = expm1(w) (expm1(w) + 2) eight times, which
    keeps the relative error small near 0, where exp(v) - 1 would cancel. Relative error below 2e-15
    (``tests/test_compiled_field.py``); below -104, where exp(v) underflows float32 far below its
    resolution at 1, the value is that at -104."""
    w = max(v, -104.0) * (1.0 / (1 << _EXPM1_HALVINGS))
    e = w * (1.0 + w * (1.0 / 2 + w * (1.0 / 6 + w * (1.0 / 24 + w * (1.0 / 120 + w * (1.0 / 720 + w * (
        1.0 / 5040 + w * (1.0 / 40320 + w * (1.0 / 362880 + w * (1.0 / 3628800 + w * (1.0 / 39916800 + w * (
            1.0 / 479001600 + w * (1.0 / 6227020800)))))))))))))
    for _ in range(_EXPM1_HALVINGS):
        e = e * (e + 2.0)
    return e


@_njit
def _act(x, kind):
    y = np.empty_like(x)
    d = np.empty_like(x)
    if kind == 0:  # elu, branch-free in the inner loop (it vectorizes)
        for i in range(x.shape[0]):
            for j in range(x.shape[1]):
                v = np.float64(x[i, j])
                e = x.dtype.type(_expm1_neg(min(v, 0.0)))  # rounded to the network's precision first
                pos = v > 0.0
                y[i, j] = v if pos else e
                d[i, j] = 1.0 if pos else np.float64(e) + 1.0
        return y, d
    for i in range(x.shape[0]):  # softplus, beta 10, linear above 20 (torch's threshold)
        for j in range(x.shape[1]):
            v = x[i, j]
            b = 10.0 * v
            if b > 20.0:
                y[i, j], d[i, j] = v, 1.0
            else:
                y[i, j] = np.log1p(np.exp(b)) / 10.0
                d[i, j] = 1.0 / (1.0 + np.exp(-b))
    return y, d


SMALL_ROWS = 16
"""Products of up to this many rows are plain loops: for the two rows of one query a BLAS call costs
about three times the arithmetic (``benchmarks/probes/descent_backends.py``)."""


@_njit
def _mm(x, w):
    if x.shape[0] > SMALL_ROWS:
        return np.ascontiguousarray(x) @ w
    n, k = x.shape
    m = w.shape[1]
    out = np.zeros((n, m), w.dtype)
    for r in range(n):
        for i in range(k):
            a = x[r, i]
            for o in range(m):  # contiguous: vectorized
                out[r, o] += a * w[i, o]
    return out


@_njit
def _lin(x, wt, b):
    out = _mm(x, wt)
    for r in range(out.shape[0]):
        for o in range(out.shape[1]):
            out[r, o] += b[o]
    return out


@_njit
def _blocks(h, t1, b1, t2, b2, kind):
    """Residual blocks forward: the output and each block's activation slopes (for the backward)."""
    n = t1.shape[0]
    d1s = np.empty((n, h.shape[0], h.shape[1]), h.dtype)
    dys = np.empty((n, h.shape[0], h.shape[1]), h.dtype)
    for j in range(n):
        a1, d1 = _act(_lin(h, t1[j], b1[j]), kind)
        h, dy = _act(h + _lin(a1, t2[j], b2[j]), kind)
        d1s[j] = d1
        dys[j] = dy
    return h, d1s, dys

@_njit
def _grid_cell(x, lvl, grid, frac, base):
    """Level ``lvl``'s cell of row ``x``: fills ``base`` (the cell's lowest vertex) and ``frac`` (the
    position in it), as ``fast_grid.NumpyGrid.forward``."""
    _, res, _, _, _, _ = grid
    r = res[lvl]
    for d in range(x.shape[0]):
        pos = min(1.0, max(0.0, x[d] + 0.5)) * r
        b = min(np.floor(pos), r - 1.0)
        base[d] = np.int64(b)
        frac[d] = pos - b


@_njit
def _grid_index(base, corner, lvl, grid):
    """Table row of the vertex ``base + bits(corner)`` of level ``lvl`` (dense or hashed,
    ``MultiResolutionGrid._index``: uint64 products xor-ed, wrapping as int64, then a floor modulo)."""
    _, res, offset, size, hashed, primes = grid
    dof = base.shape[0]
    if hashed[lvl]:
        h = np.uint64(0)
        for d in range(dof):
            h ^= np.uint64(base[d] + ((corner >> d) & 1)) * primes[d]
        return offset[lvl] + np.int64(h) % size[lvl]
    idx = 0
    stride = 1
    for d in range(dof):
        idx += (base[d] + ((corner >> d) & 1)) * stride
        stride *= res[lvl] + 1
    return offset[lvl] + idx


@_njit
def _grid_forward(x2, grid):
    """Feature-grid features ``(rows, levels * features)`` of rows ``x2``."""
    table, res, _, _, _, _ = grid
    rows, dof = x2.shape
    levels, nf = res.shape[0], table.shape[1]
    out = np.zeros((rows, levels * nf), x2.dtype)
    base = np.empty(dof, np.int64)
    frac = np.empty(dof)
    for i in range(rows):
        for lvl in range(levels):
            _grid_cell(x2[i], lvl, grid, frac, base)
            for corner in range(2 ** dof):
                w = 1.0
                for d in range(dof):
                    w *= frac[d] if (corner >> d) & 1 else 1.0 - frac[d]
                row = _grid_index(base, corner, lvl, grid)
                for f in range(nf):
                    out[i, lvl * nf + f] += w * table[row, f]
    return out


@_njit
def _grid_backward(x2, grad, grid):
    """d(features . grad)/dx ``(rows, dof)`` for ``grad`` ``(rows, levels * features)`` (no gradient
    through the clamp beyond the box, as ``torch.clamp``)."""
    table, res, _, _, _, _ = grid
    rows, dof = x2.shape
    levels, nf = res.shape[0], table.shape[1]
    gx = np.zeros((rows, dof), x2.dtype)
    base = np.empty(dof, np.int64)
    frac = np.empty(dof)
    for i in range(rows):
        for lvl in range(levels):
            _grid_cell(x2[i], lvl, grid, frac, base)
            r = res[lvl]
            for corner in range(2 ** dof):
                row = _grid_index(base, corner, lvl, grid)
                along = 0.0
                for f in range(nf):
                    along += table[row, f] * grad[i, lvl * nf + f]
                for d in range(dof):
                    others = 1.0
                    for e in range(dof):
                        if e != d:
                            others *= frac[e] if (corner >> e) & 1 else 1.0 - frac[e]
                    sign = 1.0 if (corner >> d) & 1 else -1.0
                    gx[i, d] += r * along * sign * others
        for d in range(dof):
            if x2[i, d] + 0.5 < 0.0 or x2[i, d] + 0.5 > 1.0:
                gx[i, d] = 0.0
    return gx


@_njit
def _forward_grad(x2, params, kind, smooth, v_max):
    """tau and dtau/ds, dtau/dg for rows ``x2`` = [s rows; g rows] (``fast_field._forward``).
    ``params``: see ``CompiledTimeField``; ``*t`` are transposed copies (for the forward pass)."""
    (freqs, freqs_t, ei_w, ei_t, ei_b, eb_w1, eb_t1, eb_b1, eb_w2, eb_t2, eb_b2, eo_w, eo_t, eo_b,
     gi_w, gi_t, gi_b, gb_w1, gb_t1, gb_b1, gb_w2, gb_t2, gb_b2, gm_w, gm_t, gm_b, go_w, go_b, grid) = params
    rows, dof = x2.shape
    b = rows // 2
    k = freqs.shape[1]
    n_grid = grid[1].shape[0] * grid[0].shape[1]
    sp = np.empty((rows, k), x2.dtype)
    cp = np.empty((rows, k), x2.dtype)
    z = np.empty((rows, dof + 2 * k + n_grid), x2.dtype)
    z[:, :dof] = x2
    if k > 0:
        p = _mm(x2, freqs)
        sp[:] = np.sin(p)
        cp[:] = np.cos(p)
        z[:, dof:dof + k] = sp
        z[:, dof + k:dof + 2 * k] = cp
    if n_grid > 0:
        z[:, dof + 2 * k:] = _grid_forward(x2, grid)
    h, d0 = _act(_lin(z, ei_t, ei_b), kind)
    h, e_d1, e_dy = _blocks(h, eb_t1, eb_b1, eb_t2, eb_b2, kind)
    n_eb = eb_w1.shape[0]
    f = _lin(h, eo_t, eo_b)
    width = f.shape[1]
    x = np.empty((b, 2 * width), x2.dtype)
    wh0 = np.empty((b, width), x2.dtype)
    wl0 = np.empty((b, width), x2.dtype)
    for i in range(b):
        for j in range(width):
            fs, fg = f[i, j], f[b + i, j]
            if smooth:
                a, c = 10.0 * fs, 10.0 * fg
                m = max(a, c)
                ea, ec = np.exp(a - m), np.exp(c - m)
                x[i, j] = (m + np.log(ea + ec)) / 10.0
                wh0[i, j] = ea / (ea + ec)
                mn = max(-a, -c)
                ea2, ec2 = np.exp(-a - mn), np.exp(-c - mn)
                x[i, width + j] = -(mn + np.log(ea2 + ec2)) / 10.0
                wl0[i, j] = ea2 / (ea2 + ec2)
            elif fs >= fg:
                x[i, j], x[i, width + j], wh0[i, j], wl0[i, j] = fs, fg, 1.0, 0.0
            else:
                x[i, j], x[i, width + j], wh0[i, j], wl0[i, j] = fg, fs, 0.0, 1.0
    h, g0 = _act(_lin(x, gi_t, gi_b), kind)
    h, g_d1, g_dy = _blocks(h, gb_t1, gb_b1, gb_t2, gb_b2, kind)
    n_gb = gb_w1.shape[0]
    h2, g1 = _act(_lin(h, gm_t, gm_b), kind)
    tau = np.empty(b, x2.dtype)
    grad = np.empty((b, go_w.shape[1]), x2.dtype)
    for i in range(b):
        out = go_b[0]
        for j in range(go_w.shape[1]):
            out += h2[i, j] * go_w[0, j]
        sig = 1.0 / (1.0 + np.exp(-0.1 * out))
        tau[i] = v_max * sig
        gy = v_max * 0.1 * sig * (1.0 - sig)
        for j in range(go_w.shape[1]):
            grad[i, j] = gy * go_w[0, j] * g1[i, j]
    grad = _mm(grad, gm_w)
    for j in range(n_gb - 1, -1, -1):
        gg = grad * g_dy[j]
        grad = gg + _mm(_mm(gg, gb_w2[j]) * g_d1[j], gb_w1[j])
    grad = _mm(grad * g0, gi_w)
    gf = np.empty((rows, width), x2.dtype)
    for i in range(b):
        for j in range(width):
            ghi, glo = grad[i, j], grad[i, width + j]
            gf[i, j] = ghi * wh0[i, j] + glo * wl0[i, j]
            gf[b + i, j] = ghi * (1.0 - wh0[i, j]) + glo * (1.0 - wl0[i, j])
    gf = _mm(gf, eo_w)
    for j in range(n_eb - 1, -1, -1):
        gg = gf * e_dy[j]
        gf = gg + _mm(_mm(gg, eb_w2[j]) * e_d1[j], eb_w1[j])
    gf = _mm(gf * d0, ei_w)
    gx = np.ascontiguousarray(gf[:, :dof])
    if k > 0:
        gx = gx + _mm(gf[:, dof:dof + k] * cp - gf[:, dof + k:dof + 2 * k] * sp, freqs_t)
    if n_grid > 0:
        gx = gx + _grid_backward(x2, np.ascontiguousarray(gf[:, dof + 2 * k:]), grid)
    return tau, gx[:b], gx[b:]


@_njit
def _value_and_grad(xs, xg, params, kind, smooth, v_max):
    b = xs.shape[0]
    x2 = np.empty((2 * b, xs.shape[1]), xs.dtype)
    x2[:b] = xs
    x2[b:] = xg
    tau, gts, gtg = _forward_grad(x2, params, kind, smooth, v_max)
    d = xg - xs
    T = np.empty(b, xs.dtype)
    gs = np.empty_like(xs)
    gg = np.empty_like(xs)
    for i in range(b):
        n = np.sqrt(np.sum(d[i] * d[i]))
        T[i] = n / tau[i]
        unit = d[i] / max(n, _EPS)
        gs[i] = -unit / tau[i] - (n / tau[i] ** 2) * gts[i]
        gg[i] = unit / tau[i] - (n / tau[i] ** 2) * gtg[i]
    return T, gs, gg


@_njit
def _velocity(grad):
    v = np.empty_like(grad)
    for i in range(grad.shape[0]):
        norm2 = max(np.sum(grad[i] * grad[i]), _EPS)
        row = -grad[i] / norm2
        v[i] = row / max(np.sqrt(np.sum(row * row)), 1.0)
    return v


@_njit
def _descend(xs, xg, params, kind, smooth, v_max, alpha, tol, max_iters, patience):
    """``descent.bidirectional_descent``, step for step."""
    batch, dof = xs.shape
    s, g = xs.copy(), xg.copy()
    starts = np.empty((max_iters + 1, batch, dof))
    goals = np.empty((max_iters + 1, batch, dof))
    starts[0], goals[0] = s, g
    iterations = np.zeros(batch, dtype=np.int64)
    converged = np.zeros(batch, dtype=np.bool_)
    active = np.ones(batch, dtype=np.bool_)
    best_gap = np.empty(batch)
    best_it = np.zeros(batch, dtype=np.int64)
    for i in range(batch):
        gap = np.sqrt(np.sum((g[i] - s[i]) ** 2))
        best_gap[i] = gap
        converged[i] = gap < tol
        active[i] = not converged[i]
    steps = 0
    dt = params[0].dtype  # the network's precision; the states stay float64
    for it in range(1, max_iters + 1):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        _, gs, gg = _value_and_grad(s[idx].astype(dt), g[idx].astype(dt), params, kind, smooth, v_max)
        vs, vg = _velocity(gs), _velocity(gg)
        for m in range(idx.size):
            i = idx[m]
            for j in range(dof):
                s[i, j] = min(0.5, max(-0.5, s[i, j] + alpha * vs[m, j]))
                g[i, j] = min(0.5, max(-0.5, g[i, j] + alpha * vg[m, j]))
            iterations[i] = it
            gap_now = np.sqrt(np.sum((g[i] - s[i]) ** 2))
            done = gap_now < tol
            if done:
                converged[i] = True
            if gap_now < best_gap[i] - 0.25 * alpha:
                best_gap[i] = gap_now
                best_it[i] = it
            if done or (it - best_it[i]) > patience:
                active[i] = False
        starts[it], goals[it] = s, g
        steps = it
    return starts[:steps + 1], goals[:steps + 1], iterations, converged


_ACTIVATIONS = {"elu": 0, "softplus": 1}


class CompiledTimeField:
    """A ``NumpyTimeField``'s weights packed for the compiled descent."""

    def __init__(self, field, dtype=np.float64):
        if not _HAVE_NUMBA:
            raise RuntimeError("numba is not installed")
        cfg = field.config
        self.kind = _ACTIVATIONS[cfg.activation]
        self.smooth = bool(cfg.smooth_symmetric)
        self.v_max = float(field.v_max)

        self.dtype = np.dtype(dtype)

        def c(a):
            return np.ascontiguousarray(a, dtype=self.dtype)

        def linear(w_b):
            w, b = w_b
            return c(w), c(w.T), c(b)

        def stacked(blocks, which):
            if not blocks:
                return c(np.zeros((0, 1, 1))), c(np.zeros((0, 1, 1))), c(np.zeros((0, 1)))
            w = np.stack([blk[which][0] for blk in blocks])
            return c(w), c(np.transpose(w, (0, 2, 1))), c(np.stack([blk[which][1] for blk in blocks]))

        freqs = c(field.freqs)
        self.params = (freqs, c(freqs.T), *linear(field.enc_in), *stacked(field.enc_blocks, 0),
                       *stacked(field.enc_blocks, 1), *linear(field.enc_out), *linear(field.gen_in),
                       *stacked(field.gen_blocks, 0), *stacked(field.gen_blocks, 1), *linear(field.gen_mid),
                       c(field.gen_out[0]), c(field.gen_out[1]), self._pack_grid(field.grid, cfg.dof))

    def _pack_grid(self, grid, dof: int):
        """The feature grids as (tables concatenated, resolutions, offsets, sizes, hashed, primes);
        zero levels for a field without them."""
        if grid is None:
            empty = np.zeros(0, np.int64)
            return (np.zeros((0, 1), self.dtype), empty, empty, empty, empty, np.zeros(dof, np.uint64))
        sizes = np.array([len(t) for t in grid.tables], np.int64)
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        return (np.ascontiguousarray(np.concatenate(grid.tables), dtype=self.dtype),
                np.array(grid.resolutions, np.int64), offsets, sizes, np.array(grid.hashed, np.int64),
                np.ascontiguousarray(grid.primes, dtype=np.uint64))

    def value_and_grad(self, xs, xg):
        """T ``(B,)`` and dT/ds, dT/dg ``(B, dof)`` (``NumpyTimeField.value_and_grad``)."""
        return _value_and_grad(np.ascontiguousarray(xs, dtype=self.dtype), np.ascontiguousarray(xg, dtype=self.dtype),
                               self.params, self.kind, self.smooth, self.v_max)

    def descend(self, xs, xg, *, alpha: float, tol: float, max_iters: int, patience: int):
        """``descent.bidirectional_descent``'s ``DescentResult``, from one compiled loop."""

        starts, goals, iterations, converged = _descend(
            np.ascontiguousarray(xs, dtype=float), np.ascontiguousarray(xg, dtype=float), self.params, self.kind,
            self.smooth, self.v_max, float(alpha), float(tol), int(max_iters), int(patience))
        return DescentResult(start_branch=starts, goal_branch=goals, iterations=iterations, converged=converged)
