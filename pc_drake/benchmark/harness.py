"""The benchmark harness: every method on the same pairs, judged by the same exact check.

``run_benchmark(scene, methods, pairs=..., seed=...)`` plans each pair with each method, then
verifies every returned path with the scene's exact Drake path check at ``path_resolution``
(and that it starts at the query's start and ends at its goal); a success is a path the method
claimed and the check passed (``scored``: a path the method gave up on counts as a failure, free
or not). Per method: SR, CSR (challenging = the straight segment collides), path
length (mean over its successes; against the straight line; against the best path any method
found on the same pair) and planning time per query (median, mean, p95).

Long runs resume: each method's records are saved to ``run_dir/<method>.json`` every few
pairs, and a later call (even with other methods) continues and merges what is there. A run
folder belongs to one pair set (scene, seed, number of pairs, time limit): the pairs drawn for
``n`` are not a prefix of those drawn for another ``n``.

Two ways to keep slow methods affordable without breaking the same-pairs rule:
``first=K`` plans only the first K pairs of the set (RRT*, which always spends its whole limit,
on 20 of 100 pairs), and ``reuse=TABLE.json`` carries the other methods' records over from an
earlier table of the same pair set, so one method can be added or rerun alone (the carried
methods' timings come from that earlier run, and the table says so).
"""

from __future__ import annotations

import gc
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_drake.benchmark.methods import METHODS, MethodUnavailable, make_method, model_of, neural_model_sha256
from pc_drake.benchmark.summary import summarize_method
from pc_drake.errors import ConfigurationError, PcDrakeError
from pc_drake.files import read_cache, read_json_object, write_json_atomic
from pc_drake.planning import make_test_pairs
from pc_drake.provenance import git_commit, machine_info
from pc_drake.scene import Scene
from pc_drake.scene.cells import load_tasks


__all__ = ["run_benchmark", "SCHEMA", "LocalPlanners", "plan_record", "verify", "scored", "summarize_table",
           "rescore_table"]

SCHEMA = "pc_drake.bench/1"
SAVE_EVERY = 10


@dataclass
class _Pairs:
    q_start: np.ndarray
    q_goal: np.ndarray
    challenging: np.ndarray


def _pairs(scene: Scene, n: int, seed: int) -> _Pairs:
    p = make_test_pairs(scene, n, seed=seed)
    return _Pairs(p.q_start, p.q_goal, p.challenging)


def verify(scene: Scene, path, q_start, q_goal) -> tuple[bool, str]:
    """The harness's verdict on one path: joins start to goal and passes the exact check."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or len(path) < 2 or path.shape[1] != scene.dof:
        return False, "no path"
    if not np.all(np.isfinite(path)):
        return False, "path has NaN"
    if np.abs(path[0] - q_start).max() > 1e-6 or np.abs(path[-1] - q_goal).max() > 1e-6:
        return False, "path does not join the query's start and goal"
    check = scene.check_path(path, exact=True)  # Drake on every sample, whatever the planner used
    if not check.free:
        return False, f"exact check: collision on segment {check.segment}"
    return True, ""


def scored(record: dict) -> bool:
    """A record's success: the method claimed its path and the exact check passed it. A path the method
    gave up on (a stalled descent's joined branches, say) counts as a failure even when it happens to
    be free: the caller was told there is none. Records written before the rule (``success`` was the
    check's verdict alone) are scored the same way."""
    return bool(record["success"] and record.get("claimed", True))


def plan_record(scene: Scene, method, i: int, q_start, q_goal, *, keep_paths: bool = False) -> dict:
    """Plan pair ``i`` with ``method`` and judge the path by the exact check: one benchmark record
    (``success``: claimed and exact-checked, ``scored``; ``valid_path``: the check's verdict alone)."""
    out = method.plan(q_start, q_goal)
    ok, why = verify(scene, out.path, q_start, q_goal)
    claimed = bool(out.claimed)
    record = {"pair": int(i), "success": ok and claimed, "valid_path": ok, "claimed": claimed, "time_s": out.time_s,
              "length": scene.path_length(out.path) if ok and claimed else None,
              "reason": why if out.claimed else (why or "method found no path"),
              "info": {k: v for k, v in out.info.items() if isinstance(v, (int, float, str, bool))}}
    if keep_paths:
        record["path"] = np.asarray(out.path).tolist()
    return record


class LocalPlanners:
    """Plans the benchmark's queries in this process, one method object per name (built on first
    use). ``pc_drake.cluster.RayPlanners`` has the same interface and shards the queries across
    a Ray cluster's workers."""

    def __init__(self, scene: Scene, *, time_limit: float, seed: int, fmm_cells: int, keep_paths: bool = False):
        self.scene, self.time_limit, self.seed, self.fmm_cells = scene, time_limit, seed, fmm_cells
        self.keep_paths = keep_paths
        self._methods: dict = {}

    def open(self, name: str) -> dict:
        """Build method ``name`` (``MethodUnavailable`` when it cannot run); returns its info."""
        method = make_method(self.scene, name, time_limit=self.time_limit, seed=self.seed, fmm_cells=self.fmm_cells)
        self._methods[name] = method
        return dict(getattr(method, "info", {}))

    def plan(self, name: str, indices, q_start: np.ndarray, q_goal: np.ndarray):
        """Records of the pairs numbered ``indices`` (whose starts and goals are the rows of
        ``q_start`` and ``q_goal``), in order; builds the method first if ``open`` did not."""
        if name not in self._methods:
            self.open(name)
        for i, qs, qg in zip(indices, q_start, q_goal):
            yield plan_record(self.scene, self._methods[name], i, qs, qg, keep_paths=self.keep_paths)

    def close(self, name: str) -> None:
        self._methods.pop(name, None)
        gc.collect()  # OMPL's objects go before the interpreter shuts down


def _run_method(scene: Scene, name, pairs: _Pairs, *, planners, run_file: Path | None, progress: bool) -> dict:
    from tqdm import tqdm

    done = (_read_run_record(run_file) if run_file is not None else None) or {"method": name, "records": [], "info": {}}
    n = len(pairs.q_start)
    stored_model = (done.get("info") or {}).get("model_sha256")
    if len(done["records"]) >= n and done.get("unavailable") is None and (
            stored_model is None or stored_model == _model_sha256(scene, name)):
        done["records"] = done["records"][:n]
        return done
    try:
        info = planners.open(name)
    except MethodUnavailable as exc:
        out = {"method": name, "unavailable": str(exc), "records": [], "info": {}}
        if run_file is not None:
            write_json_atomic(run_file, out)
        return out
    if stored_model is not None and stored_model != info.get("model_sha256"):
        done["records"] = []  # the model was retrained since: its old records say nothing about it
    done["info"] = info
    done.pop("unavailable", None)
    start = len(done["records"])
    bar = tqdm(total=n, initial=start, desc=f"{name} {scene.name}", unit="pair", disable=not progress)
    for record in planners.plan(name, range(start, n), pairs.q_start[start:], pairs.q_goal[start:]):
        done["records"].append(record)
        if run_file is not None and (len(done["records"]) % SAVE_EVERY == 0 or len(done["records"]) == n):
            write_json_atomic(run_file, done)
        bar.update(1)
        bar.set_postfix(sr=f"{np.mean([r['success'] for r in done['records']]):.0%}")
    bar.close()
    if run_file is not None:
        write_json_atomic(run_file, done)
    planners.close(name)
    return done


def _read_run_record(path: Path) -> dict | None:
    """A method's stored records (``run_dir/<method>.json``), or None: absent, or damaged (a
    warning; the method is planned again)."""

    def reader(p: Path) -> dict:
        data = json.loads(p.read_text())
        if not (isinstance(data, dict) and isinstance(data.get("records"), list)
                and all(isinstance(r, dict) and "success" in r for r in data["records"])):
            raise ValueError("not a benchmark run record")
        data.setdefault("info", {})
        return data

    return read_cache(path, reader, "benchmark run record")


def same_model(a: str, b: str) -> bool:
    """Whether two benchmark methods plan with the same trained model (pc, pc_paper, pc_noadapt)."""

    return model_of(a) is not None and model_of(a) == model_of(b)


def _model_sha256(scene: Scene, name: str) -> str | None:
    """The model file (and roadmap) behind a neural method, hashed; None for the other methods."""

    return neural_model_sha256(scene, name)


def run_benchmark(scene: Scene, methods: list[str], *, pairs: int = 100, seed: int = 12345, time_limit: float = 5.0,
                  run_dir: str | Path | None = None, progress: bool = True, keep_paths: bool = False,
                  fmm_cells: int | None = None, first: int | None = None,
                  reuse: str | Path | dict | None = None, planners=None, tasks: str | Path | None = None) -> dict:
    """Run ``methods`` on ``pairs`` random free pairs of ``scene`` (see module docs).

    Args:
        time_limit: seconds per query for the sampling planners.
        run_dir: per-method records are saved (and resumed / merged) here.
        first: plan only the first ``first`` pairs of the set (the table covers those).
        reuse: an earlier result (file or dict) of the same scene, seed, pair set and time
            limit; its methods that are not in ``methods`` (nor in ``run_dir``) are carried over.
        keep_paths: also store every returned path in the records (large).
        fmm_cells: grid cells per joint of ``fmm`` (default: ``default_fmm_cells(dof)``, a grid of
            about 1.7 M cells: 36 per joint for 4 joints, 119 for 3).
        planners: what plans the queries, built as ``planners(scene, time_limit=, seed=, fmm_cells=,
            keep_paths=)``: ``LocalPlanners`` (this process) by default, or a
            ``pc_drake.cluster.ray_planners(...)`` (the same records, planned across a Ray cluster).
        tasks: a task-queries file (``pc-drake cell``'s ``cell_<seed>_tasks.json``) planned instead
            of random pairs; ``pairs`` and ``seed`` are then unused, and the table is keyed by the file.
    """

    if not hasattr(scene, "plant"):
        scene = Scene.load(scene)
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ConfigurationError(f"unknown method(s) {', '.join(bad)}; choose from {', '.join(METHODS)}")
    if pairs < 1:
        raise ConfigurationError("--pairs must be at least 1")
    if time_limit <= 0:
        raise ConfigurationError("--time-limit must be positive")
    if first is not None and not 1 <= first <= pairs:
        raise ConfigurationError(f"--first must be between 1 and --pairs ({pairs}), got {first}")
    from pc_drake.benchmark.fmm import MAX_DOF as FMM_MAX_DOF
    from pc_drake.benchmark.fmm import default_fmm_cells

    if fmm_cells is None:
        fmm_cells = default_fmm_cells(scene.dof)
    task_names, task_key = None, None
    if tasks is not None:

        if reuse is not None:
            raise ConfigurationError("--reuse goes with random pairs, not with --tasks")
        task_names, t_start, t_goal = load_tasks(tasks, scene)
        if not task_names:
            raise PcDrakeError(f"{tasks}: no task queries")
        pairs = len(task_names)
        task_key = hashlib.sha256(json.dumps([t_start.tolist(), t_goal.tolist()]).encode()).hexdigest()[:16]
        if first is not None and first > pairs:
            raise ConfigurationError(f"--first must be between 1 and the {pairs} task queries, got {first}")
    previous = _load_reuse(reuse, scene, pairs=pairs, seed=seed, time_limit=time_limit, fmm_cells=fmm_cells,
                           check_grid=scene.dof <= FMM_MAX_DOF) if reuse is not None else None
    p = (_Pairs(t_start, t_goal, scene.segment_collides(t_start, t_goal)) if task_names is not None
         else _pairs(scene, pairs, seed))
    n_eval = pairs if first is None else int(first)
    p = _Pairs(p.q_start[:n_eval], p.q_goal[:n_eval], p.challenging[:n_eval])
    run_path = None
    if run_dir is not None:
        run_path = Path(run_dir)
        run_path.mkdir(parents=True, exist_ok=True)
        meta = run_path / "meta.json"
        key = {"scene": scene.name, "scene_hash": scene.hash, "seed": seed, "pairs": pairs, "time_limit": time_limit,
               "fmm_cells": fmm_cells, **({"tasks": task_key} if task_key else {})}
        old = read_json_object(meta, PcDrakeError, "benchmark run settings") if meta.is_file() else key
        if scene.dof > FMM_MAX_DOF:  # no FMM grid on this scene: its size cannot change a result
            old = {**old, "fmm_cells": fmm_cells}
        if old != key:
            raise PcDrakeError(f"{run_path} holds a run with other settings ({json.dumps(old)}); "
                               "use another --run-dir")
        write_json_atomic(meta, key)
    # What the other methods contribute, gathered (and checked) before any planning: what earlier
    # calls stored in the run folder for the same pairs, then the reused table's records.
    stored = _stored_runs(run_path, n_eval, exclude=methods) if run_path is not None else {}
    carried = (_carried_runs(previous, n_eval, exclude=methods,
                             complete={m for m, d in stored.items() if not d.get("unavailable")}, scene=scene)
               if previous is not None else {})
    pool = (planners or LocalPlanners)(scene, time_limit=time_limit, seed=seed, fmm_cells=fmm_cells,
                                       keep_paths=keep_paths)
    raw = {}
    for name in methods:
        raw[name] = _run_method(scene, name, p, planners=pool,
                                run_file=run_path / f"{name}.json" if run_path else None, progress=progress)
    for source in (stored, carried):  # real records first, then "unavailable" notes
        raw.update({m: d for m, d in source.items() if m not in raw and not d.get("unavailable")})
    for source in (stored, carried):
        raw.update({m: d for m, d in source.items() if m not in raw})
    out = {"schema": SCHEMA, "scene": scene.name, "scene_hash": scene.hash, "dof": scene.dof, "pairs": n_eval,
           "pair_set": pairs, "seed": seed, "time_limit_s": time_limit, "fmm_cells": fmm_cells,
           "challenging": int(p.challenging.sum()), "units": scene.joint_units,
           "path_resolution": scene.path_resolution, "date": time.strftime("%Y-%m-%d %H:%M"),
           "git_commit": git_commit(), "machine": machine_info(), "methods": {}}
    if task_names is not None:
        out["tasks"] = {"file": str(tasks), "key": task_key, "names": task_names[:n_eval]}
    for name in [m for m in METHODS if m in raw]:
        data = raw[name]
        entry = {"info": data.get("info", {})}
        if data.get("reused_from"):
            entry["reused_from"] = data["reused_from"]
        if data.get("unavailable"):
            entry["unavailable"] = data["unavailable"]
        else:
            entry["records"] = data["records"][:n_eval]
        out["methods"][name] = entry
    summarize_table(out, p)
    return out


def summarize_table(result: dict, pairs: _Pairs) -> dict:
    """(Re)write every method's ``summary`` of a table from its records, in place: successes scored
    by ``scored`` (a record of the old rule is rescored, its ``success`` and ``length`` with it), the
    best length per pair over all methods, and each method's solvable pairs (those another method
    solved: never the method itself, nor other planners of its own model). Returns ``result``."""
    n = result["pairs"]
    for entry in result["methods"].values():
        for r in entry.get("records", []):
            if r["success"] and not scored(r):  # an old record: a free path the method did not claim
                r["valid_path"], r["success"], r["length"] = True, False, None
    best = np.full(n, np.inf)
    solved: dict[str, np.ndarray] = {}
    for name, entry in result["methods"].items():
        if "records" not in entry:
            continue
        solved[name] = np.zeros(n, dtype=bool)
        for r in entry["records"][:n]:
            if r["success"]:
                best[r["pair"]] = min(best[r["pair"]], r["length"])
                solved[name][r["pair"]] = True
    for name, entry in result["methods"].items():
        if "records" not in entry:
            continue
        others = [v for m, v in solved.items() if m != name and not same_model(m, name)]
        by_others = np.any(others, axis=0) if others else np.zeros(n, dtype=bool)
        entry["summary"] = summarize_method(entry["records"][:n], pairs, best, solvable=by_others)
    return result


def rescore_table(result: dict, scene: Scene) -> dict:
    """A written table's summaries recomputed from its records (``summarize_table``) over the pairs it
    was run on: the random pair set of its seed, or its task queries. In place; returns ``result``."""
    n = result["pairs"]
    if result.get("scene_hash") not in (None, scene.hash):
        raise PcDrakeError(f"{scene.name}: the table was run on another version of the scene "
                           f"(hash {result['scene_hash']}, now {scene.hash})")
    if "tasks" in result:
        _, t_start, t_goal = load_tasks(result["tasks"]["file"], scene)
        p = _Pairs(t_start[:n], t_goal[:n], scene.segment_collides(t_start[:n], t_goal[:n]))
    else:
        full = _pairs(scene, result.get("pair_set", n), result["seed"])  # older tables: the set was the table
        p = _Pairs(full.q_start[:n], full.q_goal[:n], full.challenging[:n])
    if int(p.challenging.sum()) != result["challenging"]:
        raise PcDrakeError(f"{scene.name}: the table's pairs are not this pair set's ({result['challenging']} "
                           f"challenging, {int(p.challenging.sum())} now)")
    return summarize_table(result, p)


def _stored_runs(run_path: Path, n_eval: int, exclude: list[str]) -> dict:
    """The run folder's other methods that cover the first ``n_eval`` pairs (or are unavailable)."""
    out = {}
    for f in sorted(run_path.glob("*.json")):
        if f.stem in METHODS and f.stem not in exclude:
            data = _read_run_record(f)
            if data is not None and (data.get("unavailable") or len(data["records"]) >= n_eval):
                data["records"] = data["records"][:n_eval]
                out[f.stem] = data
    return out


def _carried_runs(previous: dict, n_eval: int, exclude: list[str], complete: set[str], scene=None) -> dict:
    """The reused table's other methods; each must cover the first ``n_eval`` pairs unless the
    run folder already does (``complete``), and a neural method's records must be of the model
    (and planner settings, and roadmap) it would plan with now. Provenance is kept through
    repeated reuse."""
    source = {"date": previous.get("date"), "git_commit": previous.get("git_commit"),
              "machine": previous.get("machine")}
    out = {}
    for name, entry in previous["methods"].items():
        if name in exclude or name not in METHODS:
            continue
        origin = entry.get("reused_from") or source
        if "unavailable" in entry:
            out[name] = {"method": name, "unavailable": entry["unavailable"], "records": [],
                         "info": entry.get("info", {}), "reused_from": origin}
            continue
        stored_model = (entry.get("info") or {}).get("model_sha256")
        if scene is not None and stored_model is not None and stored_model != _model_sha256(scene, name):
            if name in complete:
                continue
            raise ConfigurationError(f"the reused table's {name} records are of another model, planner setting or "
                                     f"roadmap than the current one; name {name} in --methods to rerun it")
        records = [r for r in entry.get("records", []) if r["pair"] < n_eval]
        if [r["pair"] for r in records] != list(range(n_eval)):
            if name in complete:
                continue
            raise ConfigurationError(f"the reused table holds {len(records)} of the first {n_eval} pairs for "
                                     f"{name}; name {name} in --methods to rerun it instead of reusing it")
        out[name] = {"method": name, "records": records, "info": entry.get("info", {}), "reused_from": origin}
    return out


def _load_reuse(reuse, scene, *, pairs: int, seed: int, time_limit: float, fmm_cells: int, check_grid: bool) -> dict:
    """An earlier result to carry methods over from, checked to hold the same pair set."""
    if isinstance(reuse, dict):
        previous = reuse
    else:
        path = Path(reuse)
        if not path.is_file():
            raise ConfigurationError(f"--reuse: no such result file {path}")
        try:
            previous = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ConfigurationError(f"--reuse: {path} is not a benchmark result ({exc})") from None
    if not isinstance(previous, dict) or previous.get("schema") != SCHEMA or "methods" not in previous:
        raise ConfigurationError(f"--reuse: not a {SCHEMA} result")
    want = {"scene_hash": scene.hash, "seed": seed, "pair set": pairs, "time limit": time_limit}
    have = {"scene_hash": previous.get("scene_hash"), "seed": previous.get("seed"),
            "pair set": previous.get("pair_set", previous.get("pairs")), "time limit": previous.get("time_limit_s")}
    fmm = previous["methods"].get("fmm", {})
    grid = previous.get("fmm_cells", fmm.get("info", {}).get("cells_per_joint"))
    if check_grid and "summary" in fmm and grid is not None:  # FMM's records depend on its grid
        want["FMM grid"], have["FMM grid"] = fmm_cells, grid
    bad = [f"{k} {have[k]} (here {v})" for k, v in want.items() if have[k] != v]
    if bad:
        raise ConfigurationError(f"--reuse: the table was measured on another pair set: {', '.join(bad)}")
    return previous
