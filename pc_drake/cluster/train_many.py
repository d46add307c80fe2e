"""``pc-drake train-many``: one Ray task per (scene, method), each resumable.

The driver (the machine that runs the command) owns every file, exactly where ``pc-drake train``
writes it: the model, its manifest and loss plot, the roadmap, and the run folder with its
checkpoint. A task trains in a scratch folder of its worker and sends each checkpoint to a small
actor on the driver (``CheckpointStore``), which writes it into the run folder; a task whose worker
dies is retried by Ray and resumes from there, and so does a job started again with ``--resume``.
At the end the task returns its files and the driver writes them. Workers need the scene files,
and the models that ``--init`` names are sent with the task.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from pc_drake.errors import PcDrakeError, first_line
from pc_drake.files import write_bytes_atomic

__all__ = ["TrainTask", "TaskOutcome", "plan_tasks", "train_many", "CheckpointStore"]


@dataclass(frozen=True)
class TrainTask:
    """One training: where the driver keeps its files and what the worker runs."""

    source: str
    """What ``Scene.load`` takes on the worker (a built-in name or an absolute scene-file path)."""
    scene: str
    method: str
    out: str
    run_dir: str
    options: dict = field(default_factory=dict)
    """Keyword arguments of ``pc_drake.pipeline.train`` (minutes, steps, overrides, speeds)."""

    @property
    def key(self) -> str:
        return f"{self.scene}/{self.method}"


@dataclass(kw_only=True)
class TaskOutcome:
    task: TrainTask | None
    spec: str
    method: str
    ok: bool
    error: str | None = None
    manifest: dict | None = None
    attempts: int = 1
    resumed: bool = False


def plan_tasks(specs: list[str], methods: list[str], *, out_dir: str | None = None, runs_dir: str | None = None,
               options: dict | None = None,
               options_for: Callable[[object, str, dict], dict] | None = None) -> tuple[list[TrainTask], list[TaskOutcome]]:
    """Tasks for every (scene, method); a scene that does not load fails here, with its one line.

    ``out_dir`` puts the models under ``OUT_DIR/<scene>/<method>.pt`` and ``runs_dir`` the run
    folders under ``RUNS_DIR/<scene>/<method>`` (default: where ``pc-drake train`` puts them).
    ``options_for(scene, method, options)``: a task's own options (the CLI fills in the budget and a
    warm start's pairs where the command and the scene file are silent, as ``pc-drake train`` does);
    a ``PcDrakeError`` there fails that task with its one line."""
    from pc_drake.model.io import model_output_path
    from pc_drake.paths import scene_runs_dir
    from pc_drake.scene import Scene

    tasks, failed = [], []
    for spec in specs:
        try:
            scene = Scene.load(spec)
        except PcDrakeError as exc:
            failed += [TaskOutcome(task=None, spec=spec, method=m, ok=False, error=first_line(exc)) for m in methods]
            continue
        for method in methods:
            out = Path(out_dir) / scene.name / f"{method}.pt" if out_dir else model_output_path(scene, method)
            run_dir = Path(runs_dir) / scene.name / method if runs_dir else scene_runs_dir(scene) / method
            task_options = dict(options or {})
            if options_for is not None:
                try:
                    task_options = options_for(scene, method, task_options)
                except PcDrakeError as exc:
                    failed.append(TaskOutcome(task=None, spec=spec, method=method, ok=False, error=first_line(exc)))
                    continue
            tasks.append(TrainTask(scene.source, scene.name, method, str(Path(out).resolve()), str(run_dir.resolve()),
                                   task_options))
    return tasks, failed


class CheckpointStore:
    """Keeps each task's latest checkpoint in its run folder on the driver (a Ray actor pinned to the
    driver's node), and what the tasks report about themselves."""

    def __init__(self, run_dirs: dict, resume: bool):
        self.run_dirs = {k: Path(v) for k, v in run_dirs.items()}
        self.fresh = set() if resume else set(run_dirs)  # without --resume an old checkpoint is not used
        self.attempts: dict[str, int] = {}
        self.running: set[str] = set()

    def get(self, key: str) -> bytes | None:
        path = self.run_dirs[key] / "checkpoint.pt"
        return None if key in self.fresh or not path.is_file() else path.read_bytes()

    def put(self, key: str, data: bytes) -> None:
        write_bytes_atomic(self.run_dirs[key] / "checkpoint.pt", data)
        self.fresh.discard(key)

    def started(self, key: str) -> int:
        self.attempts[key] = self.attempts.get(key, 0) + 1
        self.running.add(key)
        return self.attempts[key]

    def finished(self, key: str) -> None:
        self.running.discard(key)

    def status(self) -> tuple[list, dict]:
        return sorted(self.running), dict(self.attempts)


def _train_task(task: TrainTask, store, init: bytes | None, roadmap: bytes | None, threads: int) -> dict:
    """Run on a worker: train in a scratch folder, checkpoints to ``store``; returns the files."""
    import logging

    import ray

    import pydrake.common  # noqa: F401
    from pc_drake.pipeline import train
    from pc_drake.scene import Scene

    logging.getLogger("drake").setLevel(logging.WARNING)
    ray.get(store.started.remote(task.key))
    try:
        with tempfile.TemporaryDirectory(prefix="pc_drake_task_") as tmp:
            tmp = Path(tmp)
            out, run_dir = tmp / "out" / Path(task.out).name, tmp / "run"
            run_dir.mkdir(parents=True)
            out.parent.mkdir(parents=True)
            checkpoint = ray.get(store.get.remote(task.key))
            if checkpoint is not None:
                (run_dir / "checkpoint.pt").write_bytes(checkpoint)
            if roadmap is not None:  # the driver's roadmap beside the model: reused when it serves
                (out.parent / "roadmap.npz").write_bytes(roadmap)
            init_path = None
            if init is not None:
                init_path = tmp / "init.pt"
                init_path.write_bytes(init)
            options = dict(task.options)
            options["overrides"] = {**options.get("overrides", {}), "threads": threads}
            try:
                scene = Scene.load(task.source)
                _, manifest = train(scene, task.method, resume=checkpoint is not None, out=out, run_dir=run_dir,
                                    progress=False, init=init_path,
                                    on_checkpoint=lambda p: ray.get(store.put.remote(task.key, p.read_bytes())),
                                    **options)
            except PcDrakeError as exc:
                return {"error": first_line(exc)}
            files = {p.name: p.read_bytes() for p in out.parent.iterdir() if p.is_file()}
            summary = run_dir / "summary.json"
            return {"files": files, "summary": summary.read_bytes() if summary.is_file() else None,
                    "scratch": str(tmp), "manifest": manifest, "resumed": checkpoint is not None}
    finally:
        ray.get(store.finished.remote(task.key))


def _write_outputs(task: TrainTask, result: dict) -> dict:
    """The task's files into the driver's folders (the worker named them as the driver does); the
    scratch folder's name in the manifest becomes the driver's."""
    import json

    out = Path(task.out)
    scratch_out, scratch_run = f"{result['scratch']}/out", f"{result['scratch']}/run"
    for name, data in result["files"].items():
        if name == out.with_suffix(".json").name:
            data = data.decode().replace(scratch_out, str(out.parent)).replace(scratch_run, task.run_dir).encode()
        write_bytes_atomic(out.with_name(name), data)
    if result.get("summary") is not None:
        write_bytes_atomic(Path(task.run_dir) / "summary.json", result["summary"])
    return json.loads(out.with_suffix(".json").read_text())


def train_many(ray, tasks: list[TrainTask], *, threads: int = 1, resume: bool = False, init: str | None = None,
               retries: int = 3, progress: bool = True) -> list[TaskOutcome]:
    """Run ``tasks`` on the cluster (``threads`` CPUs each); returns one outcome per task, in order.

    A task whose worker dies is retried up to ``retries`` times and resumes from its checkpoint; a
    task that fails with a ``PcDrakeError`` (a bad setting, say) is not retried, and the others go
    on. ``init`` (a model file on the driver) warm-starts every task."""
    from ray.exceptions import RayError
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy
    from tqdm import tqdm

    for task in tasks:
        Path(task.run_dir).mkdir(parents=True, exist_ok=True)
    here = ray.get_runtime_context().get_node_id()
    store = ray.remote(num_cpus=0)(CheckpointStore).options(
        scheduling_strategy=NodeAffinitySchedulingStrategy(node_id=here, soft=False)).remote(
        {t.key: t.run_dir for t in tasks}, resume)
    init_bytes = Path(init).read_bytes() if init else None
    remote = ray.remote(num_cpus=threads, max_retries=retries)(_train_task)
    refs = {}
    for i, task in enumerate(tasks):
        roadmap = Path(task.out).with_name("roadmap.npz")
        refs[remote.remote(task, store, init_bytes, roadmap.read_bytes() if roadmap.is_file() else None, threads)] = i
    outcomes: list[TaskOutcome | None] = [None] * len(tasks)
    bar = tqdm(total=len(tasks), desc="train-many", unit="task", disable=not progress, dynamic_ncols=True)
    pending, failed, t0 = list(refs), 0, time.perf_counter()
    while pending:
        done, pending = ray.wait(pending, num_returns=1, timeout=2.0)
        for ref in done:
            task = tasks[refs[ref]]
            try:
                result = ray.get(ref)
            except RayError as exc:
                result = {"error": first_line(exc)}
            attempts = ray.get(store.status.remote())[1].get(task.key, 1)
            if "error" in result:
                failed += 1
                outcomes[refs[ref]] = TaskOutcome(task=task, spec=task.source, method=task.method, ok=False,
                                                  error=result["error"],
                                                  attempts=attempts)
            else:
                manifest = _write_outputs(task, result)
                outcomes[refs[ref]] = TaskOutcome(task=task, spec=task.source, method=task.method, ok=True, manifest=manifest,
                                                  attempts=attempts, resumed=bool(result["resumed"]))
            bar.update(1)
        running, _ = ray.get(store.status.remote())
        bar.set_postfix(running=len(running), failed=failed, minutes=f"{(time.perf_counter() - t0) / 60:.1f}")
    bar.close()
    return outcomes
