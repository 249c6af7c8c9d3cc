"""Scale-out on a Dask cluster (notebook 10): the chunks of a computation — loads of a
regime map, blocks of a basin grid, frequencies of a Lyapunov spectrum, samples of a
tolerance study — run as tasks on the workers of a ``dask.distributed.Client``, in local
worker processes (``workers=``: the cores of this machine, no cluster needed), or without
either in this process (numba threads inside each chunk).  Every item is computed by the
same compiled code each way, so the results are identical.

Dask, not this module, makes the scale-out robust: the tasks of a worker that dies are
rescheduled on the others (``distributed.scheduler.allowed-failures``, default 3, after
which ``KilledWorker`` is raised); an exception inside a task is raised here unchanged.

    from dask.distributed import Client, LocalCluster
    client = Client(LocalCluster(n_workers=2, threads_per_worker=1))   # or
    client = Client("tcp://scheduler:8786")                            # a real cluster
    rm = hl.regime_map(m, grid, loads, client=client)
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

__all__ = ["check_client", "check_workers", "run_chunks", "iter_chunks", "INSTALL_HINT"]

MAX_WORKERS = 256

INSTALL_HINT = "pip install 'hypoidlib[cluster]' (dask[distributed])"


def check_client(client):
    """``client`` if it is None or a ``dask.distributed.Client``; else ValueError."""
    if client is None:
        return None
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - the test extra installs it
        raise ValueError(f"client= needs dask.distributed: {INSTALL_HINT}") from None
    if not isinstance(client, Client):
        raise ValueError("client must be a dask.distributed.Client (or None: run in this "
                         f"process), got {type(client).__name__}")
    if getattr(client, "status", "running") in ("closing", "closed"):
        raise ValueError("client is closed: connect a new dask.distributed.Client")
    return client


def check_workers(workers, client=None):
    """``workers`` None (this process) or a count of local worker processes (≥ 1); a
    ValueError otherwise, or with a client as well (one scale-out at a time)."""
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or not \
            1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers must be None (this process) or a number of local "
                         f"processes from 1 to {MAX_WORKERS} (e.g. os.cpu_count() = "
                         f"{os.cpu_count()}), got {workers!r}")
    if client is not None:
        raise ValueError("give workers= (local processes) or client= (a Dask cluster), "
                         "not both")
    return workers


_TASK = {}


def _start_worker(fn, args):
    """A local worker process: the task's function and shared arguments, sent once; one
    numba thread per process (the processes are the parallelism)."""
    import numba
    numba.set_num_threads(1)
    _TASK["fn"], _TASK["args"] = fn, args


def _run_task(chunk):
    return _TASK["fn"](chunk, *_TASK["args"])


def _local_pool(fn, chunks, args, workers):
    """``fn(chunk, *args)`` of each chunk in ``workers`` spawned processes, yielded in the
    chunks' order, at most 2 × workers chunks in flight (so results stream)."""
    ctx = multiprocessing.get_context("spawn")  # safe under threads (Jupyter, numba)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                               initializer=_start_worker, initargs=(fn, args))
    try:
        pending, k = [], 0
        while k < len(chunks) or pending:
            while k < len(chunks) and len(pending) < 2 * workers:
                pending.append(pool.submit(_run_task, chunks[k]))
                k += 1
            yield pending.pop(0).result()
    finally:  # also when the caller stops early: nothing left running
        pool.shutdown(wait=True, cancel_futures=True)


def run_chunks(fn, chunks, *args, client=None, progress=False, desc=""):
    """``[fn(chunk, *args) for chunk in chunks]``: in order in this process, or as one
    task per chunk on the client's workers (results gathered in the chunks' order).
    ``fn`` must be a module-level function (the workers import it)."""
    return list(iter_chunks(fn, chunks, *args, client=client, progress=progress, desc=desc))


def iter_chunks(fn, chunks, *args, client=None, progress=False, desc="", workers=None):
    """``fn(chunk, *args)`` of each chunk, yielded in the chunks' order as they are done:
    in this process one after the other, in ``workers`` local processes (spawned; the
    arguments sent once to each), or as tasks on the client's workers (each result
    released on the cluster once yielded, so that the caller can stream the results
    instead of holding them all)."""
    client = check_client(client)
    workers = check_workers(workers, client)
    chunks = list(chunks)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(chunks), desc=desc, leave=False)
    try:
        if client is None:
            results = (fn(c, *args) for c in chunks) if workers is None else \
                _local_pool(fn, chunks, args, workers)
            for result in results:
                if bar is not None:
                    bar.update()
                yield result
            return
        futures = [client.submit(fn, c, *args, pure=False) for c in chunks]
        for k in range(len(futures)):
            result = futures[k].result()
            futures[k] = None  # released: the cluster may forget it
            if bar is not None:
                bar.update()
            yield result
    finally:
        if bar is not None:
            bar.close()
