"""Training and benchmarking on a Ray cluster (``pc-drake train-many``, ``pc-drake bench --ray``).

Ray is imported only here and only when a command asks for it; the rest of the package never needs
it. Install the extra with ``pip install -e ".[ray]"``.
"""

from pc_drake.cluster.runtime import RayUnavailable, connect, import_ray

__all__ = ["RayUnavailable", "connect", "import_ray"]
