"""A local process pool whose workers die with the process that made it (a sweep, a benchmark).

:func:`guarded_pool` starts ``workers`` processes (forkserver where available, else spawn; not
fork: a forked child of a process whose numba threads already started cannot set its own
kernel threads, and a clean interpreter per worker is what a cluster node has too). Each worker
ignores Ctrl-C (the parent's business: it cancels pending runs and stops the workers), runs
``threads`` kernel threads, and is guarded (:func:`~swarmpc.report.worker_guard.guard_worker`):
however its parent ends, even by SIGKILL, the worker ends too. :func:`stop_pool` stops a pool
that is done or interrupted without leaving a process or a named semaphore behind.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from swarmpc.report.worker_guard import guard_worker, process_token, release_semaphore

__all__ = ["guarded_pool", "stop_pool"]


def _worker_init(threads: int, parent_pid: int, parent_token: str) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    guard_worker(parent_pid, parent_token)  # a killed parent takes its workers with it
    from swarmpc.cost.kernel import set_kernel_threads

    set_kernel_threads(threads)
    # numba made a named semaphore while it started its threads; unlinked now, the
    # resource tracker has nothing to report when this worker is terminated.
    from numba.np.ufunc import parallel

    release_semaphore(getattr(parallel, "_backend_init_process_lock", None))


def guarded_pool(workers: int, threads: int = 1) -> ProcessPoolExecutor:
    """A pool of ``workers`` guarded processes with ``threads`` kernel threads each."""
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    me = os.getpid()
    return ProcessPoolExecutor(
        workers, mp_context=context, initializer=_worker_init,
        initargs=(threads, me, process_token(me)),
    )  # fmt: skip


def stop_pool(pool: ProcessPoolExecutor, finished: bool) -> None:
    """Shut ``pool`` down: ``finished`` (nothing in flight) lets the workers exit cleanly;
    otherwise pending work is cancelled and the workers are terminated and reaped (work in
    flight is abandoned), and the pool's semaphores are unlinked now — the interpreter may end
    by ``os._exit`` after a signal, and the resource tracker would report them leaked."""
    if finished:
        pool.shutdown(wait=True)
        return
    # Taken before shutdown, which forgets them.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    queues = [getattr(pool, name, None) for name in ("_call_queue", "_result_queue")]
    manager: Any = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=10)
    if manager is not None:
        manager.join(timeout=10)  # it ends once it sees the workers gone
    for queue in queues:
        for name in ("_rlock", "_wlock", "_sem"):
            release_semaphore(getattr(queue, name, None))
