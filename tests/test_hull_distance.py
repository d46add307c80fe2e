"""The shapes' distance bounds (``pc_drake.scene.hull_distance``) against Drake's signed distances:
never above them, however early the iteration stops, and within a millimetre of them when asked to
prove that much."""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.scene.certify import Certifier, _fk
from pc_drake.scene.geometry import environment_geometry_ids
from pc_drake.scene.hull_distance import core_distance_bound, env_core_radius


def _drake_distances(scene, q, pairs):
    """Drake's signed distance of each geometry pair at configuration ``q``."""
    diagram = scene.diagram
    context = diagram.CreateDefaultContext()
    scene.plant.SetPositions(scene.plant.GetMyContextFromRoot(context), q)
    sg = diagram.scene_graph()
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context))
    return np.array([query.ComputeSignedDistancePairClosestPoints(a, b).distance for a, b in pairs])


@pytest.mark.parametrize("name", ["ur5_dual_cabinet", "panda_cabinet", "arm6_crafted"])
def test_core_bounds_never_exceed_drakes_distance_and_nearly_reach_it(scene_by_name, name):
    scene = scene_by_name(name)
    cert = Certifier.for_scene(scene)
    cores, e = cert.cores, cert.env
    env_ids = environment_geometry_ids(scene)
    rng = np.random.default_rng(4)
    poses = np.empty((len(cert.body_count), 4, 4))
    a, b, u = np.empty(3), np.empty(3), np.empty(3)
    gaps, checked = [], 0
    for q in scene.sample_uniform(12, rng):
        _fk(q, *cert.kinematics, poses)
        env_pairs = [(g, k) for g in range(len(cores.body)) for k in range(len(e))
                     if cert.env_active[cores.body[g], k]]
        self_pairs = [(g, h) for j, (x, y) in enumerate(zip(cert.pair_a, cert.pair_b))
                      for g in np.nonzero(cores.body == x)[0] for h in np.nonzero(cores.body == y)[0]]
        drake = _drake_distances(scene, q, [(cores.geometries[g], env_ids[k]) for g, k in env_pairs]
                                 + [(cores.geometries[g], cores.geometries[h]) for g, h in self_pairs])
        grow = ([cores.radius[g] + env_core_radius(k, e.kind, e.params) for g, k in env_pairs]
                + [cores.radius[g] + cores.radius[h] for g, h in self_pairs])

        def bound(m, need):
            if m < len(env_pairs):
                g, k = env_pairs[m]
                return core_distance_bound(cores.vertices, cores.first[g], cores.count[g], poses[cores.body[g]], 0, 0,
                                           poses[cores.body[g]], k, e.kind, e.rotation, e.translation, e.params,
                                           cert.env_vert_start, cert.env_vertices, need + grow[m], a, b, u) - grow[m]
            g, h = self_pairs[m - len(env_pairs)]
            return core_distance_bound(cores.vertices, cores.first[g], cores.count[g], poses[cores.body[g]],
                                       cores.first[h], cores.count[h], poses[cores.body[h]], -1, e.kind, e.rotation,
                                       e.translation, e.params, cert.env_vert_start, cert.env_vertices,
                                       need + grow[m], a, b, u) - grow[m]

        for m, d in enumerate(drake):
            # a lower bound, whatever it was asked to prove
            for need in (-1.0, 1e9, d - 1e-3, d + 1e-3):
                assert bound(m, need) <= d + 1e-9
            if d > 2e-3:  # asked to prove 1 mm less than Drake's distance, it does as a rule
                gaps.append(bound(m, d - 1e-3) >= d - 1e-3)
                checked += 1
    assert checked > 50
    assert np.mean(gaps) >= 0.95  # a cylinder is bounded by a prism around it: a little short
