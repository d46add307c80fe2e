"""Rescore the committed benchmark tables from their records: a success is a path the method claimed
and the exact check passed (``pc_drake.benchmark.harness.scored``). Tables written when a free path
that the method had given up on (a stalled descent's joined branches) still counted as a success
are rewritten (.json, .md, .png), with every summary (SR, CSR, solvable pairs, best lengths)
recomputed from the records; tables that the rule does not change are left alone.

    python benchmarks/rescore_tables.py [TABLE.json ...]   # default: every table under benchmarks/results
"""

from __future__ import annotations

import argparse
import copy
import json
from pathlib import Path

from pc_drake.benchmark import SCHEMA, plot_results, to_markdown
from pc_drake.benchmark.harness import rescore_table
from pc_drake.files import write_json_atomic, write_text_atomic
from pc_drake.scene import Scene

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tables", nargs="*", type=Path)
    args = parser.parse_args()
    tables = args.tables or sorted((ROOT / "benchmarks" / "results").rglob("*.json"))
    scenes: dict[str, Scene] = {}
    for path in tables:
        result = json.loads(path.read_text())
        if not isinstance(result, dict) or result.get("schema") != SCHEMA or "methods" not in result:
            continue
        before = copy.deepcopy(result)
        name = result["scene"]
        scene = scenes.setdefault(name, Scene.load(name))
        rescore_table(result, scene)
        changed = {m: (before["methods"][m]["summary"]["sr"], e["summary"]["sr"])
                   for m, e in result["methods"].items() if "summary" in e
                   and before["methods"][m]["summary"] != e["summary"]}
        if not changed and before == result:
            continue
        write_json_atomic(path, result, indent=1)
        if path.with_suffix(".md").is_file():
            write_text_atomic(path.with_suffix(".md"), to_markdown(result))
        if path.with_suffix(".png").is_file():
            plot_results(result, path.with_suffix(".png"))
        moved = ", ".join(f"{m} {100 * a:.1f} -> {100 * b:.1f}" for m, (a, b) in changed.items() if a != b)
        print(f"{path.relative_to(ROOT)}: SR {moved or 'unchanged (other summaries moved)'}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
