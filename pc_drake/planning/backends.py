"""Field backends: one interface to a time field for the descent and the planner.

A backend answers ``travel_time(xs, xg)`` and ``velocities(xs, xg)`` on normalized NumPy rows and
``descend(...)`` (the descent loop of ``planning.descent`` over its own velocities; the compiled
backend runs that loop as one numba function). Three kinds (``BACKENDS``):

- ``torch``: the model itself, gradients by autograd (any device; the form a custom field has);
- ``numpy``: ``fast_field.NumpyTimeField``, the network and its backward pass written in NumPy,
  faster than torch for the few rows of single queries;
- ``compiled``: ``compiled_field.CompiledTimeField``, that network and the loop compiled with numba.

``FieldBackends`` builds each on first use and picks one per call (``PlannerConfig.backend``).
"""

from __future__ import annotations

import sys
import threading

import numpy as np
import torch

from pc_drake.errors import ConfigurationError
from pc_drake.model.time_field import TimeField
from pc_drake.model.velocity import TorchVelocities
from pc_drake.planning.descent import bidirectional_descent
from pc_drake.planning.fast_field import NumpyTimeField, velocity

__all__ = ["TorchBackend", "NumpyBackend", "CompiledBackend", "BACKENDS", "FieldBackends"]


class _Loop:
    """``descend`` through ``planning.descent.bidirectional_descent`` on the backend's velocities."""

    def descend(self, xs, xg, *, alpha: float, tol: float, max_iters: int, patience: int):
        return bidirectional_descent(self, xs, xg, alpha=alpha, tol=tol, max_iters=max_iters, patience=patience)


class TorchBackend(TorchVelocities, _Loop):
    """A torch time field (``travel_time(xs, xg)`` on tensors), gradients by autograd."""

    name = "torch"


class NumpyBackend(_Loop):
    """A ``TimeField`` as ``fast_field.NumpyTimeField`` (float64)."""

    name = "numpy"

    def __init__(self, model):
        self.field = model if isinstance(model, NumpyTimeField) else NumpyTimeField(model)

    def travel_time(self, xs, xg) -> np.ndarray:
        return self.field.travel_time(np.asarray(xs, float), np.asarray(xg, float))

    def velocities(self, xs, xg) -> tuple[np.ndarray, np.ndarray]:
        _, gs, gg = self.field.value_and_grad(xs, xg)
        return velocity(gs), velocity(gg)


class CompiledBackend(NumpyBackend):
    """``NumpyBackend`` whose descent loop is compiled with numba (``compiled_field``)."""

    name = "compiled"

    def __init__(self, model, precision: str = "float64"):
        import pc_drake.planning.compiled_field as compiled_field  # numba loads only when needed

        super().__init__(model)
        self.compiled = compiled_field.CompiledTimeField(self.field, np.dtype(precision))
        if not compiled_field.compiled_before(precision):
            print(f"pc_drake: compiling the planner's descent ({precision}) with numba (once on this machine, "
                  "about 40 s; cached for later runs)", file=sys.stderr, flush=True)
            row = np.zeros((1, self.field.config.dof))
            self.compiled.descend(row, row, alpha=0.02, tol=0.04, max_iters=1, patience=1)  # compiles now
            self.compiled.value_and_grad(row, row)
            compiled_field.mark_compiled(precision)

    def descend(self, xs, xg, *, alpha: float, tol: float, max_iters: int, patience: int):
        return self.compiled.descend(xs, xg, alpha=alpha, tol=tol, max_iters=max_iters, patience=patience)


BACKENDS = {b.name: b for b in (TorchBackend, NumpyBackend, CompiledBackend)}


class FieldBackends:
    """The backends of one model, built on first use; ``pick(rows)`` chooses by ``PlannerConfig``:
    ``auto`` takes the compiled backend (or NumPy without numba) on a CPU for up to
    ``numpy_max_batch`` rows and torch otherwise; a named backend is always used."""

    def __init__(self, model, config, device="cpu"):
        self.model, self.config, self.device = model, config, torch.device(device)
        self._built: dict[str, object] = {}
        self._lock = threading.Lock()  # plan_many's workers: one build of each backend

    def _get(self, name: str):
        with self._lock:
            return self._build(name)

    def _build(self, name: str):
        if name not in self._built:
            if name == "torch":
                self._built[name] = TorchBackend(self.model, self.device)
            elif name == "numpy":
                self._built[name] = NumpyBackend(self.model)
            else:  # the compiled backend shares the NumPy backend's network
                self._built[name] = CompiledBackend(self._build("numpy").field, self.config.compiled_precision)
        return self._built[name]

    def pick(self, rows: int):
        wanted = self.config.backend
        if not isinstance(self.model, TimeField):  # a custom field: only its torch form is known
            if wanted in ("numpy", "compiled"):
                raise ConfigurationError(f"backend {wanted!r} needs a TimeField model")
            return self._get("torch")
        if wanted == "auto":
            if self.device.type != "cpu" or rows > self.config.numpy_max_batch:
                return self._get("torch")
            wanted = "compiled" if _numba_available() else "numpy"
        elif wanted == "compiled" and not _numba_available():
            raise ConfigurationError("backend 'compiled' needs numba (pip install numba)")
        return self._get(wanted)


def _numba_available() -> bool:
    import pc_drake.planning.compiled_field as compiled_field  # numba loads only when asked for

    return compiled_field.available()
