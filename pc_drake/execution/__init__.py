"""Drake systems around a trained planner: the ``PlannerSystem`` LeafSystem, time
parameterization (Toppra), simulated executions, meshcat playback and the demo."""

from pc_drake.execution.demo import DemoResult, run_demo
from pc_drake.execution.planner_system import PlannerStatus, PlannerSystem, PlanRecord
from pc_drake.execution.playback import draw_execution, draw_ghost, record_execution
from pc_drake.execution.simulation import Execution, ExecutionReport, SimulationConfig, build_execution
from pc_drake.execution.timing import TimedPath, TimingConfig, parameterize_path, sample_trajectory
from pc_drake.execution.tours import Tour, load_tour

__all__ = [
    "PlannerSystem", "PlannerStatus", "PlanRecord",
    "TimingConfig", "TimedPath", "parameterize_path", "sample_trajectory",
    "SimulationConfig", "Execution", "ExecutionReport", "build_execution",
    "draw_execution", "draw_ghost", "record_execution",
    "Tour", "load_tour", "DemoResult", "run_demo",
]
