"""Swept time integration against continuation and closed forms."""
import numpy as np
import pytest

import hypoidlib as hl

Z = 0.05


def test_sweep_detects_period_two_inside_the_hill_tongue_and_period_one_outside():
    # docs/validation.md §6.3/6.4: α = 0.3, F = 1, ε = 0.1: the in-contact period-1 orbit is
    # unstable by period doubling for 1.883144 < Ω < 2.106392 and stable outside
    m = hl.Model(zeta=Z, load=1.0, stiffness=[0.3], te=[0.1])
    sw = hl.sweep(m, [1.7, 1.8, 2.0, 2.3], direction="up", periods=300, record=40)
    assert list(sw.period) == [1, 1, 2, 1]
    o = hl.periodic_orbit(m, 1.7)
    assert sw.u_max[0] == pytest.approx(o.u_max, abs=1e-8)


def test_sweep_jumps_land_on_the_folds():
    m = hl.Model(zeta=Z, load=0.1, te=[0.02])
    br = hl.frequency_response(m, omega=(0.5, 1.5))
    fold_a, fold_b = max(p.omega for p in br.folds()), min(p.omega for p in br.folds())
    grid = np.arange(0.80, 1.0001, 0.005)
    up, down = hl.sweep(m, grid, direction="both", periods=400, record=10)
    (a0, a1, _), = up.jumps(0.03)
    (b0, b1, _), = down.jumps(0.03)
    assert a0 <= fold_a <= a1 and b1 <= fold_b <= b0  # within one grid step
    # away from the hysteresis band both sweeps sit on the (stable) branch
    o = hl.periodic_orbit(m, 0.8)
    for sw in (up, down):
        i = np.argmin(np.abs(sw.omega - 0.8))
        assert sw.u_max[i] == pytest.approx(o.u_max, abs=1e-7)


def test_detect_period():
    P = np.array([[1.0, 0.0], [2.0, 0.5]] * 10)
    assert hl.detect_period(P) == 2
    assert hl.detect_period(np.random.default_rng(0).normal(size=(40, 2))) == 0


def test_sweep_bad_input():
    m = hl.Model(zeta=Z, load=0.1)
    with pytest.raises(ValueError, match="direction"):
        hl.sweep(m, [1.0], direction="sideways")
    with pytest.raises(ValueError, match="omega"):
        hl.sweep(m, [0.0, 1.0])
    with pytest.raises(ValueError, match="record"):
        hl.sweep(m, [1.0], periods=10, record=10)


def test_sweep_in_chunks_with_progress_bar_is_the_same_sweep():
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1])
    grid = np.linspace(0.5, 1.5, 25)
    a = hl.sweep(m, grid, "both", periods=50, record=5)
    b = hl.sweep(m, grid, "both", periods=50, record=5, progress=True)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.u_max, y.u_max)
        np.testing.assert_array_equal(x.poincare, y.poincare)


def test_sweep_with_one_period_count_per_frequency():
    # a count per frequency: the same counts give the same sweep bit for bit; each
    # frequency runs its own count from the previous end state, so the first frequency of
    # a (300, 60) run-up is a 300-period run there and the second continues from its end
    m = hl.Model(zeta=Z, load=0.1, te=[0.1])
    grid = np.array([1.0, 1.3])
    a = hl.sweep(m, grid, periods=200, record=20)
    b = hl.sweep(m, grid, periods=[200, 200], record=20)
    np.testing.assert_array_equal(a.poincare, b.poincare)
    np.testing.assert_array_equal(a.u_max, b.u_max)
    c = hl.sweep(m, grid[::-1], periods=[60, 300], record=20)  # given in omega's order
    one = hl.sweep(m, [1.0], periods=300, record=20)
    np.testing.assert_array_equal(c.poincare[0], one.poincare[0])
    two = hl.sweep(m, [1.3], periods=60, record=20, state=one.end_state[0])
    np.testing.assert_array_equal(c.poincare[1], two.poincare[0])
    down = hl.sweep(m, grid, "down", periods=[300, 60], record=20)
    np.testing.assert_array_equal(down.poincare[0],
                                  hl.sweep(m, [1.3], periods=60, record=20).poincare[0])
    with pytest.raises(ValueError, match="periods"):
        hl.sweep(m, grid, periods=[200], record=20)
    with pytest.raises(ValueError, match="record"):
        hl.sweep(m, grid, periods=[200, 20], record=20)
    with pytest.raises(ValueError, match="escapes"):
        hl.sweep(m, grid, escapes="ignore")
