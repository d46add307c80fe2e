"""A sparse roadmap of the free space: global structure that a smooth time field misses.

Nodes are uniform free configurations; each node is joined to its ``neighbors`` nearest
nodes (L2 in the network's normalized box) by straight edges that pass the scene's exact
Drake check at ``path_resolution``. An edge costs the travel time of the speed model along it,
in the time field's units (normalized length / speed): Simpson's rule over 1/S at its two ends
and its midpoint. A shortest path of the roadmap is therefore a feasible motion whose travel
time approximates T(s, g) from above (an upper bound up to that quadrature and to the
roadmap's coverage).

Three consumers: the planner routes through it when the descent dead-ends
(``pc_drake.planning.roadmap_route``), training draws travel-time anchors from it
(``pc_drake.data.anchors``), and the field-fidelity metric compares the learned T with its
shortest paths on scenes of more than four joints (``pc_drake.benchmark.fidelity``).

With a time budget (``RoadmapConfig.minutes``), the edges not checked when it runs out are kept
as *unchecked*: the planner checks them when a route first uses them (as Lazy PRM does) and drops
those that collide, so the build time is bounded on scenes whose checks are slow; anchors and the
fidelity metric use the checked edges only (``Roadmap.verified``).

Built once per scene and settings, with a progress bar, and saved beside the model
(``models/<scene>/roadmap.npz``, keyed by the scene hash: a roadmap of another scene version
is refused).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree
from tqdm.auto import tqdm

from pc_drake.errors import ConfigurationError, PcDrakeError, first_line
from pc_drake.files import atomic_path
from pc_drake.paths import scene_model_file
from pc_drake.settings import COUNT, NON_NEGATIVE, NON_NEGATIVE_INT, OPTIONAL_POSITIVE, Rule, check_fields

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["RoadmapConfig", "Roadmap", "build_roadmap", "load_roadmap", "save_roadmap", "RoadmapError",
           "default_roadmap_path", "read_roadmap_info", "complete_roadmap"]

FORMAT = "pc_drake.roadmap/1"
_EDGE_CHUNK = 2000


class RoadmapError(PcDrakeError):
    """A roadmap file that cannot be used (unreadable, malformed, or for another scene)."""


@dataclass
class RoadmapConfig:
    """How the roadmap is built (all lengths in the normalized box)."""

    nodes: int = 0
    """Free nodes to start with; 0 picks ``nodes_per_dof`` times the number of joints."""
    nodes_per_dof: int = 1000
    """Default starting node count per joint (3 joints: 3,000 nodes)."""
    max_nodes: int = 24_000
    """The roadmap doubles while doubling still merges its components (the share of nodes in the
    largest component rises by more than ``merge_gain``), up to this many nodes."""
    merge_gain: float = 0.01
    """See ``max_nodes``; a roadmap whose largest component holds all nodes stops growing."""
    minutes: float | None = None
    """Budget of the edge checks (None: no limit): when it runs out, the edges not yet checked are
    kept unchecked (the planner checks them when a route uses them) and no doubling starts."""
    neighbors: int = 12
    """Each node's nearest neighbours tried as edges."""
    seed: int = 0
    """Sampling seed."""

    def node_count(self, dof: int) -> int:
        return int(self.nodes) if self.nodes > 0 else int(self.nodes_per_dof) * int(dof)

    def validate(self) -> None:
        """Raise ``RoadmapError`` (one line) on settings that cannot build a roadmap."""
        try:
            check_fields(self, {"nodes": NON_NEGATIVE_INT, "nodes_per_dof": COUNT, "max_nodes": Rule(integer=True, low=2),
                                "merge_gain": NON_NEGATIVE, "minutes": OPTIONAL_POSITIVE, "neighbors": COUNT,
                                "seed": NON_NEGATIVE_INT}, "roadmap ")
        except ConfigurationError as exc:
            raise RoadmapError(str(exc)) from None
        if self.nodes == 1:
            raise RoadmapError("roadmap nodes must be 0 (default) or at least 2")


def default_roadmap_path(scene: Scene | str) -> Path:
    """``roadmap.npz`` in the models folder of a ``Scene`` or a built-in scene's name."""
    return scene_model_file(scene, "roadmap.npz")


class Roadmap:
    """Nodes, free edges and their travel-time costs.

    Args:
        q: ``(N, dof)`` node configurations (joint units).
        x: ``(N, dof)`` the same in the normalized box.
        edges: ``(E, 2)`` node indices of the edges (free, or not checked yet).
        cost: ``(E,)`` travel time of each edge (normalized units).
        speed: ``(N,)`` speed model at each node.
        info: how it was built (settings, timings, scene hash).
        checked: ``(E,)`` whether each edge passed the exact check (default: all did); an unchecked
            edge may collide.
    """

    def __init__(self, q: np.ndarray, x: np.ndarray, edges: np.ndarray, cost: np.ndarray, speed: np.ndarray,
                 info: dict, checked: np.ndarray | None = None):
        self.q, self.x = np.asarray(q, float), np.asarray(x, float)
        self.edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.cost = np.asarray(cost, float)
        self.speed = np.asarray(speed, float)
        self.info = dict(info)
        self.checked = (np.ones(len(self.edges), dtype=bool) if checked is None
                        else np.asarray(checked, dtype=bool).reshape(-1))
        n = len(self.q)
        self.graph: csr_matrix = coo_matrix((self.cost, (self.edges[:, 0], self.edges[:, 1])), shape=(n, n)).tocsr()
        self.graph = (self.graph + self.graph.T).tocsr()  # undirected, symmetric
        self.num_components, self.component = connected_components(self.graph, directed=False)
        self.tree = cKDTree(self.x)

    def __len__(self) -> int:
        return len(self.q)

    @property
    def scene_hash(self) -> str:
        return str(self.info.get("scene_hash", ""))

    def largest_component_share(self) -> float:
        """Share of the nodes in the largest connected component."""
        return float(np.bincount(self.component).max() / max(1, len(self)))

    @property
    def fully_checked(self) -> bool:
        return bool(self.checked.all())

    def verified(self) -> "Roadmap":
        """This roadmap restricted to its checked edges (itself when all are checked): what
        travel-time bounds may be read from."""
        if self.fully_checked:
            return self
        keep = self.checked
        return Roadmap(self.q, self.x, self.edges[keep], self.cost[keep], self.speed, self.info)

    def travel_times_from(self, sources: np.ndarray) -> np.ndarray:
        """Shortest-path travel times from each source node to every node, ``(len(sources), N)`` (inf: unreachable)."""
        return dijkstra(self.graph, directed=False, indices=np.asarray(sources, dtype=np.int64))

    def shortest_path_tree(self, source: int) -> tuple[np.ndarray, np.ndarray]:
        """Travel times from ``source`` to every node ``(N,)`` and each node's predecessor on its
        shortest path from ``source`` ``(N,)``, i.e. its next hop towards ``source`` (-9999: none)."""
        times, pred = dijkstra(self.graph, directed=False, indices=int(source), return_predecessors=True)
        return times, pred


def _edge_candidates(x: np.ndarray, k: int) -> np.ndarray:
    """Undirected k-nearest-neighbour pairs ``(E, 2)`` with i < j, each once."""
    if len(x) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    _, nbrs = cKDTree(x).query(x, k=min(k + 1, len(x)))
    nbrs = np.atleast_2d(nbrs)
    rows = np.repeat(np.arange(len(x)), nbrs.shape[1] - 1)
    pairs = np.stack([rows, nbrs[:, 1:].ravel()], axis=1)
    pairs = np.sort(pairs, axis=1)
    return np.unique(pairs, axis=0)


def edge_travel_time(x_a: np.ndarray, x_b: np.ndarray, inv_a: np.ndarray, inv_mid: np.ndarray,
                     inv_b: np.ndarray) -> np.ndarray:
    """Simpson's rule for the travel time of straight edges: |b - a| (1/S_a + 4/S_mid + 1/S_b) / 6."""
    return np.linalg.norm(x_b - x_a, axis=1) * (inv_a + 4.0 * inv_mid + inv_b) / 6.0


def build_roadmap(scene: Scene, config: RoadmapConfig | None = None, *, progress: bool = True) -> Roadmap:
    """Sample free nodes, check the k-nearest edges exactly, cost them with the speed model; double
    the nodes while that still merges components (see ``RoadmapConfig.max_nodes``)."""
    config = config or RoadmapConfig()
    config.validate()
    t0 = time.perf_counter()
    rng = np.random.default_rng(config.seed)
    n = min(config.node_count(scene.dof), int(config.max_nodes))
    q = scene.sample_free(n, rng)
    tried = np.zeros(0, dtype=np.int64)  # edge keys i * max_nodes + j (i < j) already checked
    edges = np.zeros((0, 2), dtype=np.int64)
    unchecked = np.zeros((0, 2), dtype=np.int64)
    key_base = np.int64(max(int(config.max_nodes), n) + 1)
    deadline = None if config.minutes is None else t0 + 60.0 * float(config.minutes)
    order_rng = np.random.default_rng([int(config.seed), 1])  # its own stream: the nodes do not depend on it
    growth = []
    while True:
        x = scene.to_normalized(q)
        cand = _edge_candidates(x, int(config.neighbors))
        keys = cand[:, 0] * key_base + cand[:, 1]
        new = cand[~np.isin(keys, tried)]
        new = new[order_rng.permutation(len(new))]  # checked in random order: a budget cut leaves no region unchecked
        collides, done = _segments_collide(scene, q, new, progress, f"roadmap edges {scene.name} ({len(q)} nodes)",
                                           deadline)
        tried = np.union1d(tried, new[:done, 0] * key_base + new[:done, 1])
        edges = np.concatenate([edges, new[:done][~collides[:done]]])
        unchecked = new[done:]
        share = _largest_share(len(q), np.concatenate([edges, unchecked]))
        growth.append({"nodes": int(len(q)), "edges": int(len(edges)), "unchecked_edges": int(len(unchecked)),
                       "largest_component_share": share, "seconds": time.perf_counter() - t0})
        gained = len(growth) < 2 or share - growth[-2]["largest_component_share"] > config.merge_gain
        out_of_time = deadline is not None and time.perf_counter() > deadline
        if share >= 1.0 or not gained or 2 * len(q) > config.max_nodes or out_of_time:
            break
        q = np.concatenate([q, scene.sample_free(len(q), rng)])
    checked = np.r_[np.ones(len(edges), dtype=bool), np.zeros(len(unchecked), dtype=bool)]
    edges = np.concatenate([edges, unchecked])
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, checked = edges[order], checked[order]
    t_edges = time.perf_counter() - t0
    n = len(q)
    x = scene.to_normalized(q)
    mid = 0.5 * (q[edges[:, 0]] + q[edges[:, 1]])
    speeds = _speeds_with_progress(scene, np.concatenate([q, mid]), progress)
    node_speed, mid_speed = speeds[:n], speeds[n:]
    cost = edge_travel_time(x[edges[:, 0]], x[edges[:, 1]], 1.0 / node_speed[edges[:, 0]], 1.0 / mid_speed,
                            1.0 / node_speed[edges[:, 1]])
    info = {"format": FORMAT, "scene": scene.name, "scene_hash": scene.hash, "settings": asdict(config),
            "nodes": int(n), "edges_tried": int(len(tried)), "edges": int(len(edges)),
            "unchecked_edges": int((~checked).sum()), "growth": growth,
            "edge_check_s": t_edges, "build_s": time.perf_counter() - t0,
            "built_at": time.strftime("%Y-%m-%d %H:%M:%S")}
    roadmap = Roadmap(q, x, edges, cost, node_speed, info, checked)
    roadmap.info["components"] = int(roadmap.num_components)
    roadmap.info["largest_component_share"] = roadmap.largest_component_share()
    return roadmap


def complete_roadmap(scene: Scene, roadmap: Roadmap, *, progress: bool = True) -> Roadmap:
    """``roadmap`` with every edge checked: the edges a budget left unchecked are checked exactly and
    those that collide dropped (the nodes, the other edges and their costs stay as they are). Its
    components are then those of the free graph, so the planner's fast fail gives up every query
    whose ends reach only different ones, where unchecked edges joined them. The time it took is
    added to ``info['build_s']`` and recorded as ``info['completion_s']``."""
    todo = np.nonzero(~roadmap.checked)[0]
    if not len(todo):
        return roadmap
    t0 = time.perf_counter()
    collides, _ = _segments_collide(scene, roadmap.q, roadmap.edges[todo], progress,
                                    f"unchecked roadmap edges {scene.name}")
    keep = np.ones(len(roadmap.edges), dtype=bool)
    keep[todo[collides]] = False
    seconds = time.perf_counter() - t0
    info = dict(roadmap.info, edges=int(keep.sum()), unchecked_edges=0, completion_s=seconds,
                build_s=float(roadmap.info.get("build_s") or 0.0) + seconds,
                completed_at=time.strftime("%Y-%m-%d %H:%M:%S"))
    done = Roadmap(roadmap.q, roadmap.x, roadmap.edges[keep], roadmap.cost[keep], roadmap.speed, info)
    done.info["components"] = int(done.num_components)
    done.info["largest_component_share"] = done.largest_component_share()
    return done


def _segments_collide(scene: Scene, q: np.ndarray, pairs: np.ndarray, progress: bool, desc: str,
                      deadline: float | None = None) -> tuple[np.ndarray, int]:
    """Whether each edge collides, ``(E,)``, and how many (from the first) were checked before the
    ``deadline`` (``time.perf_counter()`` seconds; None: all)."""
    collides = np.zeros(len(pairs), dtype=bool)
    bar = tqdm(total=len(pairs), desc=desc, unit="edge", disable=not progress)
    done = 0
    # the exact verdict of every sample at path_resolution, found with the certificates' walk and
    # collision proofs (a colliding edge stops at its first collision): tens of times cheaper than
    # asking Drake about every sample (``benchmarks/probes/roadmap_checks.py``)
    with scene.fast_checks():
        for start in range(0, len(pairs), _EDGE_CHUNK):
            if deadline is not None and time.perf_counter() > deadline:
                break
            part = pairs[start:start + _EDGE_CHUNK]
            collides[start:start + len(part)] = ~np.asarray(scene.paths_free([q[e] for e in part]), dtype=bool)
            done = start + len(part)
            bar.update(len(part))
    bar.close()
    return collides, done


def _largest_share(n: int, edges: np.ndarray) -> float:
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return float(np.bincount(labels).max() / max(1, n))


def _speeds_with_progress(scene: Scene, q: np.ndarray, progress: bool, chunk: int = 5000) -> np.ndarray:
    out = []
    bar = tqdm(total=len(q), desc=f"roadmap speeds {scene.name}", unit="cfg", disable=not progress)
    for start in range(0, len(q), chunk):
        out.append(np.asarray(scene.speed(q[start:start + chunk]), float))
        bar.update(len(out[-1]))
    bar.close()
    return np.concatenate(out) if out else np.zeros(0)


def save_roadmap(roadmap: Roadmap, path: str | Path) -> Path:
    """Write ``roadmap`` to ``path`` (.npz) atomically."""
    path = Path(path)
    # node positions in full precision: they are the configurations whose edges were checked
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, q=roadmap.q.astype(np.float64), edges=roadmap.edges.astype(np.int32),
                            cost=roadmap.cost.astype(np.float64), speed=roadmap.speed.astype(np.float32),
                            checked=roadmap.checked.astype(np.uint8),
                            info=np.frombuffer(json.dumps(roadmap.info).encode(), dtype=np.uint8))
    return path


def read_roadmap_info(path: str | Path) -> dict:
    """The ``info`` a roadmap file records (how it was built: settings, timings, scene hash),
    without loading the graph or checking the scene."""
    with np.load(Path(path), allow_pickle=False) as data:
        return json.loads(bytes(data["info"]).decode())


def load_roadmap(path: str | Path, scene) -> Roadmap:
    """Read a roadmap written by ``save_roadmap`` for ``scene``; ``RoadmapError`` on anything wrong."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            q = np.asarray(data["q"], float)
            edges = np.asarray(data["edges"], np.int64)
            cost = np.asarray(data["cost"], float)
            speed = np.asarray(data["speed"], float)
            checked = np.asarray(data["checked"], bool) if "checked" in data.files else np.ones(len(edges), bool)
            info = json.loads(bytes(data["info"]).decode())
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the same one-line error
        raise RoadmapError(f"cannot read roadmap {path}: {type(exc).__name__}: {first_line(exc, 160)}") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise RoadmapError(f"{path} is not a pc_drake roadmap")
    if info.get("scene_hash") != scene.hash:
        raise RoadmapError(f"roadmap {path} was built for another version of scene {scene.name!r} "
                           f"(hash {info.get('scene_hash')} != {scene.hash}); rebuild it with `pc-drake roadmap {scene.name}`")
    n = len(q)
    ok = (q.ndim == 2 and n >= 1 and q.shape[1] == scene.dof and edges.ndim == 2 and edges.shape[1] == 2
          and (len(edges) == 0 or (np.all(edges[:, 0] < edges[:, 1]) and len(np.unique(edges, axis=0)) == len(edges)))
          and len(cost) == len(edges) and len(checked) == len(edges) and len(speed) == n
          and (len(edges) == 0 or (edges.min() >= 0 and edges.max() < n))
          and np.all(np.isfinite(cost)) and np.all(cost > 0))
    if not ok:
        raise RoadmapError(f"roadmap {path} is malformed (shapes or indices do not match scene {scene.name!r})")
    return Roadmap(q, scene.to_normalized(q), edges, cost, speed, info, checked)
