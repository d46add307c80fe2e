"""The whole pipeline in one call: load, plan, time-parameterize, simulate, record, write HTML."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_drake.errors import SceneError
from pc_drake.execution.playback import record_execution, save_html
from pc_drake.execution.simulation import ExecutionReport, SimulationConfig, build_execution
from pc_drake.execution.timing import TimingConfig
from pc_drake.execution.tours import load_tour
from pc_drake.planning import TimeFieldPlanner
from pc_drake.scene import Scene

__all__ = ["DemoResult", "run_demo", "DEFAULT_SCENE"]

DEFAULT_SCENE = "ur5_single_cabinet"


@dataclass(kw_only=True)
class DemoResult:
    report: ExecutionReport
    html: Path | None
    load_time_s: float
    total_time_s: float
    meshcat_url: str | None = None

    def summary(self) -> str:
        head = f"loaded scene and model in {self.load_time_s:.1f} s; total {self.total_time_s:.1f} s"
        tail = f"\nwrote {self.html}" if self.html else ""
        return f"{head}\n{self.report.summary()}{tail}"


def run_demo(scene=DEFAULT_SCENE, *, goals=None, q_start=None, html: str | Path | None = None, meshcat=None,
             method: str = "pc", model: str | Path | None = None, timing: TimingConfig | None = None,
             config: SimulationConfig | None = None) -> DemoResult:
    """Plan and execute the scene's demo tour (or ``goals``) with the shipped model.

    Args:
        scene: scene name, ``.yaml`` path or ``Scene``.
        goals: one goal or a sequence (rad); default the scene's tour (``systems/tours``).
        q_start: initial configuration; default the tour's start.
        html: write the recorded animation here (self-contained HTML).
        meshcat: show it live in this ``Meshcat`` (one is made when ``html`` is given).
    """
    from pc_drake.scene.viewer import make_meshcat

    t0 = time.perf_counter()
    if not hasattr(scene, "plant"):
        scene = Scene.load(scene)
    planner = TimeFieldPlanner.load(scene, method, path=model)
    tour = None
    if goals is None or q_start is None:
        try:
            tour = load_tour(scene)
        except SceneError:
            if goals is None:
                raise
            raise SceneError(f"scene {scene.name!r} has no demo tour to take the start from; pass --start "
                             "(q_start) with the goals") from None
    goals = tour.goals if goals is None else np.atleast_2d(scene.validate_q(goals, name="goal"))
    q_start = tour.q_start if q_start is None else scene.validate_q(q_start, name="start")
    if meshcat is None and html is not None:
        meshcat = make_meshcat()
    load_s = time.perf_counter() - t0
    execution = build_execution(scene, planner, goals, q_initial=q_start, meshcat=meshcat, timing=timing,
                                config=config)
    report = record_execution(execution) if meshcat is not None else execution.run()
    out = save_html(meshcat, html) if html is not None else None
    return DemoResult(report=report, html=out, load_time_s=load_s, total_time_s=time.perf_counter() - t0,
                      meshcat_url=meshcat.web_url() if meshcat else None)
