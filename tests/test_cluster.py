"""Ray: ``pc-drake train-many`` and ``pc-drake bench --ray`` on a local cluster of this machine give
what the serial commands give; a killed worker's task resumes; a bad scene fails alone; without
``--ray`` Ray is never imported, and without Ray installed ``--ray`` is a one-line error."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")

REPO = Path(__file__).resolve().parents[1]
TINY = ["--pairs", "2000", "--seed", "3", "--set", "build_roadmap=false", "--set", "eval_pairs=4",
        "--set", "model.width=32", "--set", "batch_size=256", "--set", "constraint_batch=128",
        "--set", "warmup_steps=5", "--set", "block_steps=10"]
TINY_OVERRIDES = {"seed": 3, "data": {"num_pairs": 2000}, "build_roadmap": False, "eval_pairs": 4,
                  "model": {"width": 32}, "batch_size": 256, "constraint_batch": 128, "warmup_steps": 5,
                  "block_steps": 10}

HAVE_RAY = importlib.util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(not HAVE_RAY, reason="the 'ray' extra is not installed (pip install -e \".[ray]\")")


def _python(code: str, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=timeout,
                          env=env or os.environ.copy())


def test_without_ray_the_commands_never_import_it(tmp_path):
    code = ("import sys; from pc_drake.cli import main; "
            f"code = main(['bench', 'arm4_crafted', '--methods', 'pc_noadapt', '--pairs', '2', '--run-dir', {str(tmp_path)!r}]); "
            "assert code == 0, code; assert 'ray' not in sys.modules, 'ray was imported'; print('ok')")
    out = _python(code)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]


@pytest.mark.parametrize("argv", [["bench", "arm4_crafted", "--pairs", "2", "--ray", "local"],
                                  ["train-many", "arm4_crafted", "--steps", "2"]])
def test_ray_missing_is_a_one_line_error_naming_the_extra(argv, tmp_path):
    code = ("import sys; sys.modules['ray'] = None; from pc_drake.cli import main; "
            f"sys.exit(main({argv + ['--run-dir' if argv[0] == 'bench' else '--runs-dir', str(tmp_path)]!r}))")
    out = _python(code)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and '.[ray]' in lines[0], out.stderr[-2000:]


def test_workers_without_ray_is_refused(tmp_path):
    from pc_drake.cli import main

    assert main(["bench", "arm4_crafted", "--pairs", "2", "--workers", "2", "--run-dir", str(tmp_path)]) == 2


@pytest.fixture(scope="module")
def cluster():
    from pc_drake.cluster import connect

    with connect("local", num_cpus=2) as session:
        yield session


def _without_times(summary: dict) -> dict:
    return {k: v for k, v in summary.items()
            if not k.startswith(("time_", "replanned_time", "direct_time", "wall_"))}


@needs_ray
def test_bench_on_ray_gives_the_serial_records_and_table(cluster, arm4, tmp_path):
    from pc_drake.benchmark import run_benchmark
    from pc_drake.cluster.bench import ray_planners

    methods = ["ntfields", "pc_noadapt", "pc_paper"]  # deterministic: the same answer on every run
    serial = run_benchmark(arm4, methods, pairs=14, seed=5, run_dir=tmp_path / "serial", progress=False)
    sharded = run_benchmark(arm4, methods, pairs=14, seed=5, run_dir=tmp_path / "ray", progress=False,
                            planners=ray_planners(cluster, workers=2))
    for name in methods:
        a, b = serial["methods"][name], sharded["methods"][name]
        assert [{k: v for k, v in r.items() if k != "time_s"} for r in a["records"]] == \
               [{k: v for k, v in r.items() if k != "time_s"} for r in b["records"]]
        assert _without_times(a["summary"]) == _without_times(b["summary"])
    # the run folder is the serial one: a serial call resumes it and plans nothing again
    again = run_benchmark(arm4, methods, pairs=14, seed=5, run_dir=tmp_path / "ray", progress=False)
    assert again["methods"]["pc_noadapt"]["records"] == sharded["methods"]["pc_noadapt"]["records"]


@needs_ray
def test_train_many_gives_the_models_of_serial_training(cluster, tmp_path, monkeypatch):
    from pc_drake.cluster.train_many import plan_tasks, train_many
    from pc_drake.pipeline import train
    from pc_drake.scene import Scene

    monkeypatch.setenv("PC_DRAKE_CACHE", str(tmp_path / "cache"))  # the workers were started without it
    scenes = ["arm4_crafted", "se2_line_fixed"]
    options = {"steps": 25, "overrides": TINY_OVERRIDES}
    tasks, failed = plan_tasks(scenes, ["pc"], out_dir=str(tmp_path / "many"), runs_dir=str(tmp_path / "runs"),
                               options=options)
    assert not failed and len(tasks) == 2
    outcomes = train_many(cluster, tasks, threads=1, progress=False)
    assert all(o.ok for o in outcomes), [o.error for o in outcomes]
    for name, outcome in zip(scenes, outcomes):
        path, manifest = train(Scene.load(name), "pc", out=tmp_path / "serial" / name / "pc.pt",
                               run_dir=tmp_path / "serial_runs" / name, progress=False,
                               steps=25, overrides={**TINY_OVERRIDES, "threads": 1})
        ours = torch.load(tmp_path / "many" / name / "pc.pt", weights_only=True)["state_dict"]
        theirs = torch.load(path, weights_only=True)["state_dict"]
        assert ours.keys() == theirs.keys() and all(torch.equal(ours[k], theirs[k]) for k in ours)
        for mode in ("adaptive", "no_adaptive"):
            ours_eval, theirs_eval = outcome.manifest["evaluation"][mode], manifest["evaluation"][mode]
            assert json.dumps(_without_times(ours_eval), sort_keys=True) == json.dumps(_without_times(theirs_eval),
                                                                                          sort_keys=True)
        assert (tmp_path / "runs" / name / "pc" / "checkpoint.pt").is_file()  # the run folder is on the driver
        assert (tmp_path / "many" / name / "pc_loss.png").is_file()
        assert "pc_drake_task_" not in (tmp_path / "many" / name / "pc.json").read_text()


@needs_ray
def test_a_failing_task_fails_alone_with_its_one_line(cluster, tmp_path, monkeypatch):
    from pc_drake.cluster.train_many import plan_tasks, train_many

    monkeypatch.setenv("PC_DRAKE_CACHE", str(tmp_path / "cache"))
    bad_file = tmp_path / "broken.yaml"
    bad_file.write_text("scene: [this is not a scene\n")
    tasks, failed = plan_tasks(["arm4_crafted", str(bad_file)], ["ntfields"], out_dir=str(tmp_path / "m"),
                               runs_dir=str(tmp_path / "r"), options={"steps": 5, "overrides": TINY_OVERRIDES})
    assert len(tasks) == 1 and len(failed) == 1 and "broken.yaml" in failed[0].error
    # a setting that only the worker's training rejects: that task fails, the other finishes
    bad = type(tasks[0])(**{**tasks[0].__dict__, "method": "pc",
                            "options": {"steps": 5, "overrides": {**TINY_OVERRIDES, "lr": -1}}})
    outcomes = train_many(cluster, [bad, tasks[0]], threads=1, progress=False)
    assert not outcomes[0].ok and "\n" not in outcomes[0].error and "lr" in outcomes[0].error
    assert outcomes[0].attempts == 1  # an error of the task itself is not retried
    assert outcomes[1].ok and (tmp_path / "m" / "arm4_crafted" / "ntfields.pt").is_file()


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def _title(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


@needs_ray
def test_a_killed_workers_task_resumes_from_its_checkpoint(tmp_path):
    env = {**os.environ, "PC_DRAKE_CACHE": str(tmp_path / "cache"), "OMP_NUM_THREADS": "1"}
    runs, out = tmp_path / "runs", tmp_path / "models"
    argv = ["train-many", "arm4_crafted", "--methods", "ntfields", "--steps", "900", "--out-dir", str(out),
            "--runs-dir", str(runs), "--set", "checkpoint_minutes=0.002", *TINY]
    code = f"import sys; from pc_drake.cli import main; sys.exit(main({argv!r}))"
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    checkpoint = runs / "arm4_crafted" / "ntfields" / "checkpoint.pt"

    def step() -> int:
        try:
            return int(torch.load(checkpoint, weights_only=True)["step"])
        except Exception:  # noqa: BLE001 - absent, or being replaced this instant
            return -1

    try:
        t0 = time.time()
        while step() < 30:
            assert proc.poll() is None, proc.stderr.read()[-2000:]
            assert time.time() - t0 < 240, "the task never checkpointed"
            time.sleep(0.1)
        workers = [p for p in _descendants(proc.pid) if "ray::_train_task" in _title(p)]
        assert workers, "no Ray worker runs the task"
        killed_at = step()
        for pid in workers:
            os.kill(pid, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, stderr[-2000:]
    assert "resumed, attempt 2" in stdout, stdout
    manifest = json.loads((out / "arm4_crafted" / "ntfields.json").read_text())
    assert manifest["resumed"] and manifest["training"]["steps"] == 900
    assert killed_at >= 30 and np.isfinite(manifest["training"]["final_loss"])


@needs_ray
@pytest.mark.parametrize("address,needle", [("127.0.0.1:1", "cannot reach"), ("nonsense", "HOST:PORT")])
def test_a_bad_cluster_address_is_a_one_line_error_at_once(address, needle, tmp_path, capsys):
    from pc_drake.cli import main

    t0 = time.time()
    assert main(["bench", "arm4_crafted", "--pairs", "2", "--ray", address, "--run-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and time.time() - t0 < 30  # not Ray's minutes of retries
