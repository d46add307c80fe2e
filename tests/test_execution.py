"""The Drake systems layer: time parameterization, PlannerSystem ports and events,
simulated executions (single and multi-goal), bad goals, meshcat recording, the demo CLI."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.trajectories import Trajectory

from pc_drake.cli import main
from pc_drake.errors import ConfigurationError
from pc_drake.execution import (PlannerStatus, PlannerSystem, SimulationConfig, TimingConfig, build_execution,
                                load_tour, parameterize_path, record_execution, sample_trajectory)
from pc_drake.execution.timing import shortcut_path
from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from tests.conftest import colliding_and_free

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")


@pytest.fixture(scope="module")
def planner(arm4):
    return TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False))


@pytest.fixture(scope="module")
def tour(arm4):
    return load_tour(arm4)


@pytest.fixture(scope="module")
def planned(planner, tour):
    result = planner.plan(tour.q_start, tour.goals[0])
    assert result.success, result.reason
    return result


# ----------------------------------------------------------------------- timing
def test_parameterized_path_respects_limits_and_stays_free(arm4, planned):
    timed = parameterize_path(arm4, planned.path, TimingConfig())
    t, q, qd, qdd = sample_trajectory(timed.trajectory, dt=0.002)
    # limits hold between Toppra's grid points too (sampled 5x finer than its grid)
    assert np.max(np.abs(qd) / timed.velocity_limits) <= 1.01
    assert np.max(np.abs(qdd) / timed.acceleration_limits) <= 1.02
    np.testing.assert_allclose(q[0], planned.path[0], atol=1e-9)
    np.testing.assert_allclose(q[-1], planned.path[-1], atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-6)  # starts and ends at rest
    assert arm4.check_path(q).free  # the timed, smoothed motion itself passes the exact check
    # velocity limits come from the model file (arm4.sdf: 2 rad/s), scaled
    np.testing.assert_allclose(timed.velocity_limits, 0.8 * np.asarray(arm4.plant.GetVelocityUpperLimits()))


def test_timing_limits_are_configurable(arm4, planned):
    slow = parameterize_path(arm4, planned.path, TimingConfig(velocity_scale=0.2, acceleration=1.0))
    fast = parameterize_path(arm4, planned.path, TimingConfig())
    assert slow.duration > 1.5 * fast.duration
    _, _, qd, qdd = sample_trajectory(slow.trajectory, dt=0.005)
    assert np.max(np.abs(qdd)) <= 1.02


def test_shortcut_never_lengthens_and_stays_free(arm4, planned):
    short = shortcut_path(arm4, planned.path, 60, np.random.default_rng(0))
    assert arm4.path_length(short) <= arm4.path_length(planned.path) + 1e-9
    assert arm4.check_path(short).free
    np.testing.assert_allclose(short[[0, -1]], planned.path[[0, -1]])


def test_colliding_path_is_refused(arm4):
    bad, free = colliding_and_free(arm4, seed=3)
    with pytest.raises(ConfigurationError, match="collides"):
        parameterize_path(arm4, np.stack([free, bad]))


# ----------------------------------------------------------------- the system
def _open_loop_diagram(planner, q0, goal):
    builder = DiagramBuilder()
    system = builder.AddSystem(PlannerSystem(planner, q_initial=q0))
    source = builder.AddSystem(ConstantVectorSource(np.asarray(goal, dtype=float)))
    builder.Connect(source.get_output_port(), system.get_goal_input_port())
    diagram = builder.Build()
    return diagram, system, source


def test_ports(planner, arm4):
    system = PlannerSystem(planner, q_initial=np.zeros(4))
    assert system.get_goal_input_port().size() == arm4.dof
    assert system.get_state_input_port().size() == 2 * arm4.dof
    assert system.get_desired_state_output_port().size() == 2 * arm4.dof
    assert system.get_status_output_port().size() == 3
    assert system.get_trajectory_output_port().get_name() == "trajectory"


def test_plans_on_initialization_not_on_output_evaluation(planner, tour, monkeypatch):
    diagram, system, _ = _open_loop_diagram(planner, tour.q_start, tour.goals[0])
    calls = []
    original = planner.plan
    monkeypatch.setattr(planner, "plan", lambda *a, **k: calls.append(1) or original(*a, **k))
    simulator = Simulator(diagram)
    simulator.Initialize()
    ctx = system.GetMyContextFromRoot(simulator.get_context())
    assert len(calls) == 1
    status = system.get_status_output_port().Eval(ctx)
    assert status[0] == PlannerStatus.EXECUTING and status[1] == 0 and status[2] == 1
    for _ in range(5):  # outputs read the stored plan; they never plan
        desired = system.get_desired_state_output_port().Eval(ctx)
        traj = system.get_trajectory_output_port().Eval(ctx)
    assert len(calls) == 1
    assert isinstance(traj, Trajectory)
    np.testing.assert_allclose(desired[:4], tour.q_start, atol=1e-9)
    np.testing.assert_allclose(desired[4:], 0.0, atol=1e-9)
    end = traj.end_time()
    simulator.AdvanceTo(end + 0.1)  # periodic checks with an unchanged goal: no new plan
    assert len(calls) == 1
    assert system.current_status(ctx) == PlannerStatus.REACHED
    np.testing.assert_allclose(system.get_desired_state_output_port().Eval(ctx)[:4], tour.goals[0], atol=1e-9)


def test_new_goal_on_the_input_triggers_a_plan(planner, tour):
    diagram, system, source = _open_loop_diagram(planner, tour.q_start, tour.goals[0])
    simulator = Simulator(diagram)
    simulator.Initialize()
    root = simulator.get_mutable_context()
    ctx = system.GetMyContextFromRoot(root)
    first_end = system.get_trajectory_output_port().Eval(ctx).end_time()
    simulator.AdvanceTo(first_end + 0.05)
    source.get_mutable_source_value(source.GetMyMutableContextFromRoot(root)).SetFromVector(tour.goals[1])
    simulator.AdvanceTo(first_end + 0.1)
    records = system.records(ctx)
    assert len(records) == 2 and records[1].goal_index == 1
    np.testing.assert_allclose(records[1].goal, tour.goals[1])
    assert system.current_status(ctx) == PlannerStatus.EXECUTING


@pytest.mark.parametrize("kind", ["collision", "limits", "nan"])
def test_bad_goal_holds_and_reports(planner, arm4, tour, kind):
    bad = {"collision": colliding_and_free(arm4, seed=1)[0],
           "limits": np.full(4, 10.0),
           "nan": np.full(4, np.nan)}[kind]
    diagram, system, _ = _open_loop_diagram(planner, tour.q_start, bad)
    simulator = Simulator(diagram)
    simulator.Initialize()  # must not raise inside the simulator loop
    simulator.AdvanceTo(0.3)
    ctx = system.GetMyContextFromRoot(simulator.get_context())
    status = system.get_status_output_port().Eval(ctx)
    assert status[0] == PlannerStatus.BAD_GOAL
    desired = system.get_desired_state_output_port().Eval(ctx)
    np.testing.assert_allclose(desired[:4], tour.q_start)  # the arm holds where it is
    np.testing.assert_allclose(desired[4:], 0.0)
    assert system.records(ctx)[0].reason


def test_needs_state_or_initial_configuration(planner):
    builder = DiagramBuilder()
    builder.AddSystem(PlannerSystem(planner, goals=[np.zeros(4)]))
    simulator = Simulator(builder.Build())
    with pytest.raises(ConfigurationError, match="q_initial"):
        simulator.Initialize()


# ------------------------------------------------------------- simulation
FAST = SimulationConfig(time_step=2e-3, settle_time=0.2, log_period=0.01)


def test_simulated_execution_reaches_the_goal(arm4, planner, tour):
    execution = build_execution(arm4, planner, tour.goals[0], q_initial=tour.q_start, config=FAST)
    report = execution.run()
    assert report.success, report.summary()
    assert report.goals_reached == 1
    assert report.final_error <= FAST.goal_tolerance  # stated tolerance: 0.02 rad per joint
    assert report.tracking_error_max < 0.05
    assert report.collision_free and report.min_clearance_environment > 0.0
    # the measured clearance comes from the simulated states (not the plan)
    assert len(report.q) > 10 and not np.allclose(report.q, report.q_desired)


def test_multi_goal_sequence_runs_in_order(arm4, planner, tour):
    goals = tour.goals[:2]
    execution = build_execution(arm4, planner, goals, q_initial=tour.q_start, config=FAST)
    report = execution.run()
    assert report.success, report.summary()
    assert [p["goal_index"] for p in report.plans] == [0, 1]
    assert report.plans[1]["t_start"] >= report.plans[0]["t_start"] + report.plans[0]["duration"]
    final = report.q[-1]
    np.testing.assert_allclose(final, goals[1], atol=FAST.goal_tolerance)


def test_a_failed_goal_in_a_sequence_is_reported_and_skipped(arm4, planner, tour):
    bad = colliding_and_free(arm4, seed=1)[0]
    execution = build_execution(arm4, planner, [bad, tour.goals[0]], q_initial=tour.q_start, config=FAST)
    report = execution.run()
    assert not report.success
    assert report.plans[0]["status"] == PlannerStatus.BAD_GOAL
    assert report.plans[1]["status"] == PlannerStatus.EXECUTING
    assert report.goals_reached == 1


def test_build_execution_rejects_bad_input(arm4, planner, tour):
    with pytest.raises(ConfigurationError):
        build_execution(arm4, planner, np.zeros(3), q_initial=tour.q_start)
    with pytest.raises(ConfigurationError, match="collision"):
        build_execution(arm4, planner, tour.goals[0], q_initial=colliding_and_free(arm4, seed=1)[0])


def test_recording_and_html(arm4, planner, tour, tmp_path):
    from pc_drake.scene.viewer import make_meshcat, save_html

    sizes = {}
    for record in (False, True):
        meshcat = make_meshcat()
        execution = build_execution(arm4, planner, tour.goals[0], q_initial=tour.q_start, meshcat=meshcat,
                                    config=FAST)
        report = record_execution(execution) if record else execution.run()
        assert report.success
        path = save_html(meshcat, tmp_path / f"run_{record}.html")
        sizes[record] = path.stat().st_size
        text = path.read_text()
        assert "<html" in text[:2000].lower()
        assert 'src="http' not in text and "src='http" not in text  # opens offline: scripts inlined
    # the recorded animation (30 fps over a motion of seconds) is in the page
    assert sizes[True] > sizes[False] + 5_000


# ---------------------------------------------------------------------- CLI
def test_demo_cli_writes_html(tmp_path, capsys, tour):
    out = tmp_path / "demo.html"
    goal = " ".join(f"{v:.6f}" for v in tour.goals[0])
    start = " ".join(f"{v:.6f}" for v in tour.q_start)
    code = main(["demo", "arm4_crafted", "--start", *start.split(), "--goal", *goal.split(), "--html", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert out.stat().st_size > 100_000
    assert "goals reached: 1/1" in text and "tracking error" in text and "min clearance" in text


def test_demo_cli_bad_goal_exits_2(capsys, arm4):
    bad = colliding_and_free(arm4, seed=1)[0]
    code = main(["demo", "arm4_crafted", "--goal", *[f"{v:.6f}" for v in bad]])
    err = capsys.readouterr().err
    assert code == 2 and "collision" in err and len(err.strip().splitlines()) == 1
    assert main(["demo", "arm4_crafted", "--goal", "1", "2"]) == 2


def test_every_scene_has_a_tour(scene):
    tour = load_tour(scene)
    assert len(tour.goals) >= 3
    assert scene.is_free(tour.q_start) and np.all(scene.is_free(tour.goals))


@pytest.mark.slow
def test_demo_every_scene(scene, tmp_path):
    from pc_drake.execution import run_demo

    result = run_demo(scene, html=tmp_path / f"{scene.name}.html")
    assert result.report.success, result.report.summary()
    assert result.total_time_s < 60
