"""Grid travel times (FMM) and the grid anchors, against independent references: Euclidean distance
in an empty box, Dijkstra on the grid's own graph (an upper bound), the roadmap's shortest paths
(an upper bound of the true time) and the straight line at top speed (a lower bound)."""

from __future__ import annotations

import heapq
import itertools

import numpy as np
import pytest

from pc_drake.data.grid_times import (GridAnchorConfig, descent_directions, grid_anchors, grid_cells_per_joint, grid_speeds,
                                      grid_targets, travel_times_from)
from pc_drake.data.roadmap import RoadmapConfig, build_roadmap
from pc_drake.errors import ConfigurationError
from pc_drake.pipeline import anchor_source_for


def _grid_dijkstra(free: np.ndarray, speed: np.ndarray, source: tuple) -> np.ndarray:
    """Shortest paths over the 8-neighbour graph of a 2D grid (edge: length / mean speed)."""
    n = free.shape[0]
    dist = np.full(free.shape, np.inf)
    dist[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        d, (i, j) = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di, dj in itertools.product((-1, 0, 1), repeat=2):
            a, b = i + di, j + dj
            if (di or dj) and 0 <= a < n and 0 <= b < n and free[a, b]:
                nd = d + np.hypot(di, dj) / n * 2.0 / (speed[i, j] + speed[a, b])
                if nd < dist[a, b]:
                    dist[a, b] = nd
                    heapq.heappush(heap, (nd, (a, b)))
    return dist


def test_empty_box_gives_the_straight_line_time():
    n = 41
    free, speed = np.ones((n, n), bool), np.full((n, n), 0.5)
    T = travel_times_from(free, speed, (20, 20))
    centres = (np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1) + 0.5) / n
    straight = np.linalg.norm(centres - centres[20, 20], axis=-1) / 0.5
    far = straight > 0.2
    assert T[20, 20] == 0.0
    assert np.median(np.abs(T[far] - straight[far]) / straight[far]) < 0.03  # first order, a few per cent


def test_a_wall_makes_the_time_the_way_round_and_stays_below_grid_dijkstra():
    n = 40
    free = np.ones((n, n), bool)
    free[5:, 20] = False  # a wall with a gap at the low end of the first axis
    speed = np.full((n, n), 0.5)
    T = travel_times_from(free, speed, (30, 5))
    D = _grid_dijkstra(free, speed, (30, 5))
    assert np.all(np.isinf(T[~free]))
    reach = free & np.isfinite(D)
    assert np.isfinite(T[reach]).all()
    away = reach & (D > 3.0 / n / 0.5)  # beyond the source's half-cell start
    ratio = T[away] / D[away]
    # the FMM cuts the 8-neighbour graph's corners (the graph is up to 8 % longer than straight
    # lines), up to its first-order error where the wave bends round the wall's end
    assert np.median(ratio) < 1.0 and ratio.max() < 1.1 and ratio.min() > 0.9
    # across the wall, the way round the gap: far more than the straight line
    assert T[30, 35] > 2.0 * np.hypot(0, 30) / n
    free[:, 20] = False  # close the gap: the far side is unreachable
    assert np.isinf(travel_times_from(free, speed, (30, 5))[30, 35])


def test_descent_directions_point_at_the_source_and_round_a_wall():
    n = 40
    free = np.ones((n, n), bool)
    T = travel_times_from(free, np.ones((n, n)), (10, 10))
    cells = np.array([[30, 10], [10, 35], [35, 35], [0, 0]])
    d = descent_directions(T, cells)
    towards = (np.array([10, 10]) - cells) / np.linalg.norm(np.array([10, 10]) - cells, axis=1, keepdims=True)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.all(np.sum(d * towards, axis=1) > 0.98)
    free[5:, 20] = False  # a wall with a gap at the low end of the first axis
    T = travel_times_from(free, np.ones((n, n)), (30, 5))
    d = descent_directions(T, np.array([[30, 30]]))[0]  # behind the wall: towards the gap, not the source
    assert d[0] < -0.5 and abs(d[1]) < 0.9
    assert np.all(descent_directions(np.full((3, 3), np.inf), np.array([[1, 1]])) == 0)  # nothing reached


def test_grid_anchors_lie_between_the_straight_line_and_the_roadmap(scene_by_name, tmp_path, monkeypatch):
    monkeypatch.setenv("PC_DRAKE_CACHE", str(tmp_path))
    scene = scene_by_name("se2_line_cluttered")
    config = GridAnchorConfig(cells=40 ** 3, sources=4, goals=300, seed=3)
    anchors = grid_anchors(scene, config, progress=False)
    assert len(anchors) == 4 * 300 and anchors.slack == config.slack
    same, directions = grid_targets(scene, GridAnchorConfig(cells=40 ** 3, sources=4, goals=300, directions=50, seed=3),
                                    progress=False)
    assert np.array_equal(same.xs, anchors.xs) and np.array_equal(same.time, anchors.time)  # directions draw apart
    assert 0 < len(directions) <= 4 * 50
    assert np.allclose(np.linalg.norm(directions.direction, axis=1), 1.0, atol=1e-5)
    cells = grid_cells_per_joint(scene.dof, config.cells)
    free, speed = grid_speeds(scene, cells, progress=False)
    assert (tmp_path / "fidelity").is_dir()  # the grid went to the cache
    # every pair's ends lie within a quarter cell of free cell centres
    for x in (anchors.xs, anchors.xg):
        idx = np.floor((x + 0.5) * cells).astype(int)
        assert free[tuple(idx.T)].all()
    # lower bound: the straight line at top speed (S <= 1)
    assert np.all(anchors.time >= np.linalg.norm(anchors.xg - anchors.xs, axis=1) * 0.97)
    # upper bound (up to the grid's error): the roadmap's shortest paths, a feasible motion
    roadmap = build_roadmap(scene, RoadmapConfig(nodes=600, max_nodes=900, seed=1), progress=False)
    x = roadmap.x
    node_cells = np.clip(np.floor((x + 0.5) * cells).astype(int), 0, cells - 1)
    source = next(i for i in range(len(x)) if free[tuple(node_cells[i])]
                  and travel_times_from(free, speed, tuple(node_cells[i])) is not None)
    T_road = roadmap.travel_times_from(np.array([source]))[0]
    T_grid = travel_times_from(free, speed, tuple(node_cells[source]))
    ok = np.isfinite(T_road) & free[tuple(node_cells.T)] & (T_road > 0.2)
    ratio = T_grid[tuple(node_cells[ok].T)] / T_road[ok]
    assert ok.sum() > 50
    assert np.median(ratio) < 1.0 and np.percentile(ratio, 90) < 1.1


def test_auto_source_picks_the_grid_only_where_it_fits(scene_by_name):
    assert anchor_source_for(scene_by_name("se2_line_cluttered"), "auto") == "grid"
    assert anchor_source_for(scene_by_name("arm6_crafted"), "auto") == "roadmap"
    assert anchor_source_for(scene_by_name("arm6_crafted"), "roadmap") == "roadmap"
    with pytest.raises(ConfigurationError, match="at most 4 joints"):
        anchor_source_for(scene_by_name("arm6_crafted"), "grid")
