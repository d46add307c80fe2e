"""How much longer the roadmap's shortest paths are than FMM's (the anchors' slack must exceed it).

For 5 random roadmap nodes of each scene (3 joints), the median over the other nodes of the
roadmap travel time over the FMM travel time on the fidelity grid (63 cells per joint, the scene's
speed model): above 1, the roadmap detours; below 1, the grid blocks passages the roadmap uses.

    python benchmarks/roadmap_stretch.py se2_line_fixed se2_line_cluttered se2_house_piano
"""
import sys, numpy as np, skfmm
from pc_drake.scene import Scene
from pc_drake.data.roadmap import load_roadmap, default_roadmap_path
from pc_drake.benchmark.fidelity import grid_speeds
for name in sys.argv[1:]:
    s=Scene.load(name); rm=load_roadmap(default_roadmap_path(name), s)
    cells=63; free,speed=grid_speeds(s,cells,progress=False)
    rng=np.random.default_rng(0); ratios=[]
    big=np.bincount(rm.component).argmax(); pool=np.nonzero(rm.component==big)[0]
    for k in rng.choice(pool,5,replace=False):
        idx=np.clip(np.floor((rm.x[k]+0.5)*cells).astype(int),0,cells-1)
        if not free[tuple(idx)]: continue
        phi=np.ones(free.shape); phi[tuple(idx)]=-1
        T=np.ma.filled(skfmm.travel_time(np.ma.MaskedArray(phi,mask=~free),np.where(free,speed,1.0),dx=1.0/cells),np.inf)
        C=rm.travel_times_from(np.array([k]))[0]
        cid=np.clip(np.floor((rm.x+0.5)*cells).astype(int),0,cells-1)
        Tn=T[tuple(cid.T)]
        ok=np.isfinite(Tn)&np.isfinite(C)&(Tn>0.05)
        ratios.append(np.median(C[ok]/Tn[ok]))
    print(name, "roadmap / FMM median ratio per start:", np.round(ratios,3))
