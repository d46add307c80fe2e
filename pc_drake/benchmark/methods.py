"""The planners the benchmark compares, behind one interface.

A method answers ``plan(q_start, q_goal) -> MethodOutput(path=, claimed=, time_s=, info=)``; its
claim alone never makes a success: the harness verifies every claimed path with the scene's exact
Drake path check at ``path_resolution`` (and that it joins the query's start and goal).
"""

from __future__ import annotations

import hashlib
import time
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.benchmark.method import MethodOutput, MethodUnavailable
from pc_drake.data.roadmap import RoadmapError, default_roadmap_path
from pc_drake.errors import ConfigurationError
from pc_drake.model.io import default_model_path
from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from pc_drake.planning.planner import route_config

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["MethodOutput", "METHODS", "NEURAL", "SAMPLING", "make_method", "MethodUnavailable", "neural_model_sha256",
           "model_of"]

NEURAL = ["ntfields", "pntfields", "pc_noadapt", "pc_paper", "pc"]
SAMPLING = ["rrt_star", "rrt_connect", "lazy_prm_star"]
METHODS = SAMPLING + ["fmm"] + NEURAL


_MODEL_OF = {"ntfields": "ntfields", "pntfields": "pntfields", "pc_noadapt": "pc", "pc_paper": "pc", "pc": "pc"}


def model_of(name: str) -> str | None:
    """The trained model behind benchmark method ``name`` ('pc' for pc, pc_paper, pc_noadapt), or None."""
    return _MODEL_OF.get(name)


def _planner_config(name: str):

    # the other neural methods are their fields alone: the plain descent, no straight segment first
    return {"pc": PlannerConfig(), "pc_paper": PlannerConfig.paper()}.get(name, PlannerConfig(adaptive=False,
                                                                                          straight_first=False))


_COST_ONLY = ("replan_batch",)
"""Planner settings left out of ``neural_model_sha256``: they change what a query costs, never its answer
(``tests/test_lockstep.py``), so records made with another value stay current."""


def neural_model_sha256(scene: Scene, name: str) -> str | None:
    """SHA-256 (16 hex digits) of what decides neural method ``name``'s answers: its model file, the
    compiled descent's version (``compiled_field.KERNEL_VERSION``), its planner settings and, for the
    planner with the roadmap tier, the roadmap beside the model and the route's settings; None for other
    methods or no file."""
    from dataclasses import asdict


    if name not in _MODEL_OF or not default_model_path(scene, _MODEL_OF[name]).is_file():
        return None
    from pc_drake.planning.compiled_field import KERNEL_VERSION

    digest = hashlib.sha256(default_model_path(scene, _MODEL_OF[name]).read_bytes())
    # the compiled descent's arithmetic: a change of its round-off changes the paths of descents that wander
    digest.update(KERNEL_VERSION.encode())
    config = _planner_config(name)
    settings = {k: v for k, v in asdict(config).items() if k not in _COST_ONLY}
    settings.pop("pocket_escape_batches")  # the harness plans one query at a time
    if not (config.adaptive and config.roadmap):
        settings["pocket_escape_s"] = 0.0  # no escape without the roadmap tier (the value its records were made with)
    digest.update(repr(sorted(settings.items())).encode())
    roadmap = default_roadmap_path(scene)
    if config.adaptive and config.roadmap and roadmap.is_file():
        digest.update(roadmap.read_bytes())
        digest.update(repr(sorted(asdict(route_config(config)).items())).encode())
    return digest.hexdigest()[:16]


class NeuralMethod:
    """A trained time field (``ntfields``, ``pntfields``, ``pc``) planned one query at a time."""

    def __init__(self, scene: Scene, name: str):
        model_method = _MODEL_OF[name]

        path = default_model_path(scene, model_method)
        if not path.is_file():
            raise MethodUnavailable(f"no trained {model_method} model for {scene.name} ({path}); "
                                    f"train it with `pc-drake train {scene.name} --method {model_method}`")

        try:
            self.planner = TimeFieldPlanner.load(scene, model_method, config=_planner_config(name))
        except RoadmapError as exc:
            raise MethodUnavailable(str(exc)) from None
        self.info = {"model": str(path), "model_sha256": neural_model_sha256(scene, name),
                     "training": self.planner.manifest.get("training", {}),
                     "roadmap": None if self.planner.router is None else
                     {k: self.planner.router.roadmap.info.get(k) for k in ("nodes", "edges", "build_s", "built_at")}}
        # warm-up: the first torch call pays one-time costs that no query should carry
        q = scene.sample_free(2, np.random.default_rng(0))
        self.planner.plan(q[0], q[1])

    def plan(self, q_start, q_goal) -> MethodOutput:
        t0 = time.perf_counter()
        r = self.planner.plan(q_start, q_goal)
        return MethodOutput(path=r.path, claimed=r.success, time_s=time.perf_counter() - t0,
                            info={"replanned": r.replanned, "reason": r.reason, "iterations": r.iterations,
                             "stage": r.stage})


def _ompl(scene: Scene, name: str, *, time_limit: float, seed: int, fmm_cells):
    from pc_drake.benchmark.ompl_planners import OmplMethod

    return OmplMethod(scene, name, time_limit=time_limit, seed=seed)


def _lazy_prm_star(scene: Scene, name: str, *, time_limit: float, seed: int, fmm_cells):
    from pc_drake.benchmark.lazy_prm import LazyPRMStar

    return LazyPRMStar(scene, time_limit=time_limit, seed=seed)


def _fmm(scene: Scene, name: str, *, time_limit: float, seed: int, fmm_cells):
    from pc_drake.benchmark.fmm import FMMMethod, default_fmm_cells

    return FMMMethod(scene, cells=fmm_cells or default_fmm_cells(scene.dof))


def _neural(scene: Scene, name: str, *, time_limit: float, seed: int, fmm_cells):
    return NeuralMethod(scene, name)  # pc_paper: the paper's planner (descent + its three adaptive rounds)


FACTORIES = {"rrt_star": _ompl, "rrt_connect": _ompl, "lazy_prm_star": _lazy_prm_star, "fmm": _fmm,
             **{name: _neural for name in NEURAL}}
"""How each benchmark method is built: ``factory(scene, name, time_limit=, seed=, fmm_cells=)``."""


def make_method(scene: Scene, name: str, *, time_limit: float = 5.0, seed: int = 0, fmm_cells: int | None = None):
    """The method ``name`` (one of ``METHODS``) for ``scene``; raises ``MethodUnavailable``."""
    if name not in FACTORIES:
        raise ConfigurationError(f"unknown method {name!r}; choose from {', '.join(METHODS)}")
    return FACTORIES[name](scene, name, time_limit=time_limit, seed=seed, fmm_cells=fmm_cells)
