"""Scale-out on Dask: with a LocalCluster of two worker processes, regime maps, basins and
Lyapunov spectra equal the in-process results exactly (the same compiled code computes
every item); a client that is not a Client is refused."""
import os
import signal
import threading
import time

import numpy as np
import pytest

import hypoidlib as hl

distributed = pytest.importorskip("distributed")

M = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=40)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_regime_map_on_the_cluster_equals_in_process(client):
    om, loads = np.linspace(0.5, 1.5, 12), np.linspace(0.05, 0.4, 9)
    here = hl.regime_map(M, om, loads, periods=40, record=8, progress=False)
    there = hl.regime_map(M, om, loads, periods=40, record=8, progress=False, client=client)
    for name in ("code", "period", "u_max", "u_min", "load", "omega"):
        assert np.array_equal(getattr(here, name), getattr(there, name)), name
    assert len(set(here.code.ravel())) > 1  # the map is not trivially uniform


def test_basins_on_the_cluster_equal_in_process(client):
    orb = hl.periodic_orbit(M, 0.75)
    kw = dict(n=(12, 10), periods=40, progress=False, chunks=4)
    here = hl.basins_of_attraction(M, 0.75, [orb], **kw)
    there = hl.basins_of_attraction(M, 0.75, [orb], client=client, **kw)
    assert np.array_equal(here.labels, there.labels)


def test_lyapunov_spectrum_on_the_cluster_equals_in_process(client):
    om = np.linspace(0.6, 1.4, 7)
    here = hl.lyapunov_spectrum(M, om, transient=20, periods=40)
    there = hl.lyapunov_spectrum(M, om, transient=20, periods=40, client=client)
    assert np.array_equal(here, there)
    # Liouville (docs/validation.md §6.2): λ1 + λ2 = −2ζ exactly
    assert np.allclose(here.sum(axis=1), -2 * 0.05, atol=1e-9)


def test_operating_map_on_the_cluster_equals_in_process(client):
    seed = hl.presets.seed_model()
    here = hl.operating_map(seed, load=(0.4, 1.5), probes=3)
    there = hl.operating_map(seed, load=(0.4, 1.5), probes=3, client=client)
    assert len(here.curves) == len(there.curves) >= 5
    for a, b in zip(here.curves, there.curves):
        assert (a.kind, a.boundary, a.period) == (b.kind, b.boundary, b.period)
        assert np.array_equal(a.omega, b.omega) and np.array_equal(a.values, b.values)
    assert here.cusps() == there.cusps()


def test_tolerance_study_on_the_cluster_equals_in_process(client):
    gp = hl.presets.seed_hypoid()
    vary = {"te": ("normal", 1.0e-6, 0.15e-6), "torque_pinion": ("uniform", 20.0, 80.0)}
    kw = dict(samples=10, vary=vary, seed=3, progress=False, speeds=50)
    here = hl.tolerance_study(gp, **kw)
    there = hl.tolerance_study(gp, client=client, **kw)
    for name in ("peak_dte_um", "peak_force_n", "jump", "contact_loss", "back_flank"):
        assert np.array_equal(getattr(here, name), getattr(there, name)), name


@pytest.mark.parametrize("bad", ["tcp://scheduler:8786", 3, object()])
def test_a_client_that_is_not_a_client_is_refused(bad):
    with pytest.raises(ValueError, match="client must be a dask.distributed.Client"):
        hl.regime_map(M, [0.5, 1.0], [0.1], periods=10, record=2, client=bad)
    with pytest.raises(ValueError, match="client must be a dask.distributed.Client"):
        hl.lyapunov_spectrum(M, [0.5, 1.0], client=bad)


def _kill_later(pid, delay):
    """(thread, record): the thread kills process ``pid`` after ``delay`` s and records
    when in ``record["at"]``."""
    killed = {}

    def kill():
        time.sleep(delay)
        os.kill(pid, signal.SIGKILL)
        killed["at"] = time.perf_counter()

    t = threading.Thread(target=kill)
    t.start()
    return t, killed


def test_a_worker_lost_mid_run_is_retried_not_dropped():
    # its own cluster: one worker process is killed while the map runs; the nanny restarts
    # it, Dask reschedules its tasks, and the map is still complete and identical
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=50)
    c = distributed.Client(cluster)
    try:
        om, loads = np.linspace(0.5, 1.5, 40), np.linspace(0.05, 0.4, 48)
        kw = dict(periods=150, record=8, progress=False)
        victim = sorted(c.run(os.getpid).values())[0]
        t, killed = _kill_later(victim, 0.4)
        there = hl.regime_map(M, om, loads, client=c, **kw)
        done = time.perf_counter()
        t.join()
        assert killed["at"] < done  # the worker died while the map was running
        here = hl.regime_map(M, om, loads, **kw)
        assert np.array_equal(here.code, there.code) and np.array_equal(here.u_min, there.u_min)
        assert victim not in c.run(os.getpid).values()
    finally:
        c.close()
        cluster.close()


def test_a_streamed_study_survives_a_worker_lost_mid_run(tmp_path):
    # the rows of a tolerance study stream to disk as the chunks come back; a worker killed
    # while it computes one is restarted, the chunk rescheduled, and the file is complete
    # and equal, byte for byte, to the file of the same study run in this process
    gp = hl.presets.seed_hypoid()
    kw = dict(vary={"te": ("normal", 1.0e-6, 0.15e-6),
                    "torque_pinion": ("uniform", 20.0, 80.0)},
              seed=4, progress=False, speeds=40, diagram=False)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=50)
    c = distributed.Client(cluster)
    try:
        hl.tolerance_study(gp, samples=2, client=c, **kw)  # the workers load the kernels
        victim = sorted(c.run(os.getpid).values())[0]
        t, killed = _kill_later(victim, 0.5)
        there = hl.tolerance_study(gp, samples=48, client=c, rows_to=tmp_path / "there.csv",
                                   **kw)
        done = time.perf_counter()
        t.join()
        assert killed["at"] < done  # the worker died while the study was running
        here = hl.tolerance_study(gp, samples=48, rows_to=tmp_path / "here.csv", **kw)
        assert (tmp_path / "there.csv").read_bytes() == (tmp_path / "here.csv").read_bytes()
        assert np.array_equal(here.peak_dte_um, there.peak_dte_um)
        assert victim not in c.run(os.getpid).values()
    finally:
        c.close()
        cluster.close()


def test_a_closed_client_is_refused():
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       dashboard_address=":0", silence_logs=50)
    c = distributed.Client(cluster)
    c.close()
    cluster.close()
    with pytest.raises(ValueError, match="client is closed"):
        hl.regime_map(M, [0.5, 1.0], [0.1], periods=10, record=2, client=c)
