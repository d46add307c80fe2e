"""Planning with a trained time field."""

from pc_drake.planning.descent import DescentResult, bidirectional_descent, descent_velocities
from pc_drake.planning.evaluate import TestPairs, evaluate_planner, make_test_pairs, summarize
from pc_drake.planning.planner import CollisionOracle, ExactOracle, Failure, PlannerConfig, PlanResult, TimeFieldPlanner

__all__ = [
    "TimeFieldPlanner", "PlannerConfig", "PlanResult", "Failure", "CollisionOracle", "ExactOracle",
    "bidirectional_descent", "descent_velocities", "DescentResult",
    "TestPairs", "make_test_pairs", "evaluate_planner", "summarize",
]
