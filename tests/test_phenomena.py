"""Lyapunov exponents, basins, regime maps, bifurcation diagrams, Fourier fitting."""
import numpy as np
import pytest

import hypoidlib as hl

Z = 0.05
CHAOTIC = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.2])  # chaotic near Ω = 1.4


def test_lyapunov_trace_identity_and_stable_orbit():
    # λ1 + λ2 = −2ζ exactly (1e-10); stable orbit with complex multipliers: both −ζ
    # (finite-time average over 2000 periods: error O(1/n), tolerance 2e-4)
    m = hl.Model(zeta=Z, load=0.1, te=[0.02])
    o = hl.periodic_orbit(m, 1.0)
    assert np.iscomplex(o.multipliers).all() and o.stable
    l1, l2, _, _ = hl.lyapunov_exponents(m, 1.0, state=o.state0, transient=0, periods=2000)
    assert l1 + l2 == pytest.approx(-2 * Z, abs=1e-10)
    assert l1 == pytest.approx(-Z, abs=2e-4) and l2 == pytest.approx(-Z, abs=2e-4)


def test_lyapunov_real_multipliers_give_log_modulus():
    # stable orbit with real multipliers: λ1 = log|μ1|/T (independent: the monodromy);
    # the finite-time estimate converges like 1/(nT): error < 1e-4 at 4000 periods
    m = hl.Model(zeta=Z, load=0.1, te=[0.02])
    br = hl.frequency_response(m, omega=(0.5, 1.5))
    i = int(np.flatnonzero(br.stable & (np.abs(br.multipliers[:, 0].imag) < 1e-12)
                           & (br.omega > 0.6))[0])
    T = 2 * np.pi / br.omega[i]
    exact = np.log(abs(br.multipliers[i, 0])) / T
    e = [abs(hl.lyapunov_exponents(m, br.omega[i], state=br.state[i], transient=0,
                                   periods=n)[0] - exact) for n in (400, 4000)]
    assert e[1] < 1e-4 and e[1] < 0.2 * e[0]


def test_lyapunov_positive_in_chaotic_window_and_converged():
    l1, l2, run, _ = hl.lyapunov_exponents(CHAOTIC, 1.4, transient=300, periods=3000)
    assert l1 > 0.02
    assert l1 + l2 == pytest.approx(-2 * Z, abs=1e-9)
    assert abs(run[-1] - run[len(run) // 2]) < 0.1 * l1  # converged to 10 %
    sw = hl.sweep(CHAOTIC, [1.4], periods=400, record=60)
    assert sw.period[0] == 0  # no period up to 30 in the Poincaré samples


def test_lyapunov_spectrum_matches_single_calls():
    g = np.array([0.8, 1.4])
    L = hl.lyapunov_spectrum(CHAOTIC, g, transient=100, periods=200)
    for w, row in zip(g, L):
        one = hl.lyapunov_exponents(CHAOTIC, w, transient=100, periods=200)
        np.testing.assert_allclose(row, [one.lambda1, one.lambda2], rtol=1e-12)


def test_basins_find_both_coexisting_orbits():
    m = hl.Model(zeta=Z, load=0.1, te=[0.02])
    br = hl.frequency_response(m, omega=(0.5, 1.5))
    om = 0.91  # inside the hysteresis band (folds 0.8872, 0.9269)
    orbits = [hl.periodic_orbit(m, om, guess=br.state[i]) for i in
              np.flatnonzero((np.abs(br.omega - om) < 0.01) & br.stable)]
    low, high = sorted(orbits, key=lambda o: o.u_max)[::len(orbits) - 1]
    assert high.u_max - low.u_max > 0.05
    b = hl.basins_of_attraction(m, om, [low, high], u_range=(0.6, 1.6), du_range=(-0.4, 0.4),
                                n=(24, 24), periods=300, progress=False)
    f = b.fractions()
    assert f.get(0, 0) > 0.05 and f.get(1, 0) > 0.05
    # a grid point on (near) an orbit belongs to it
    i = np.argmin(np.abs(b.u0 - low.state0[0]))
    j = np.argmin(np.abs(b.du0 - low.state0[1]))
    assert b.labels[j, i] == 0


def test_regime_map_agrees_with_shooting():
    m = hl.Model(zeta=Z, load=0.1, te=[0.02])
    rm = hl.regime_map(m, [0.5, 1.0, 1.5], [0.05, 0.1, 2.0], progress=False)
    for i, F in enumerate(rm.load):
        for j, w in enumerate(rm.omega):
            o = hl.periodic_orbit(m.replace(load=F), w)
            assert rm.NAMES[rm.code[i, j]] == o.regime
    assert rm.code[2].tolist() == [0, 0, 0]  # heavy load: contact kept


def test_bifurcation_diagram_points():
    om, u, sw = hl.bifurcation_diagram(hl.Model(zeta=Z, load=1.0, stiffness=[0.3], te=[0.1]),
                                       [1.7, 2.0], periods=300, record=20)
    assert len(np.unique(np.round(u[om == 1.7], 8))) == 1
    assert len(np.unique(np.round(u[om == 2.0], 6))) == 2


def test_fourier_fit_recovers_a_known_series():
    x = np.linspace(0, 1, 97, endpoint=False)
    th = 2 * np.pi * x
    y = 2.5e8 * (1 + 0.2 * np.cos(th + 0.4) + 0.05 * np.cos(3 * th - 1.0))
    fit = hl.fit_mesh_series(x, y, harmonics=4)
    assert fit.mean == pytest.approx(2.5e8, rel=1e-12)
    a, p = fit.relative()
    np.testing.assert_allclose(a, [0.2, 0, 0.05, 0], atol=1e-12)
    assert p[0] == pytest.approx(0.4, abs=1e-10) and p[2] == pytest.approx(-1.0, abs=1e-10)
    assert fit.max_error < 1e-4 * 2.5e8 * 1e-6
    np.testing.assert_allclose(fit(th), y, rtol=1e-12)
    # a square wave is not a finite series: the error is reported
    sq = np.where(x < 0.5, 1.0, 0.0)
    assert hl.fit_mesh_series(x, sq, 5).max_error > 0.1


def test_fourier_fit_bad_input():
    with pytest.raises(ValueError, match="harmonics"):
        hl.fit_mesh_series(np.linspace(0, 1, 5, endpoint=False), np.ones(5), harmonics=3)
    with pytest.raises(ValueError, match="same length"):
        hl.fit_mesh_series([0, 0.5], [1.0], 1)
