"""numba's compiler for the scene's kernels, cached on disk; without numba the functions run as Python.

The kernels release the GIL (``nogil``): the planner's worker threads (``PlannerConfig.workers``)
run them side by side.

numba's cache is per file: a kernel compiled into another file's cached kernel (``hull_distance``'s
into ``certify``'s) is not recompiled when only its own file changes; a developer editing one
touches the other too.
"""

from __future__ import annotations

__all__ = ["njit"]

try:  # pragma: no cover - numba is a dependency; the fallback keeps the modules importable
    import numba

    def njit(fn):
        return numba.njit(cache=True, nogil=True)(fn)
except ImportError:  # pragma: no cover
    def njit(fn):
        return fn
