"""Two kinds of work on a few threads: chunks, each of which yields jobs, and the jobs.

``plan_many``'s chunks (straight segments, one batched descent, the path checks) run mostly in
compiled kernels that release the GIL (the fast fail's early verdicts of a chunk's longest descents
are Python too); its jobs (the replanning of a few failed queries, ``lockstep``) are many small calls
driven from Python, which two threads cannot run side by side. So while chunks are left, at most
``lane`` threads run jobs and the others run chunks: the Python of one query's replanning overlaps the
compiled descents of the next chunk instead of the Python of another replanning. Once every chunk has
started, every thread takes jobs. What each chunk and each job computes does not depend on the order.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Callable, Sequence, TypeVar

__all__ = ["run_pipeline"]

C = TypeVar("C")
J = TypeVar("J")
R = TypeVar("R")


def run_pipeline(chunks: Sequence[Callable[[], C]], jobs_of: Callable[[C], list[J]], run_job: Callable[[J], R],
                 workers: int, lane: int = 1) -> tuple[list[C], list[tuple[J, R]]]:
    """Run ``chunks`` (functions of no argument) and the jobs each result yields (``jobs_of``) with
    ``run_job`` on ``workers`` threads; at most ``lane`` threads run jobs while chunks are still waiting.

    Returns the chunks' results in the chunks' order and ``(job, result)`` pairs in the order the jobs
    finished. The first exception of any chunk or job is raised once the threads have stopped.
    """
    if workers < 1 or lane < 1:
        raise ValueError(f"workers and lane must be at least 1, got {workers} and {lane}")
    cond = threading.Condition()
    waiting_chunks = deque(enumerate(chunks))
    waiting_jobs: deque = deque()
    chunk_out: list = [None] * len(waiting_chunks)
    job_out: list = []
    state = {"chunks_running": 0, "jobs_running": 0}
    errors: list[BaseException] = []

    def take():
        """The next piece of work under the lock: ('chunk', (i, fn)), ('job', job) or None (all done)."""
        while True:
            if errors:
                return None
            if waiting_jobs and (state["jobs_running"] < lane or not waiting_chunks):
                state["jobs_running"] += 1
                return "job", waiting_jobs.popleft()
            if waiting_chunks:
                state["chunks_running"] += 1
                return "chunk", waiting_chunks.popleft()
            if not waiting_jobs and state["chunks_running"] == 0:
                return None  # no chunk left to yield jobs, none waiting
            cond.wait()

    def worker() -> None:
        while True:
            with cond:
                work = take()
            if work is None:
                return
            kind, item = work
            try:
                if kind == "chunk":
                    i, fn = item
                    out = fn()
                    new = list(jobs_of(out))
                    with cond:
                        chunk_out[i] = out
                        waiting_jobs.extend(new)
                        state["chunks_running"] -= 1
                        cond.notify_all()
                else:
                    result = run_job(item)
                    with cond:
                        job_out.append((item, result))
                        state["jobs_running"] -= 1
                        cond.notify_all()
            except BaseException as exc:  # noqa: BLE001 - raised on the calling thread below
                with cond:
                    errors.append(exc)
                    cond.notify_all()
                return

    threads = [threading.Thread(target=worker, name=f"pc_drake-{k}", daemon=True) for k in range(workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return chunk_out, job_out
