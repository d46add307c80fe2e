"""Fault injection: data generation, training and a benchmark killed (SIGKILL) midway resume with
nothing lost beyond one saving interval, and give what an uninterrupted run gives."""

from __future__ import annotations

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


def _start(code: str, env: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)


def _kill_when(proc: subprocess.Popen, ready, timeout: float = 240.0) -> None:
    t0 = time.time()
    while not ready():
        if proc.poll() is not None:
            raise AssertionError(f"the process ended before the fault: {proc.stderr.read().decode()[-2000:]}")
        if time.time() - t0 > timeout:
            proc.kill()
            raise AssertionError("the process never reached the point of the fault")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


@pytest.fixture()
def env(tmp_path):
    return {**os.environ, "PC_DRAKE_CACHE": str(tmp_path / "cache"), "OMP_NUM_THREADS": "1"}


def test_killed_data_generation_resumes_its_chunks(arm4, env, tmp_path, monkeypatch):
    from pc_drake.data import PairDataConfig, generate_pairs
    from pc_drake.data.pairs import exact_speed_source

    config = PairDataConfig(num_pairs=60_000, seed=11)
    code = ("from pc_drake.scene import Scene; from pc_drake.data import PairDataConfig, generate_pairs; "
            "generate_pairs(Scene.load('arm4_crafted'), PairDataConfig(num_pairs=60000, seed=11), progress=False)")
    proc = _start(code, env)
    pairs_dir = tmp_path / "cache" / "pairs"
    def chunks() -> set[str]:  # whole chunks, not the temporary file of one the kill interrupted (".name...tmp.npz")
        return {p.name for p in pairs_dir.glob("*.partial/*.npz") if not p.name.startswith(".")}

    _kill_when(proc, lambda: len(chunks()) >= 2)
    saved = chunks()
    monkeypatch.setenv("PC_DRAKE_CACHE", env["PC_DRAKE_CACHE"])
    exact = exact_speed_source(arm4)
    counts = {"resumed": 0, "fresh": 0}

    def counting(label):
        def source(q):
            assert len(q) <= 20_000  # speeds are queried chunk by chunk
            counts[label] += len(q)
            return exact(q)
        return source

    resumed = generate_pairs(arm4, config, speed_source=counting("resumed"), progress=False)
    monkeypatch.setenv("PC_DRAKE_CACHE", str(tmp_path / "fresh"))
    fresh = generate_pairs(arm4, config, speed_source=counting("fresh"), progress=False)
    np.testing.assert_array_equal(resumed.xs, fresh.xs)  # the same data as an uninterrupted run
    np.testing.assert_array_equal(resumed.speed_s, fresh.speed_s)
    np.testing.assert_array_equal(resumed.speed_g, fresh.speed_g)
    # every saved chunk was reused: a chunk of uniform samples or of speeds saves its 20,000 speed queries;
    # the band walk's chunk saves its walk's, none where the walk took no step (which chunks the kill left
    # depends on timing)
    whole = [name for name in saved if not name.startswith("walk_")]
    assert counts["resumed"] <= counts["fresh"] - 20_000 * len(whole)
    assert counts["resumed"] < counts["fresh"]
    assert not list(pairs_dir.glob("*.partial"))  # the finished cache replaces the chunks


def test_killed_training_resumes_from_its_last_checkpoint(env, tmp_path):
    run_dir, out = tmp_path / "run", tmp_path / "pc.pt"
    args = ["pc-drake", "train", "arm4_crafted", "--method", "ntfields", "--steps", "4000", "--pairs", "3000",
            "--run-dir", str(run_dir), "--out", str(out), "--threads", "1", "--set", "checkpoint_minutes=0.002",
            "--set", "model.width=32", "--set", "eval_pairs=5"]
    code = f"import sys; from pc_drake.cli import main; sys.argv = {args!r}; main()"
    proc = _start(code, env)
    ckpt = run_dir / "checkpoint.pt"

    def has_progress():
        try:
            return ckpt.is_file() and torch.load(ckpt, weights_only=True)["step"] >= 30
        except Exception:  # noqa: BLE001 - the file is being replaced this instant
            return False

    _kill_when(proc, has_progress)
    step = torch.load(ckpt, weights_only=True)["step"]  # whole: the kill never leaves half a checkpoint
    assert 30 <= step < 4000 and not out.exists()
    from pc_drake.scene import Scene
    from pc_drake.training import Trainer, train_config_for

    arm4 = Scene.load("arm4_crafted")
    config = train_config_for(arm4, "ntfields", {"steps": 4000, "threads": 1, "model": {"width": 32},
                                                 "data": {"num_pairs": 3000}, "checkpoint_minutes": 0.002})
    os.environ["PC_DRAKE_CACHE"] = env["PC_DRAKE_CACHE"]
    try:
        trainer = Trainer(arm4, config, run_dir, progress=False)
        assert trainer.load_checkpoint() and trainer.step == step
    finally:
        del os.environ["PC_DRAKE_CACHE"]


def test_killed_benchmark_keeps_its_saved_records(env, tmp_path):
    from pc_drake.benchmark import run_benchmark
    from pc_drake.benchmark.harness import SAVE_EVERY

    run_dir = tmp_path / "bench"
    code = ("from pc_drake.benchmark import run_benchmark; "
            f"run_benchmark('arm4_crafted', ['pc_noadapt'], pairs=60, seed=4, run_dir={str(run_dir)!r}, progress=False)")
    proc = _start(code, env)
    record = run_dir / "pc_noadapt.json"

    def saved():
        try:
            import json

            return len(json.loads(record.read_text())["records"]) >= SAVE_EVERY
        except Exception:  # noqa: BLE001 - not written yet
            return False

    _kill_when(proc, saved)
    import json

    kept = json.loads(record.read_text())["records"]  # whole: never half a record file
    assert SAVE_EVERY <= len(kept) < 60
    resumed = run_benchmark("arm4_crafted", ["pc_noadapt"], pairs=60, seed=4, run_dir=run_dir, progress=False)
    records = resumed["methods"]["pc_noadapt"]["records"]
    assert len(records) == 60 and records[: len(kept)] == kept  # the saved records were kept, not re-planned


def test_two_processes_writing_the_same_cache_both_finish(arm4, env, tmp_path, monkeypatch):
    """The pair cache (and everything written through pc_drake.files) uses a unique temporary name:
    two generations of the same data at once both finish, and the cache is whole."""
    from pc_drake.data import PairDataConfig, generate_pairs

    code = ("from pc_drake.scene import Scene; from pc_drake.data import PairDataConfig, generate_pairs; "
            "generate_pairs(Scene.load('arm4_crafted'), PairDataConfig(num_pairs=20000, seed=21), progress=False)")
    procs = [_start(code, env) for _ in range(2)]
    for proc in procs:
        assert proc.wait(timeout=300) == 0, proc.stderr.read().decode()[-2000:]
    monkeypatch.setenv("PC_DRAKE_CACHE", env["PC_DRAKE_CACHE"])
    data = generate_pairs(arm4, PairDataConfig(num_pairs=20000, seed=21), progress=False,
                          speed_source=lambda q: pytest.fail("the cache was not whole"))
    assert len(data) == 20000
    assert [p.name for p in (tmp_path / "cache" / "pairs").iterdir() if p.name.startswith(".")] == []
