"""Meshcat playback of executions: recorded animation, end-effector paths, start/goal ghosts.

``record_execution`` simulates an ``Execution`` built with a meshcat while recording, then
draws the planned end-effector path of every plan as a line and translucent "ghosts" of the
robot at the start and at each goal; ``save_html`` writes the whole thing as one
self-contained HTML file (Drake's ``Meshcat.StaticHtml``) that opens offline and plays.
"""

from __future__ import annotations

import numpy as np

from pc_drake.scene.viewer import draw_ghost, end_effector_points, make_meshcat, save_html

__all__ = ["make_meshcat", "end_effector_points", "draw_ghost", "draw_execution", "record_execution", "save_html"]

PATH_COLORS = [(0.10, 0.75, 0.25, 1.0), (0.15, 0.45, 0.95, 1.0), (0.95, 0.55, 0.10, 1.0), (0.80, 0.20, 0.70, 1.0)]


def draw_execution(meshcat, scene, report, q_initial) -> None:
    """End-effector lines of every successful plan, ghosts at the start and every goal."""
    from pydrake.geometry import Rgba

    draw_ghost(meshcat, scene, q_initial, "start", rgba=(0.95, 0.95, 0.95, 0.25))
    for k, plan in enumerate(report.plans):
        draw_ghost(meshcat, scene, plan["goal"], f"goal_{plan['goal_index']}",
                   rgba=(0.2, 0.6, 1.0, 0.25) if plan["status"] >= 0 else (1.0, 0.2, 0.2, 0.3))
        if plan["status"] >= 0 and len(plan["waypoints"]) > 1 and scene.end_effector:
            dense, _ = scene.densify(np.asarray(plan["waypoints"]), resolution=0.05)
            color = PATH_COLORS[k % len(PATH_COLORS)]
            meshcat.SetLine(f"/pc_drake/paths/plan_{k}", end_effector_points(scene, dense), 4.0, Rgba(*color))


def record_execution(execution):
    """Run ``execution`` (built with a meshcat) while recording; draw its paths and ghosts."""
    report = execution.run(record=True)
    draw_execution(execution.meshcat, execution.scene, report, execution.q_initial)
    return report
