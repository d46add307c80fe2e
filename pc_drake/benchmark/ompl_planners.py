"""OMPL's RRT* and RRT-Connect (the PyPI ``ompl`` 2.x bindings) with Drake as validity checker.

The state space is the scene's planning box (``RealVectorStateSpace``, radians). States are
checked by the scene's ``SceneGraphCollisionChecker`` (the same padding and filters as every
other method); motions by OMPL's discrete motion validator at the scene's ``path_resolution``
(the resolution is set as a fraction of the space's maximum extent, so OMPL interpolates at
the same L2 step as our exact path check). RRT-Connect's path is then shortcut by OMPL's path
simplifier within the same time budget; RRT* runs until the time limit (it keeps improving
its path, as in the paper) and its best path is returned unsimplified.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.benchmark.method import MethodOutput, MethodUnavailable

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["OmplMethod"]


def _import_ompl():
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:  # pragma: no cover - the baselines extra is not installed
        raise MethodUnavailable(f"OMPL is not installed ({exc}); pip install -e '.[baselines]'") from None
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    return ob, og


class OmplMethod:
    def __init__(self, scene: Scene, name: str, *, time_limit: float = 5.0, seed: int = 0):
        ob, og = _import_ompl()
        from ompl import util as ou

        ou.RNG.setSeed(int(seed) + 1)
        self.scene, self.name, self.time_limit = scene, name, float(time_limit)
        self.ob, self.og = ob, og
        dof = scene.dof
        space = ob.RealVectorStateSpace(dof)
        bounds = ob.RealVectorBounds(dof)
        for i in range(dof):
            bounds.setLow(i, float(scene.q_min[i]))
            bounds.setHigh(i, float(scene.q_max[i]))
        space.setBounds(bounds)
        self.space = space
        self.setup = og.SimpleSetup(space)
        self.checks = 0

        def valid(state) -> bool:
            self.checks += 1
            return scene._free_one(np.fromiter((state[i] for i in range(dof)), float, dof))

        self._valid = valid  # keep the callback alive as long as the setup
        self.setup.setStateValidityChecker(valid)
        si = self.setup.getSpaceInformation()
        si.setStateValidityCheckingResolution(scene.path_resolution / space.getMaximumExtent())
        self.si = si
        self.info = {"ompl_planner": "RRTstar" if name == "rrt_star" else "RRTConnect",
                     "time_limit_s": self.time_limit, "resolution_fraction": si.getStateValidityCheckingResolution()}

    def _state(self, q):
        s = self.space.allocState()
        for i, v in enumerate(q):
            s[i] = float(v)
        return s

    def plan(self, q_start, q_goal) -> MethodOutput:
        og = self.og
        t0 = time.perf_counter()
        self.setup.clear()
        self.setup.setStartAndGoalStates(self._state(q_start), self._state(q_goal))
        planner = og.RRTstar(self.si) if self.name == "rrt_star" else og.RRTConnect(self.si)
        self.setup.setPlanner(planner)
        self.checks = 0
        solved = self.setup.solve(self.time_limit)
        exact = bool(solved) and self.setup.haveExactSolutionPath()
        if exact and self.name == "rrt_connect":
            left = self.time_limit - (time.perf_counter() - t0)
            if left > 0:
                self.setup.simplifySolution(left)
        path = np.zeros((0, self.scene.dof))
        if exact:
            p = self.setup.getSolutionPath()
            path = np.array([[p.getState(k)[i] for i in range(self.scene.dof)] for k in range(p.getStateCount())])
        return MethodOutput(path=path, claimed=exact, time_s=time.perf_counter() - t0, info={"state_checks": self.checks})
