"""A benchmark result (``run_benchmark``'s record) as the paper's table (Markdown) and a plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["to_markdown", "plot_results"]


def _fmt(v, pct=False, digits=3):
    if v is None:
        return "-"
    return f"{100 * v:.1f}" if pct else f"{v:.{digits}g}"


def to_markdown(results: list[dict] | dict) -> str:
    """The paper's layout: one block per scene, methods x metrics."""
    results = [results] if isinstance(results, dict) else results
    lines = []
    for res in results:
        which = (f"the first {res['pairs']} of {res['pair_set']} pairs" if res.get("pair_set", res["pairs"]) != res["pairs"]
                 else f"{res['pairs']} pairs")
        source = (f"task queries of {Path(res['tasks']['file']).name}" if res.get("tasks") else f"seed {res['seed']}")
        lines += [f"### {res['scene']} ({res['dof']}-DoF): {which}, {res['challenging']} challenging, "
                  f"{source}, time limit {res['time_limit_s']:g} s",
                  "", f"| method | SR % | CSR % | SR % solvable | CSR % solvable | length ({res.get('units', 'rad')}) | "
                  "length / straight | length / best (mean, median) | time median (ms) | mean (ms) | p95 (ms) |",
                  "|---" * 11 + "|"]
        for name, entry in res["methods"].items():
            if "unavailable" in entry:
                lines.append(f"| {name} | n/a: {entry['unavailable']} |  |  |  |  |  |  |  |  |  |")
                continue
            s = entry["summary"]
            lines.append(f"| {name} | {_fmt(s['sr'], True)} | {_fmt(s['csr'], True)} | {_fmt(s['sr_solvable'], True)} | "
                         f"{_fmt(s['csr_solvable'], True)} | {_fmt(s['length_mean'])} | "
                         f"{_fmt(s['length_over_straight'])} | {_fmt(s['length_over_best'])}, "
                         f"{_fmt(s.get('length_over_best_median'))} | "
                         f"{_fmt(s['time_median_ms'])} | {_fmt(s['time_mean_ms'])} | {_fmt(s['time_p95_ms'])} |")
        for name, entry in res["methods"].items():
            s = entry.get("summary", {})
            if s.get("stages"):
                parts = ", ".join(f"{v} by {k}" for k, v in sorted(s["stages"].items(), key=lambda kv: -kv[1]))
                lines.append(f"{name}: of its {sum(s['stages'].values())} successes, {parts}.")
            if s.get("replanned"):
                lines.append(f"{name}: {s['replanned']} of {s['pairs']} queries went to adaptive replanning, "
                             f"{s['replanned_success']} of them were rescued; median time "
                             f"{_fmt(s['replanned_time_median_ms'])} ms for those, "
                             f"{_fmt(s['direct_time_median_ms'])} ms for the rest.")
        carried = {}
        for name, entry in res["methods"].items():
            if entry.get("reused_from"):
                src = entry["reused_from"]
                carried.setdefault(f"{src.get('date')} (commit {src.get('git_commit')})", []).append(name)
        for when, names in carried.items():
            lines.append(f"{', '.join(names)}: records carried over from the run of {when} on the same pairs.")
        lines.append("")
    head = results[0]
    lines.append("\"Solvable\" for a method: the pairs that at least one *other* method in the table solved (verified; "
                 "the planners of one model, pc / pc_paper / pc_noadapt, do not count for each other); "
                 "random free pairs can lie in different connected components of the free space, which no planner can join.")
    complete = {"rrt_star", "rrt_connect", "lazy_prm_star", "fmm"}
    if not any("summary" in e for res in results for m, e in res["methods"].items() if m in complete):
        lines.append("No sampling or grid planner ran here, so \"solvable\" only counts what these methods solved "
                     "themselves (a method's SR on it is not a measure of completeness).")
    lines.append(f"Measured {head['date']} on {head['machine'].get('processor', '?')} "
                 f"({head['machine'].get('cpu_count', '?')} cores), commit {head['git_commit']}; every success "
                 f"verified by the exact Drake path check at {head['path_resolution']} {head.get('units', 'rad')}.")
    return "\n".join(lines) + "\n"


def plot_results(res: dict, path: str | Path) -> Path:
    """SR / CSR bars and the planning-time distribution per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n, e in res["methods"].items() if "summary" in e]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(names))
    sr = [100 * (res["methods"][n]["summary"]["sr"] or 0) for n in names]
    csr = [100 * (res["methods"][n]["summary"]["csr"] or 0) for n in names]
    a.bar(x - 0.2, sr, 0.4, label="SR")
    a.bar(x + 0.2, csr, 0.4, label="CSR")
    a.set_xticks(x, names, rotation=30, ha="right")
    a.set_ylabel("%")
    a.set_ylim(0, 100)
    a.legend()
    a.set_title(f"{res['scene']}: success ({res['pairs']} pairs)")
    times = [[1e3 * r["time_s"] for r in res["methods"][n]["records"]] for n in names]
    if names:
        b.boxplot(times, showfliers=False)
        b.set_xticks(np.arange(1, len(names) + 1), names, rotation=30, ha="right")
    b.set_yscale("log")
    b.set_ylabel("planning time per query (ms)")
    b.set_title("planning time")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
