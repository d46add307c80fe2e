"""How much longer the roadmap's shortest paths are than FMM's (the anchors' slack must exceed it).

For 5 random roadmap nodes of each scene (3 joints), the median over the other nodes of the
roadmap travel time over the FMM travel time on the fidelity grid (63 cells per joint, the scene's
speed model): above 1, the roadmap detours; below 1, the grid blocks passages the roadmap uses.

    python benchmarks/roadmap_stretch.py se2_line_fixed se2_line_cluttered se2_house_piano
"""

import sys

import numpy as np
import skfmm

from pc_drake.data.grid_times import grid_speeds
from pc_drake.data.roadmap import default_roadmap_path, load_roadmap
from pc_drake.scene import Scene

CELLS = 63

for name in sys.argv[1:]:
    scene = Scene.load(name)
    roadmap = load_roadmap(default_roadmap_path(name), scene)
    free, speed = grid_speeds(scene, CELLS, progress=False)
    rng = np.random.default_rng(0)
    ratios = []
    largest = np.bincount(roadmap.component).argmax()
    pool = np.nonzero(roadmap.component == largest)[0]
    for k in rng.choice(pool, 5, replace=False):
        idx = np.clip(np.floor((roadmap.x[k] + 0.5) * CELLS).astype(int), 0, CELLS - 1)
        if not free[tuple(idx)]:
            continue
        phi = np.ones(free.shape)
        phi[tuple(idx)] = -1
        fmm = skfmm.travel_time(np.ma.MaskedArray(phi, mask=~free), np.where(free, speed, 1.0), dx=1.0 / CELLS)
        grid_time = np.ma.filled(fmm, np.inf)
        route_time = roadmap.travel_times_from(np.array([k]))[0]
        cells = np.clip(np.floor((roadmap.x + 0.5) * CELLS).astype(int), 0, CELLS - 1)
        node_time = grid_time[tuple(cells.T)]
        ok = np.isfinite(node_time) & np.isfinite(route_time) & (node_time > 0.05)
        ratios.append(np.median(route_time[ok] / node_time[ok]))
    print(name, "roadmap / FMM median ratio per start:", np.round(ratios, 3))
