"""Timing ratios of hypoidlib against the plain-SciPy reference, in one process.

    python benchmarks/run.py            # all benchmarks (about a minute)

Every hypoidlib figure is after compilation (numba caches to disk; the first run of a new
install compiles for ~30 s).  Reported: best of several repeats.
"""
from __future__ import annotations

import time

import numpy as np

import hypoidlib as hl
import scipy_reference as ref


def best(fn, repeat=5):
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def one_period_with_monodromy():
    m = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])
    s0 = [1.1, 0.0]
    hl.flow(m, 1.0, s0, variational=True)
    ours = best(lambda: [hl.flow(m, 1.0, s0, variational=True) for _ in range(100)]) / 100
    theirs = best(lambda: ref.flow(m, 1.0, s0, variational=True), repeat=3)
    return ours, theirs


def seed_sweep():
    """221 frequencies 0.3–2.5, up then down, 200 periods each (seed example)."""
    m = hl.presets.seed_hypoid().model()
    grid = np.linspace(0.3, 2.5, 221)
    hl.sweep(m, grid[:3], "both", periods=20, record=5)
    ours = best(lambda: hl.sweep(m, grid, "both", periods=200, record=20), repeat=3)
    # SciPy: 4 frequencies × 200 periods, scaled to 2 × 221 frequencies
    sub = grid[::55][:4]

    def scipy_sub():
        s = np.array([1 + m.load, 0.0])
        for w in sub:
            s = ref.flow(m, w, s, periods=200, rtol=1e-10, atol=1e-12)
    t = best(scipy_sub, repeat=1)
    return ours, t * (2 * 221) / len(sub)


def seed_branch():
    """Period-1 branch of Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1]), Ω 0.3–2.5,
    with stability and special points."""
    m = hl.Model(zeta=0.05, load=0.1, stiffness=[0.3], te=[0.1])
    hl.frequency_response(m, omega=(0.3, 2.5))
    ours = best(lambda: hl.frequency_response(m, omega=(0.3, 2.5)), repeat=5)
    t0 = time.perf_counter()
    pts = ref.frequency_response(m, omega=(0.3, 2.5))
    theirs = time.perf_counter() - t0
    return ours, theirs, len(pts)


def main():
    rows = []
    a, b = one_period_with_monodromy()
    rows.append(("one period + monodromy (Ω = 1, impacting)", a, b))
    a, b = seed_sweep()
    rows.append(("seed sweep 221 Ω × 200 periods, up + down", a, b))
    a, b, n = seed_branch()
    rows.append((f"branch Ω 0.3–2.5 (SciPy: {n} points)", a, b))
    print(f"{'benchmark':<46}{'hypoidlib':>12}{'SciPy':>12}{'ratio':>9}")
    for name, ours, theirs in rows:
        print(f"{name:<46}{ours*1e3:>10.2f}ms{theirs*1e3:>10.0f}ms{theirs/ours:>8.0f}x")


if __name__ == "__main__":
    main()
