"""The benchmark harness: PC-Planner, its neural baselines, OMPL's sampling planners, LazyPRM*
and FMM on the same pairs, every success verified by the same exact Drake path check."""

from pc_drake.benchmark.harness import SCHEMA, run_benchmark, verify
from pc_drake.benchmark.tables import plot_results, to_markdown
from pc_drake.benchmark.methods import METHODS, NEURAL, SAMPLING, MethodOutput, MethodUnavailable, make_method

__all__ = ["run_benchmark", "to_markdown", "plot_results", "verify", "SCHEMA",
           "METHODS", "NEURAL", "SAMPLING", "MethodOutput", "MethodUnavailable", "make_method"]
