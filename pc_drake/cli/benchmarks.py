"""Benchmark commands: ``bench``, ``bench-suite``, ``train-suite`` (the declared trainings behind the tables)."""

from __future__ import annotations

import argparse
from pathlib import Path


from pc_drake.cli.common import (_COUNT, _NON_NEGATIVE_INT, _POSITIVE, _names, command)
from pc_drake.errors import ConfigurationError
from pc_drake.files import write_json_atomic, write_text_atomic


BENCH_METHODS = ("rrt_star", "rrt_connect", "lazy_prm_star", "fmm", "ntfields", "pntfields", "pc_noadapt", "pc_paper", "pc")
"""``pc_drake.benchmark.METHODS`` (tested equal), named here so that the parser does not load the planners."""

def _bench_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene")
    p.add_argument("--methods", nargs="+", help="comma/space separated, default all: " + " ".join(BENCH_METHODS))
    p.add_argument("--pairs", type=_COUNT, default=100)
    p.add_argument("--seed", type=_NON_NEGATIVE_INT, default=12345)
    p.add_argument("--tasks", metavar="TASKS.json", help="plan these task queries (pc-drake cell's cell_<seed>_tasks.json) "
                   "instead of random pairs (--pairs and --seed then unused)")
    p.add_argument("--time-limit", type=_POSITIVE, default=5.0, help="seconds per query for the sampling planners")
    p.add_argument("--first", type=_COUNT, help="plan only the first K of the --pairs pairs (for slow methods: "
                   "RRT* spends its whole time limit on every query)")
    p.add_argument("--reuse", metavar="TABLE.json", help="carry the other methods over from an earlier --json result "
                   "of the same scene, pairs, seed and time limit (add or rerun one method alone)")
    p.add_argument("--run-dir", help="where per-method records go (resume/merge); default "
                   "runs/bench/<scene>-n<pairs>-s<seed>-t<limit>")
    p.add_argument("--threads", type=_COUNT, default=1, help="torch threads of the neural planners (default 1, so "
                   "that two benchmark processes can share two cores)")
    p.add_argument("--json")
    p.add_argument("--markdown")
    p.add_argument("--plot")
    p.add_argument("--ray", metavar="ADDRESS", help="shard the queries across a Ray cluster: local (this machine's "
                   "cores), auto (the cluster `ray start` runs here) or a head node's HOST:PORT")
    p.add_argument("--workers", type=_COUNT, help="with --ray: planner workers (default the cluster's CPUs / --threads)")


@command("bench", help="compare planners on the same pairs (exact Drake verdicts)", arguments=_bench_arguments)
def _cmd_bench(args) -> int:
    from pc_drake.benchmark import METHODS, plot_results, run_benchmark, to_markdown

    import torch

    torch.set_num_threads(args.threads)
    methods = [m for m in ",".join(args.methods).replace(" ", ",").split(",") if m] if args.methods else list(METHODS)
    label = Path(args.scene).stem
    run_dir = args.run_dir or (f"runs/bench/{label}-tasks-{Path(args.tasks).stem}-t{args.time_limit:g}" if args.tasks
                               else f"runs/bench/{label}-n{args.pairs}-s{args.seed}-t{args.time_limit:g}")
    options = dict(pairs=args.pairs, seed=args.seed, time_limit=args.time_limit, run_dir=run_dir, first=args.first,
                   reuse=args.reuse, tasks=args.tasks)
    if args.ray is None:
        if args.workers is not None:
            raise ConfigurationError("--workers goes with --ray")
        result = run_benchmark(args.scene, methods, **options)
    else:
        from pc_drake.cluster import connect
        from pc_drake.cluster.bench import ray_planners

        with connect(args.ray) as ray:
            result = run_benchmark(args.scene, methods, planners=ray_planners(ray, workers=args.workers,
                                                                              threads=args.threads), **options)
    if args.json:
        write_json_atomic(args.json, result, indent=1)
    text = to_markdown(result)
    if args.markdown:
        write_text_atomic(args.markdown, text)
    if args.plot:
        plot_results(result, args.plot)
    print(text)
    return 0


def _bench_suite_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="the suite (see --list)")
    p.add_argument("--list", action="store_true", help="list the suites")
    p.add_argument("--scenes", nargs="+", help="only these of the suite's scenes")
    p.add_argument("--methods", nargs="+", help="only these of the suite's methods (the table's others are carried over "
                   "from the table already written)")
    p.add_argument("--threads", type=_COUNT, default=1, help="torch threads of the neural planners (default 1)")
    p.add_argument("--file", help="another suites file (default benchmarks/suites.yaml)")


@command("bench-suite", arguments=_bench_suite_arguments,
         help="run a declared benchmark suite (benchmarks/suites.yaml), resumable")
def _cmd_bench_suite(args) -> int:
    from pc_drake.benchmark.suites import SUITES_FILE, load_suites, run_suite

    import torch

    suite = _chosen(args, load_suites(args.file or SUITES_FILE), lambda s: (
        f"{len(s.scenes)} scenes, {len(s.methods)} methods, {s.pairs} pairs, seed {s.seed}, {s.time_limit:g} s"))
    if suite is None:
        return 0
    torch.set_num_threads(args.threads)
    for path in run_suite(suite, scenes=_names(args.scenes), methods=_names(args.methods)):
        print(f"wrote {path} (.md, .png)")
    return 0


def _train_suite_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="the suite (see --list)")
    p.add_argument("--list", action="store_true", help="list the suites")
    p.add_argument("--scenes", nargs="+", help="only these of the suite's scenes")
    p.add_argument("--out-dir", help="models go to OUT_DIR/<scene>/<method>.pt (default: where pc-drake train puts them)")
    p.add_argument("--file", help="another trainings file (default benchmarks/trainings.yaml)")


@command("train-suite", arguments=_train_suite_arguments,
         help="train a declared suite of models (benchmarks/trainings.yaml), resumable")
def _cmd_train_suite(args) -> int:
    from pc_drake.benchmark.training_suites import TRAININGS_FILE, load_training_suites, run_training_suite

    suite = _chosen(args, load_training_suites(args.file or TRAININGS_FILE), lambda s: (
        f"{len(s.scenes)} scenes, {', '.join(sorted({r.method for r in s.recipes.values()}))}"))
    if suite is None:
        return 0
    for scene, path, trained in run_training_suite(suite, scenes=_names(args.scenes), out_dir=args.out_dir):
        print(f"{scene}: {path}" + ("" if trained else " (already made by this recipe: skipped)"))
    return 0


def _chosen(args, suites: dict, describe):
    """The suite ``args.name`` names; with ``--list`` (or no name) prints each suite, one line
    (``describe(suite)`` in brackets), and returns None."""
    if args.list or not args.name:
        for suite in suites.values():
            print(f"{suite.name}: {suite.description} ({describe(suite)})")
        return None
    if args.name not in suites:
        raise ConfigurationError(f"unknown suite {args.name!r}; suites: {', '.join(suites)}")
    return suites[args.name]
