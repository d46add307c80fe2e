"""Does the roadmap know which pairs have no path? For each pair of a committed 1,000-pair table,
the roadmap router's verdict from the attachments alone (start and goal joined to the roadmap by
free straight segments: same component, different components, or no attachment), crossed with
what RRT-Connect and the default planner achieved on that pair. This is the evidence behind
``PlannerConfig.fast_fail``: a pair whose two ends reach different components is given up at once.
The scenes named are computed again; the file keeps the other scenes' rows.

    python benchmarks/roadmap_verdict.py arm4_crafted arm6_crafted ur5_single_cabinet ur5_dual_cabinet
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pc_drake.benchmark.harness import scored
from pc_drake.data.roadmap import default_roadmap_path, load_roadmap
from pc_drake.planning import make_test_pairs
from pc_drake.planning.roadmap_route import RoadmapRouter
from pc_drake.scene import Scene

RESULTS = Path(__file__).resolve().parent / "results"


def table_file(scene: str) -> Path:
    """The scene's 1,000-pair table (manipulators: ``bench1000_*``; rigid bodies: ``rigid/*_pc1000``)."""
    for path in (RESULTS / f"bench1000_{scene}.json", RESULTS / "rigid" / f"{scene}_pc1000.json"):
        if path.is_file() and json.loads(path.read_text()).get("pairs") == 1000:
            return path
    raise SystemExit(f"no 1,000-pair table for {scene!r}")


def verdicts(scene: Scene, router: RoadmapRouter, q_start: np.ndarray, q_goal: np.ndarray) -> list[str]:
    """Per pair: ``RoadmapRouter.verdict`` ('same', 'components' or 'attach')."""
    return [router.verdict(scene.to_normalized(qs), scene.to_normalized(qg))
            for qs, qg in tqdm(list(zip(q_start, q_goal)), desc=scene.name, unit="pair", leave=False)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--out", default="roadmap_verdict")
    args = parser.parse_args()
    # the scenes named are (re)computed; the others of the file stay as they were
    old = RESULTS / f"{args.out}.json"
    kept = json.loads(old.read_text()) if old.is_file() else {"rows": [], "scenes": {}}
    rows = [tuple(r) for r in kept["rows"] if r[0] not in args.scenes]
    data = {k: v for k, v in kept["scenes"].items() if k not in args.scenes}
    for name in args.scenes:
        table_path = table_file(name)
        table = json.loads(table_path.read_text())
        scene = Scene.load(name)
        scene.enable_certificates()
        pairs = make_test_pairs(scene, table["pairs"], seed=table["seed"])
        router = RoadmapRouter(scene, load_roadmap(default_roadmap_path(scene), scene))
        verdict = verdicts(scene, router, pairs.q_start, pairs.q_goal)
        methods = table["methods"]
        solved_by = {m: {r["pair"] for r in methods[m]["records"] if scored(r)} for m in methods}
        anyone = set().union(*solved_by.values())
        count = Counter(verdict)
        data[name] = {"verdict": verdict, "table": table_path.name}
        for v in ("same", "components", "attach"):
            idx = [i for i, x in enumerate(verdict) if x == v]
            rows.append((name, v, len(idx), sum(i in solved_by.get("rrt_connect", set()) for i in idx),
                         sum(i in solved_by["pc"] for i in idx), sum(i in anyone for i in idx)))
        print(name, dict(count), flush=True)
    order = list(dict.fromkeys([r[0] for r in kept["rows"]] + list(args.scenes)))
    rows.sort(key=lambda r: (order.index(r[0]), ("same", "components", "attach").index(r[1])))
    lines = [f"`python benchmarks/roadmap_verdict.py SCENES` (each scene's rows from its last run: "
             f"{', '.join(order)})", "",
             "| scene | roadmap verdict | pairs | solved by RRT-Connect | solved by pc | solved by any method |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {s} | {v} | {n} | {r} | {p} | {a} |" for s, v, n, r, p, a in rows]
    lines += ["", "The 1,000 held-out pairs of each scene's committed table (seed 12345). Verdict from the "
              "attachments alone: 'same' (start and goal reach a common roadmap component by free straight "
              "segments), 'components' (they reach only different ones), 'attach' (one of them reaches no node). "
              "Where a table's pc rows were planned with the fast fail (the manipulators' since 2026-12-20), pc's "
              "0 on 'components' pairs holds by construction; 'any method' includes pc_paper, whose rounds run "
              "without it."]
    (RESULTS / f"{args.out}.md").write_text("\n".join(lines) + "\n")
    (RESULTS / f"{args.out}.json").write_text(json.dumps({"rows": rows, "scenes": data}) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
