"""Simulated executions: the scene as a discrete MultibodyPlant, a controller, the planner.

``build_execution(scene, planner, goals)`` makes the diagram

    PlannerSystem --desired_state--> InverseDynamicsController --generalized force--> plant
         ^ state                              ^ estimated state                         |
         +--------------------------------------------------------------------- state --+

with loggers on the measured and desired states and on the planner's status, and (optionally)
a MeshcatVisualizer. ``Execution.run()`` simulates until the last goal is reached (or the
planner gives up) and returns an ``ExecutionReport`` whose tracking error and minimum
clearance come from the *simulated* state, measured with the scene's exact Drake queries.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.errors import ConfigurationError
from pc_drake.execution.planner_system import PlannerStatus, PlannerSystem
from pc_drake.execution.timing import TimingConfig
from pc_drake.settings import COUNT, NON_NEGATIVE, OPTIONAL_NON_NEGATIVE, POSITIVE, check_fields

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["SimulationConfig", "Execution", "ExecutionReport", "build_execution", "apply_collision_filters"]


@dataclass
class SimulationConfig:
    """Settings of a simulated execution."""

    time_step: float = 1e-3
    """Discrete plant step (s)."""
    kp: float = 400.0
    """Inverse-dynamics controller stiffness (1/s^2, same for every joint)."""
    kd: float | None = None
    """Damping (1/s); default 2 sqrt(kp), critically damped."""
    ki: float = 0.0
    check_period: float = 0.02
    """How often the planner system looks at its goal input / the end of the motion (s)."""
    dwell: float = 0.25
    """Pause at each goal of a sequence (s)."""
    settle_time: float = 0.3
    """Simulated time after the last motion ends (s)."""
    max_time: float = 120.0
    """Simulated time cap (s)."""
    log_period: float = 0.005
    goal_tolerance: float = 0.02
    """A goal counts as reached when the final simulated q is within this (rad, max-abs)."""
    clearance_stride: int = 2
    """Every n-th logged state is measured with the exact clearance query."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise ``ConfigurationError`` (one line) on a setting no execution can use."""
        check_fields(self, {"time_step": POSITIVE, "kp": POSITIVE, "kd": OPTIONAL_NON_NEGATIVE, "ki": NON_NEGATIVE,
                            "check_period": POSITIVE, "dwell": NON_NEGATIVE, "settle_time": NON_NEGATIVE,
                            "max_time": POSITIVE, "log_period": POSITIVE, "goal_tolerance": POSITIVE,
                            "clearance_stride": COUNT}, "SimulationConfig.")


@dataclass(kw_only=True)
class ExecutionReport:
    """What happened in one simulated execution."""

    success: bool
    """Every goal planned and reached within ``goal_tolerance`` and no collision seen."""
    goals_reached: int
    goals: int
    plans: list
    """``PlanRecord`` dicts, one per planning event."""
    sim_time_s: float
    wall_time_s: float
    tracking_error_max: float
    """max over time of max-abs(q_measured - q_desired) (rad)."""
    tracking_error_rms: float
    final_error: float
    """max-abs(q_final - last goal) (rad)."""
    min_clearance_environment: float
    """Minimum exact distance robot-environment over the simulated motion (m)."""
    min_clearance_self: float
    """Minimum exact distance between robot links (SRDF-filtered pairs excluded) (m)."""
    collision_free: bool
    """No simulated state closer than 0 to the environment or itself."""
    times: np.ndarray = field(repr=False, default=None)
    q: np.ndarray = field(repr=False, default=None)
    q_desired: np.ndarray = field(repr=False, default=None)
    status: np.ndarray = field(repr=False, default=None)
    units: str = "rad"
    """Joint-space units of lengths and errors (``Scene.joint_units``)."""

    def to_dict(self) -> dict:
        out = {k: v for k, v in asdict(self).items() if k not in ("times", "q", "q_desired", "status")}
        return out

    def summary(self) -> str:
        plan_ms = [1e3 * p["plan_time_s"] for p in self.plans]
        lengths = [p["path_length"] for p in self.plans if p["status"] >= 0]
        durations = [p["duration"] for p in self.plans if p["status"] >= 0]
        lines = [
            f"goals reached: {self.goals_reached}/{self.goals} ({'success' if self.success else 'FAILED'})",
            f"plan time: {', '.join(f'{m:.0f}' for m in plan_ms)} ms",
            f"path length: {', '.join(f'{x:.2f}' for x in lengths)} {self.units} (total {sum(lengths):.2f})",
            f"motion duration: {', '.join(f'{x:.2f}' for x in durations)} s; simulated {self.sim_time_s:.2f} s "
            f"in {self.wall_time_s:.1f} s wall",
            f"tracking error: max {self.tracking_error_max:.4f} {self.units}, rms {self.tracking_error_rms:.4f} "
            f"{self.units}; final {self.final_error:.4f} {self.units}",
            f"min clearance (simulated): environment {self.min_clearance_environment * 100:.1f} cm, "
            f"self {self.min_clearance_self * 100:.1f} cm",
        ]
        for p in self.plans:
            if p["status"] < 0:
                lines.append(f"goal {p['goal_index']}: {PlannerStatus(p['status']).name}: {p['reason']}")
        return "\n".join(lines)


def apply_collision_filters(scene: Scene, plant, scene_graph) -> None:
    """Give a (new) plant of ``scene`` the collision filters of the scene's checker (SRDF pairs)."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    manager = scene_graph.collision_filter_manager()
    for a, b in scene.disabled_pairs:
        body_a = plant.GetBodyByName(a, scene.robot_instance) if plant.HasBodyNamed(a, scene.robot_instance) else None
        body_b = plant.GetBodyByName(b, scene.robot_instance) if plant.HasBodyNamed(b, scene.robot_instance) else None
        if body_a is None or body_b is None:
            continue
        set_a = GeometrySet(plant.GetCollisionGeometriesForBody(body_a))
        set_b = GeometrySet(plant.GetCollisionGeometriesForBody(body_b))
        manager.Apply(CollisionFilterDeclaration().ExcludeBetween(set_a, set_b))


class Execution:
    """A built execution diagram; ``run()`` simulates it."""

    def __init__(self, scene: Scene, diagram, plant, planner_system, loggers: dict, goals, q_initial, config, meshcat=None):
        from pydrake.systems.analysis import Simulator

        self.scene, self.diagram, self.plant = scene, diagram, plant
        self.planner_system = planner_system
        self.loggers = loggers
        self.goals = [np.asarray(g, dtype=float) for g in goals]
        self.q_initial = np.asarray(q_initial, dtype=float)
        self.config = config
        self.meshcat = meshcat
        self.simulator = Simulator(diagram)
        self.context = self.simulator.get_mutable_context()
        plant_context = plant.GetMyMutableContextFromRoot(self.context)
        plant.SetPositions(plant_context, self.q_initial)
        plant.SetVelocities(plant_context, np.zeros(scene.dof))

    def run(self, *, record: bool = False) -> ExecutionReport:
        """Simulate until the planner system is finished (plus ``settle_time``) or ``max_time``.

        Args:
            record: record a meshcat animation (needs a meshcat; see ``playback``).
        """
        cfg = self.config
        if record and self.meshcat is None:
            raise ConfigurationError("record=True needs the execution built with a meshcat")
        wall0 = time.perf_counter()
        if record:
            self.meshcat.StartRecording(frames_per_second=30.0, set_visualizations_while_recording=False)
        self.simulator.Initialize()
        system_context = self.planner_system.GetMyContextFromRoot(self.context)
        t = self.context.get_time()
        chunk = 0.1
        while t < cfg.max_time and not self.planner_system.finished(system_context):
            t = min(cfg.max_time, t + chunk)
            self.simulator.AdvanceTo(t)
        self.simulator.AdvanceTo(min(cfg.max_time + cfg.settle_time, t + cfg.settle_time))
        if record:
            self.meshcat.StopRecording()
            self.meshcat.PublishRecording()
        wall = time.perf_counter() - wall0
        return self._report(system_context, wall)

    def _log(self, name):
        log = self.loggers[name].FindLog(self.context)
        return log.sample_times(), log.data().T

    def _report(self, system_context, wall: float) -> ExecutionReport:
        cfg, dof = self.config, self.scene.dof
        times, x = self._log("state")
        _, xd = self._log("desired")
        _, status = self._log("status")
        q, qd = x[:, :dof], xd[:, :dof]
        n = min(len(q), len(qd))
        err = np.abs(q[:n] - qd[:n]).max(axis=1) if n else np.zeros(1)
        sample = q[:: max(1, cfg.clearance_stride)]
        clear = self.scene.clearance(sample, influence=1.0)
        records = [asdict(r) for r in self.planner_system.records(system_context)]
        final = q[-1]
        final_error = float(np.abs(final - self.goals[-1]).max()) if self.goals else 0.0
        # goal k is reached when the arm came within tolerance of it after its plan
        reached = 0
        for rec in records:
            if rec["status"] < 0:
                continue
            goal = np.asarray(rec["goal"])
            after = times >= rec["t_start"] + rec["duration"] - 1e-9
            if np.any(after) and np.abs(q[after] - goal).max(axis=1).min() <= cfg.goal_tolerance:
                reached += 1
        collision_free = bool(clear.environment.min() > 0.0 and clear.self.min() > 0.0)
        ok = reached == len(self.goals) and collision_free and all(r["status"] >= 0 for r in records)
        return ExecutionReport(
            units=self.scene.joint_units, success=bool(ok), goals_reached=reached, goals=len(self.goals), plans=records,
            sim_time_s=float(times[-1]) if len(times) else 0.0, wall_time_s=wall,
            tracking_error_max=float(err.max()), tracking_error_rms=float(np.sqrt(np.mean(err ** 2))),
            final_error=final_error, min_clearance_environment=float(clear.environment.min()),
            min_clearance_self=float(clear.self.min()), collision_free=collision_free,
            times=times, q=q, q_desired=qd, status=status,
        )


def build_execution(scene: Scene, planner, goals, *, q_initial, meshcat=None, timing: TimingConfig | None = None,
                    config: SimulationConfig | None = None) -> Execution:
    """The execution diagram for ``scene``: start at ``q_initial``, visit ``goals`` in order.

    Args:
        scene: the ``Scene``.
        planner: a ``TimeFieldPlanner`` for it.
        goals: one goal ``(dof,)`` or a sequence of them (rad).
        q_initial: the initial configuration (rad).
        meshcat: a ``Meshcat`` to visualize in (``playback.make_meshcat()``), or ``None``.
    """
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
    from pydrake.systems.controllers import InverseDynamicsController
    from pydrake.systems.primitives import LogVectorOutput

    config = config or SimulationConfig()
    config.validate()  # also when a setting was changed after construction
    q_initial = scene.validate_q(q_initial, name="q_initial")
    goals = np.asarray(goals, dtype=float)
    goals = goals[None] if goals.ndim == 1 else goals
    if goals.ndim != 2 or goals.shape[1] != scene.dof or len(goals) == 0:
        raise ConfigurationError(f"goals must be one or more configurations of {scene.dof} values")
    if not scene.is_free(q_initial):
        raise ConfigurationError("q_initial is in collision")
    robot_builder, _ = scene.make_builder(time_step=config.time_step)
    plant, scene_graph, builder = robot_builder.plant(), robot_builder.scene_graph(), robot_builder.builder()
    plant.Finalize()
    apply_collision_filters(scene, plant, scene_graph)
    kp = np.full(scene.dof, config.kp)
    kd = np.full(scene.dof, config.kd if config.kd is not None else 2.0 * np.sqrt(config.kp))
    ki = np.full(scene.dof, config.ki)
    # the scene's own continuous plant (same models) is the controller's model
    controller = builder.AddSystem(InverseDynamicsController(scene.plant, kp, ki, kd, False))
    controller.set_name("controller")
    system = builder.AddSystem(PlannerSystem(planner, goals=list(goals), timing=timing,
                                             check_period=config.check_period, dwell=config.dwell))
    builder.Connect(plant.get_state_output_port(), system.get_state_input_port())
    builder.Connect(plant.get_state_output_port(), controller.get_input_port_estimated_state())
    builder.Connect(system.get_desired_state_output_port(), controller.get_input_port_desired_state())
    builder.Connect(controller.get_output_port_control(), plant.get_applied_generalized_force_input_port())
    if plant.num_actuators() > 0:
        from pydrake.systems.primitives import ConstantVectorSource

        zero = builder.AddSystem(ConstantVectorSource(np.zeros(plant.num_actuated_dofs())))
        builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    loggers = {
        "state": LogVectorOutput(plant.get_state_output_port(), builder, config.log_period),
        "desired": LogVectorOutput(system.get_desired_state_output_port(), builder, config.log_period),
        "status": LogVectorOutput(system.get_status_output_port(), builder, config.log_period),
    }
    if meshcat is not None:
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        params.publish_period = 1.0 / 30.0
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    diagram = robot_builder.Build()
    return Execution(scene, diagram, diagram.plant(), system, loggers, list(goals), q_initial, config, meshcat)
