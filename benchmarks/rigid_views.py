"""Views of planned motions of the rigid-robot scenes (shipped ``pc`` models): a top view with
the robot's outline along each path (PNG), a time-field slice over (x, y) at the start's yaw
(PNG), and a meshcat page that plays the first motion with every path's trace (HTML).

    python benchmarks/rigid_views.py [scenes ...] [--paths 6] [--html-dir runs/rigid]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from pc_drake.planning import TimeFieldPlanner, make_test_pairs
from pc_drake.planning.plots import plot_rigid_paths, plot_time_field_slice
from pc_drake.scene import Scene, list_scenes
from pc_drake.scene.viewer import SceneViewer

ROOT = Path(__file__).resolve().parents[1]


def views(name: str, n_paths: int, out: Path, html_dir: Path) -> str:
    scene = Scene.load(name)
    planner = TimeFieldPlanner.load(scene)
    pairs = make_test_pairs(scene, 4 * n_paths, seed=2024)
    results = planner.plan_many(pairs.q_start, pairs.q_goal)
    ok = [i for i, r in enumerate(results) if r.success][:n_paths]
    paths = [results[i].path for i in ok]
    plot_rigid_paths(scene, paths, out / f"{name}_paths.png", footprints=8,
                     title=f"{name}: {len(paths)} planned motions (top view)")
    if ok:
        i = ok[0]
        plot_time_field_slice(planner, pairs.q_start[i], pairs.q_goal[i], out / f"{name}_slice.png", plan=results[i])
        viewer = SceneViewer(scene)
        for k, p in enumerate(paths):
            viewer.draw_path(p, name=f"path{k}")
        viewer.animate(paths[0])
        viewer.save_html(html_dir / f"{name}.html")
    return f"{name}: {len(ok)} of {len(results)} planned ({sum(r.success for r in results)} succeeded)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--paths", type=int, default=6)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "rigid"))
    parser.add_argument("--html-dir", default=str(ROOT / "runs" / "rigid"))
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    out, html_dir = Path(args.out), Path(args.html_dir)
    out.mkdir(parents=True, exist_ok=True)
    html_dir.mkdir(parents=True, exist_ok=True)
    names = args.scenes or [n for n in list_scenes("rigid") if not n.startswith("manifold_")]
    for name in names:
        print(views(name, args.paths, out, html_dir), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
