"""The Bellman term: the roadmap's edge tables against the roadmap itself, the batched torch backup
against a NumPy one over a table of the same field, Dijkstra's times as its fixed point, the loss."""

import numpy as np
import pytest
import torch

from pc_drake.data.bellman import BellmanConfig, bellman_graph
from pc_drake.data.roadmap import Roadmap
from pc_drake.model import TimeField, TimeFieldConfig
from pc_drake.training.losses import bellman_loss
from pc_drake.training.objectives import bellman_targets


def _walled_grid(n: int = 12, pocket: bool = True) -> Roadmap:
    """Nodes on an n x n grid of the box; 8-neighbour edges, none across the wall x = 0 except
    through a door at the top; with ``pocket``, a corner node cut off from the rest."""
    ticks = np.linspace(-0.45, 0.45, n)
    x = np.array([(a, b) for a in ticks for b in ticks])
    index = {(i, j): i * n + j for i in range(n) for j in range(n)}
    edges = []
    for (i, j), a in index.items():
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            b = index.get((i + di, j + dj))
            if b is None:
                continue
            crosses = (i < n // 2) != (i + di < n // 2)
            if crosses and j < n - 2:  # the wall, with a door in the top two rows
                continue
            if pocket and 0 in (a, b):
                continue
            edges.append((a, b))
    edges = np.array(edges)
    cost = np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1) * 1.3  # speed 1 / 1.3
    return Roadmap(x, x, edges, cost, np.ones(len(x)), {"scene_hash": "test"})


def test_edge_tables_are_the_roadmaps_cheapest_edges():
    rm = _walled_grid()
    graph = bellman_graph(rm, BellmanConfig(max_edges=5, near_goals=6))
    dense = rm.graph.toarray()
    for i in range(len(rm)):
        real = np.nonzero(dense[i])[0]
        costs = np.sort(dense[i, real])
        row = np.isfinite(graph.cost[i])
        assert row.sum() == min(5, len(real))
        np.testing.assert_allclose(np.sort(graph.cost[i, row]), costs[: row.sum()], rtol=1e-6)
        for j, c in zip(graph.neighbors[i, row], graph.cost[i, row]):
            assert dense[i, j] == pytest.approx(c, rel=1e-6)  # a real edge with its cost
        assert np.all(graph.neighbors[i, ~row] == i)
    assert 0 not in graph.states  # the cut-off corner has no edge: no backup there
    comp = graph.component
    for i in graph.states:  # near goals: same component, by distance
        near = graph.near[i][graph.near[i] != i]
        assert np.all(comp[near] == comp[i])
        d = np.linalg.norm(rm.x[near] - rm.x[i], axis=1)
        assert np.all(np.diff(d) >= -1e-9)


def test_dijkstra_times_are_the_backups_fixed_point():
    """With every edge in the table, the roadmap's shortest-path times to a goal satisfy
    T(i) = min_j c_ij + T(j) at every reachable node but the goal (Bellman optimality)."""
    rm = _walled_grid()
    graph = bellman_graph(rm, BellmanConfig(max_edges=8))
    goal = 5
    times = rm.travel_times_from(np.array([goal]))[0]
    nodes = np.array([i for i in graph.states if i != goal and np.isfinite(times[i])])
    np.testing.assert_allclose(graph.backup(times, nodes), times[nodes], rtol=1e-5)
    # across the wall the backup is the long way round: far above the straight-line time
    across = 7 * 12 + 1  # right of the wall, bottom row
    assert times[across] > 2.0 * 1.3 * np.linalg.norm(rm.x[across] - rm.x[goal])


def test_torch_backup_equals_the_numpy_backup_over_the_same_field():
    rm = _walled_grid()
    graph = bellman_graph(rm, BellmanConfig(max_edges=8))
    torch.manual_seed(0)
    model = TimeField(TimeFieldConfig(dof=2, width=32, fourier_features=8)).eval()
    tensors = {k: torch.as_tensor(getattr(graph, k)) for k in ("x", "neighbors", "cost", "near", "component", "states")}
    goal = 30
    with torch.no_grad():
        table = model.travel_time(torch.as_tensor(graph.x), torch.as_tensor(graph.x[goal]).expand(len(rm), 2)).numpy()
    table = table.astype(float).copy()
    table[goal] = 0.0  # the backup counts the goal itself as reached
    nodes = graph.states[graph.states != goal]
    got = bellman_targets(model, tensors, torch.as_tensor(nodes), torch.full((len(nodes),), goal)).numpy()
    np.testing.assert_allclose(got, graph.backup(table, nodes), rtol=1e-5)


def test_bellman_loss_is_zero_at_the_target_ignores_unreachable_and_pulls_towards_it():
    target = torch.tensor([1.0, 2.0, float("inf")])
    assert bellman_loss(target[:2].clone(), target[:2]).item() == pytest.approx(0.0, abs=1e-9)
    T = torch.tensor([0.5, 2.0, 1.0], requires_grad=True)
    loss = bellman_loss(T, target)
    assert torch.isfinite(loss) and loss.item() > 0
    loss.backward()
    assert T.grad[0] < 0 and T.grad[2] == 0  # too low: pushed up; no target: untouched
    assert bellman_loss(torch.ones(2), torch.full((2,), float("inf"))).item() == 0.0


def test_bad_settings_are_one_line_errors():
    from pc_drake.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="bellman.near_share"):
        BellmanConfig(near_share=1.5)
