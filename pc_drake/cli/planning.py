"""Planning commands: ``plan``, ``demo``."""

from __future__ import annotations

import argparse
import json


from pc_drake.cli.common import _NON_NEGATIVE, _scene, command, parse_vector
from pc_drake.errors import ConfigurationError


def _plan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene")
    p.add_argument("--start", nargs="+", required=True)
    p.add_argument("--goal", nargs="+", required=True)
    p.add_argument("--method", default="pc")
    p.add_argument("--model", help="model file (default models/<scene>/<method>.pt: the shipped one, or beside your scene file)")
    p.add_argument("--no-adaptive", action="store_true", help="plain bidirectional descent only")
    p.add_argument("--planner", choices=["default", "paper"], default="default",
                   help="default: straight segment, descent, roadmap route, adaptive rounds; paper: descent and the "
                        "paper's three adaptive rounds only")
    p.add_argument("--no-fast-fail", action="store_true",
                   help="replan even when start and goal reach only different components of the roadmap "
                        "(by default such a query is given up at once: on the benchmarks' pairs no planner joined "
                        "nearly all of them)")
    p.add_argument("--pocket-escape", type=_NON_NEGATIVE, metavar="SECONDS",
                   help="when the query fails with an end in a pocket that the roadmap does not reach (a reach pose "
                        "deep in a shelf), grow a tree out of it for up to SECONDS and plan on (default: "
                        "PlannerConfig.pocket_escape_s, 1 s; 0: off)")
    p.add_argument("--plot", help="PNG of the time field on a slice through the start, with the path")
    p.add_argument("--html", help="meshcat HTML page with the end-effector path")
    p.add_argument("--json", action="store_true")


@command("plan", help="plan one query with a trained time field", arguments=_plan_arguments)
def _cmd_plan(args) -> int:
    from pc_drake.planning.planner import Failure, PlannerConfig, TimeFieldPlanner

    scene = _scene(args)
    q_start = scene.validate_q(parse_vector(args.start, "--start"), name="--start")
    q_goal = scene.validate_q(parse_vector(args.goal, "--goal"), name="--goal")
    config = PlannerConfig.paper() if args.planner == "paper" else PlannerConfig()
    config.adaptive = not args.no_adaptive
    config.fast_fail = not args.no_fast_fail
    if args.pocket_escape is not None:
        config.pocket_escape_s = float(args.pocket_escape)
    planner = TimeFieldPlanner.load(scene, args.method, path=args.model, config=config)
    result = planner.plan(q_start, q_goal)
    if result.failure in (Failure.START_IN_COLLISION, Failure.GOAL_IN_COLLISION):
        raise ConfigurationError(result.reason)
    if args.plot:
        from pc_drake.planning.plots import plot_time_field_slice

        plot_time_field_slice(planner, q_start, q_goal, args.plot, plan=result)
    if args.html:
        from pc_drake.scene.viewer import SceneViewer

        viewer = SceneViewer(scene)
        viewer.show(q_goal if result.success else q_start)
        if len(result.path) > 1 and scene.end_effector:
            viewer.draw_path(result.path, rgba=(0.1, 0.8, 0.2, 1) if result.success else (0.9, 0.2, 0.1, 1))
        if result.success:  # the robot moving along the plan, with ghosts at the start and the goal
            viewer.animate(result.path)
        viewer.save_html(args.html)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        state = "success" if result.success else f"FAILED ({result.reason})"
        replanning = ("skipped (fast fail)" if result.failure == Failure.DISCONNECTED
                      else "used" if result.replanned else "not needed")
        source = {"": "", "straight": "; the straight segment is free"}.get(result.stage,
                                                                            f"; path from the {result.stage}")
        print(f"{scene.name}: {state}; {len(result.path)} waypoints, length {result.length:.3f} {scene.joint_units}, "
              f"{result.time_s * 1e3:.1f} ms, {result.iterations} iterations, adaptive replanning "
              f"{replanning}{source}")
        if result.failure == Failure.DISCONNECTED:
            print("the roadmap is sparse, so this is no proof that no path exists: --no-fast-fail replans anyway")
    return 0 if result.success else 1


def _demo_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default="ur5_single_cabinet")
    p.add_argument("--goal", nargs="+", action="append",
                   help="a goal (rad); repeat for a sequence; default the scene's tour (systems/tours)")
    p.add_argument("--start", nargs="+", help="initial configuration (rad); default the tour's start")
    p.add_argument("--html", help="write the recorded animation as a self-contained HTML file")
    p.add_argument("--live", action="store_true", help="also serve meshcat live until Ctrl-C")
    p.add_argument("--method", default="pc")
    p.add_argument("--model", help="model file (default models/<scene>/<method>.pt: the shipped one, or beside your scene file)")
    p.add_argument("--json", action="store_true")


@command("demo", help="plan, time, simulate and record a tour of goals (shipped model)", arguments=_demo_arguments)
def _cmd_demo(args) -> int:
    from pc_drake.execution.demo import run_demo
    from pc_drake.scene import Scene

    scene = Scene.load(args.scene)
    goals = None
    if args.goal:
        goals = [scene.validate_q(parse_vector(g, "--goal"), name="--goal") for g in args.goal]
    q_start = scene.validate_q(parse_vector(args.start, "--start"), name="--start") if args.start else None
    if q_start is not None and not scene.is_free(q_start):
        raise ConfigurationError("--start is in collision")
    for k, g in enumerate(goals or []):
        if not scene.is_free(g):
            raise ConfigurationError(f"--goal {k + 1} is in collision")
    meshcat = None
    if args.live:
        from pc_drake.scene.viewer import make_meshcat

        meshcat = make_meshcat()
        print(f"meshcat: {meshcat.web_url()}", flush=True)
    result = run_demo(scene, goals=goals, q_start=q_start, html=args.html, meshcat=meshcat, method=args.method,
                      model=args.model)
    if args.json:
        print(json.dumps({**result.report.to_dict(), "html": str(result.html) if result.html else None,
                          "total_time_s": result.total_time_s}, indent=2))
    else:
        print(f"{scene.name}: {result.summary()}")
    if args.live:
        import time

        print("serving meshcat (the recording plays there); Ctrl-C to stop", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0 if result.report.success else 1
