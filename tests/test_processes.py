"""Process and thread safety: after a parallel call, a fork-based multiprocessing pool and a
spawn-based one still work; two threads may call the parallel kernels at once."""
import subprocess
import sys
import textwrap
import threading

import numpy as np

import hypoidlib as hl

M = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])

SCRIPT = textwrap.dedent("""
    import multiprocessing as mp
    import numpy as np
    import hypoidlib as hl

    M = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])

    def work(w):
        return hl.flow_many(M, w, np.array([[1.1, 0.0], [0.5, 0.2]]), periods=3).states

    if __name__ == "__main__":
        here = [work(w) for w in (0.9, 1.1)]      # a parallel call first
        for method in ("fork", "spawn"):
            with mp.get_context(method).Pool(2) as pool:
                there = pool.map(work, (0.9, 1.1))
            assert all(np.array_equal(a, b) for a, b in zip(here, there)), method
        import numba
        print("ok", numba.threading_layer())
""")


def test_fork_and_spawn_pools_after_a_parallel_call(tmp_path):
    path = tmp_path / "pools.py"
    path.write_text(SCRIPT)
    r = subprocess.run([sys.executable, str(path)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["ok", "workqueue"]


def test_two_threads_may_call_parallel_kernels_at_once():
    grid = np.linspace(0.5, 1.5, 24)
    want = hl.sweep(M, grid, "both", periods=40, record=5)
    out, errors = {}, []

    def run(k):
        try:
            out[k] = hl.sweep(M, grid, "both", periods=40, record=5)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors and len(out) == 3
    for r in out.values():
        np.testing.assert_array_equal(r.up.u_max, want.up.u_max)
        np.testing.assert_array_equal(r.down.u_max, want.down.u_max)
