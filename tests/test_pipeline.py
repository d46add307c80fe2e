"""The chunk-and-job scheduler of ``plan_many`` (``pc_drake.planning.pipeline``) against a plain loop."""

import threading
import time

import pytest

from pc_drake.planning.pipeline import run_pipeline


def _work(n_chunks: int, jobs_per_chunk: int, seconds: float = 0.0):
    """Chunks that yield numbered jobs, a job that squares its number, and a record of what ran at once."""
    lock = threading.Lock()
    seen = {"chunks": 0, "jobs": 0, "max_jobs_while_chunks_wait": 0, "chunks_started": 0}

    def chunk(i):
        def run():
            with lock:
                seen["chunks"] += 1
                seen["chunks_started"] += 1
            time.sleep(seconds)
            with lock:
                seen["chunks"] -= 1
            return [i * 100 + k for k in range(jobs_per_chunk)]
        return run

    def job(x):
        with lock:
            seen["jobs"] += 1
            if seen["chunks_started"] < n_chunks:  # some chunk has not started yet
                seen["max_jobs_while_chunks_wait"] = max(seen["max_jobs_while_chunks_wait"], seen["jobs"])
        time.sleep(seconds / 4)
        with lock:
            seen["jobs"] -= 1
        return x * x

    return [chunk(i) for i in range(n_chunks)], job, seen


@pytest.mark.parametrize("workers", [1, 2, 3, 5])
def test_the_same_results_as_a_loop_and_one_lane_while_chunks_wait(workers):
    chunks, job, seen = _work(7, 3, seconds=0.002)
    out, done = run_pipeline(chunks, lambda c: c, job, workers)
    want = [c() for c in _work(7, 3)[0]]
    assert out == want  # the chunks' results in the chunks' order
    assert sorted(done) == sorted((x, x * x) for c in want for x in c)  # every job once
    assert seen["max_jobs_while_chunks_wait"] <= 1


def test_more_lanes_and_no_jobs_and_no_chunks():
    chunks, job, seen = _work(6, 2, seconds=0.002)
    out, done = run_pipeline(chunks, lambda c: c, job, 4, lane=2)
    assert len(done) == 12 and seen["max_jobs_while_chunks_wait"] <= 2
    assert run_pipeline(_work(3, 0)[0], lambda c: c, job, 2) == ([[], [], []], [])
    assert run_pipeline([], lambda c: c, job, 2) == ([], [])


def test_an_exception_in_a_chunk_or_a_job_reaches_the_caller():
    chunks, job, _ = _work(4, 2)

    def bad_job(x):
        if x == 201:
            raise RuntimeError("job 201")
        return job(x)

    with pytest.raises(RuntimeError, match="job 201"):
        run_pipeline(chunks, lambda c: c, bad_job, 2)

    def bad_chunk():
        raise KeyError("chunk")

    with pytest.raises(KeyError, match="chunk"):
        run_pipeline(chunks[:2] + [bad_chunk], lambda c: c, job, 3)
    with pytest.raises(ValueError, match="at least 1"):
        run_pipeline(chunks, lambda c: c, job, 0)
