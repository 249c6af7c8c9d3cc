"""Scale-out on a Dask cluster (notebook 10): the chunks of a computation — loads of a
regime map, blocks of a basin grid, frequencies of a Lyapunov spectrum, samples of a
tolerance study — run as tasks on the workers of a ``dask.distributed.Client``; without
a client they run in this process (numba threads inside each chunk).  Every item is
computed by the same compiled code either way, so the results are identical.

Dask, not this module, makes the scale-out robust: the tasks of a worker that dies are
rescheduled on the others (``distributed.scheduler.allowed-failures``, default 3, after
which ``KilledWorker`` is raised); an exception inside a task is raised here unchanged.

    from dask.distributed import Client, LocalCluster
    client = Client(LocalCluster(n_workers=2, threads_per_worker=1))   # or
    client = Client("tcp://scheduler:8786")                            # a real cluster
    rm = hl.regime_map(m, grid, loads, client=client)
"""
from __future__ import annotations

__all__ = ["check_client", "run_chunks", "iter_chunks", "INSTALL_HINT"]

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


def run_chunks(fn, chunks, *args, client=None, progress=False, desc=""):
    """``[fn(chunk, *args) for chunk in chunks]``: in order in this process, or as one
    task per chunk on the client's workers (results gathered in the chunks' order).
    ``fn`` must be a module-level function (the workers import it)."""
    return list(iter_chunks(fn, chunks, *args, client=client, progress=progress, desc=desc))


def iter_chunks(fn, chunks, *args, client=None, progress=False, desc=""):
    """``fn(chunk, *args)`` of each chunk, yielded in the chunks' order as they are done:
    in this process one after the other, or as tasks on the client's workers (each
    result released on the cluster once yielded, so that the caller can stream the
    results instead of holding them all)."""
    client = check_client(client)
    chunks = list(chunks)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(chunks), desc=desc, leave=False)
    try:
        if client is None:
            for c in chunks:
                yield fn(c, *args)
                if bar is not None:
                    bar.update()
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
