"""Geodesics on the bunny-like surface with the manifold time field (paper: "Motion Planning on
Constraint Manifolds"): N pairs of random surface points, planned with the shipped ``pc`` model.

Per pair: whether the plan converged, its length against the shortest path along the mesh's
edges (Dijkstra: an upper bound of the geodesic; edge paths zig-zag, typically a few percent
longer) and against the straight chord, and how far the path strays from the surface (mean and
max over the path densified at the scene's resolution) compared with the chord (which cuts
through the body). Writes JSON/Markdown, a 3-D plot and a meshcat HTML page.

    python benchmarks/manifold_geodesic.py [--pairs 200] [--min-chord 0.2]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from pc_drake.scene import Scene
from pc_drake.scene.manifold import sample_surface
from pc_drake.provenance import git_commit, machine_info

ROOT = Path(__file__).resolve().parents[1]


def surface_pairs(scene, n: int, seed: int, min_chord: float) -> tuple[np.ndarray, np.ndarray]:
    pts = sample_surface(scene.surface.mesh, 20 * n, seed=seed)
    rng = np.random.default_rng(seed)
    a, b = [], []
    while len(a) < n:
        i, j = rng.integers(len(pts), size=2)
        if np.linalg.norm(pts[i] - pts[j]) >= min_chord:
            a.append(pts[i])
            b.append(pts[j])
    return np.asarray(a), np.asarray(b)


def off_surface(scene, path: np.ndarray) -> np.ndarray:
    dense, _ = scene.densify(path)
    return scene.surface.distance(scene.end_effector_positions(dense))


def run(pairs: int, seed: int, min_chord: float, threads: int) -> dict:
    torch.set_num_threads(threads)
    scene = Scene.load("manifold_bunny")
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False, straight_first=False))
    qa, qb = surface_pairs(scene, pairs, seed, min_chord)
    rows, paths = [], []
    for i in range(pairs):
        t0 = time.perf_counter()
        r = planner.plan(qa[i], qb[i])
        dt = time.perf_counter() - t0
        geo = scene.surface.geodesic_upper_bound(qa[i], qb[i])
        chord = float(np.linalg.norm(qb[i] - qa[i]))
        d_path = off_surface(scene, r.path) if r.success else np.array([np.nan])
        d_chord = off_surface(scene, np.stack([qa[i], qb[i]]))
        rows.append({"success": bool(r.success), "time_ms": 1e3 * dt, "length": float(r.length), "geodesic_ub": geo,
                     "chord": chord, "off_mean": float(d_path.mean()), "off_max": float(d_path.max()),
                     "chord_off_mean": float(d_chord.mean())})
        if r.success and len(paths) < 12:
            paths.append(r.path)
    ok = [x for x in rows if x["success"]]
    med = lambda key: float(np.median([x[key] for x in ok])) if ok else None  # noqa: E731
    summary = {
        "pairs": pairs, "success_rate": len(ok) / pairs,
        "length_over_geodesic_ub_median": float(np.median([x["length"] / x["geodesic_ub"] for x in ok])) if ok else None,
        "length_over_chord_median": float(np.median([x["length"] / x["chord"] for x in ok])) if ok else None,
        "off_surface_mean_median_m": med("off_mean"), "off_surface_max_median_m": med("off_max"),
        "chord_off_surface_mean_median_m": med("chord_off_mean"),
        "time_median_ms": float(np.median([x["time_ms"] for x in rows])),
        "time_p95_ms": float(np.percentile([x["time_ms"] for x in rows], 95)),
    }
    return {"scene": scene.name, "scene_hash": scene.hash, "seed": seed, "min_chord_m": min_chord,
            "date": time.strftime("%Y-%m-%d %H:%M"), "git_commit": git_commit(), "machine": machine_info(),
            "summary": summary, "rows": rows, "_paths": paths, "_scene": scene}


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scene, mesh = result["_scene"], result["_scene"].surface.mesh
    fig = plt.figure(figsize=(11, 5))
    for k, (elev, azim) in enumerate([(15, -70), (35, 120)]):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.plot_trisurf(*mesh.vertices.T, triangles=mesh.faces, color="tan", alpha=0.35, lw=0)
        for p in result["_paths"]:
            dense, _ = scene.densify(p)
            ax.plot(*dense.T, lw=1.8)
            ax.scatter(*p[[0, -1]].T, s=12, c="k")
        ax.view_init(elev, azim)
        ax.set_box_aspect(np.ptp(mesh.vertices, axis=0))
        ax.set_axis_off()
    fig.suptitle("manifold_bunny: planned geodesics (pc time field)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def html(result: dict, path: Path) -> None:
    from pc_drake.scene.viewer import SceneViewer

    scene = result["_scene"]
    viewer = SceneViewer(scene)
    for k, p in enumerate(result["_paths"]):
        dense, _ = scene.densify(p)
        viewer.draw_path(dense, name=f"path{k}", rgba=(0.1, 0.7, 0.2, 1.0))
    if result["_paths"]:
        viewer.animate(result["_paths"][0], ghosts=False)
    viewer.save_html(path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--seed", type=int, default=12345)
    parser.add_argument("--min-chord", type=float, default=0.2, help="m; skip pairs closer than this")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "manifold_geodesic"))
    parser.add_argument("--html", default=str(ROOT / "runs" / "manifold_geodesic.html"))
    args = parser.parse_args()
    res = run(args.pairs, args.seed, args.min_chord, args.threads)
    out = Path(args.out)
    plot(res, out.with_suffix(".png"))
    html(res, Path(args.html))
    s = res["summary"]
    head = (f"`python benchmarks/manifold_geodesic.py --pairs {args.pairs} --min-chord {args.min_chord}` "
            f"({res['date']}, commit {res['git_commit']}, {res['machine']['cpu_count']} cores)")
    fmt = lambda v, scale=1.0, d=3: "n/a" if v is None else f"{v * scale:.{d}f}"  # noqa: E731
    lines = [head, "",
             "| pairs | converged | length / edge-path geodesic (median) | length / chord | off-surface mean (mm) | "
             "off-surface max (mm) | chord off-surface mean (mm) | time median (ms) | p95 (ms) |",
             "|---|---|---|---|---|---|---|---|---|",
             f"| {s['pairs']} | {100 * s['success_rate']:.1f} % | {fmt(s['length_over_geodesic_ub_median'])} | "
             f"{fmt(s['length_over_chord_median'])} | {fmt(s['off_surface_mean_median_m'], 1e3, 1)} | "
             f"{fmt(s['off_surface_max_median_m'], 1e3, 1)} | {fmt(s['chord_off_surface_mean_median_m'], 1e3, 1)} | "
             f"{s['time_median_ms']:.1f} | {s['time_p95_ms']:.1f} |"]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps({k: v for k, v in res.items() if not k.startswith("_")}, indent=1))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
