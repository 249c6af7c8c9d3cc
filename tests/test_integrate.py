"""Event-located integration: identities, finite differences, closed forms, SciPy."""
import numpy as np
import pytest

import hypoidlib as hl
from hypoidlib.engine import flow
import scipy_reference as ref

Z = 0.05


@pytest.mark.parametrize("model, omega, s0, regime", [
    (hl.Model(zeta=Z, load=1.0, stiffness=[0.3], te=[0.05]), 1.5, [2.0, 0.0], "contact"),
    (hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1]), 1.0, [1.1, 0.0], "separate"),
    (hl.Model(zeta=Z, load=0.05, stiffness=[0.2], te=[0.3], coast_ratio=0.7), 0.9,
     [3.5, 0.0], "back flank"),
])
def test_liouville_det_monodromy(model, omega, s0, regime):
    # docs/validation.md §6.2: det Φ(nT) = exp(−2ζ nT) in every regime, to 1e-10
    n = 3
    fl = flow(model, omega, s0, periods=n, variational=True, record_from=0)
    if regime == "contact":
        assert fl.u_min > 1 and fl.events == 0
    elif regime == "separate":
        assert -1 < fl.u_min < 1 and fl.events > 0
    else:
        assert fl.u_min < -1
    assert np.linalg.det(fl.monodromy) == pytest.approx(np.exp(-2 * Z * n * 2 * np.pi / omega),
                                                         abs=1e-10)


@pytest.mark.parametrize("s0", [[1.1, 0.0], [0.2, 0.9], [-1.4, 0.3]])
def test_monodromy_and_sensitivities_equal_finite_differences(s0):
    # central differences of the flow, 1e-6 relative (orbits that cross u = ±1)
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1], coast_ratio=1.5)
    om, d = 0.95, 1e-6
    N = hl.default_steps(om)
    fl = flow(m, om, s0, periods=2, variational=True, sensitivity=True, steps_per_period=N)
    assert fl.events > 0
    s0 = np.asarray(s0)
    M_fd = np.column_stack([
        (flow(m, om, s0 + e, periods=2, steps_per_period=N).state
         - flow(m, om, s0 - e, periods=2, steps_per_period=N).state) / (2 * d)
        for e in (np.array([d, 0]), np.array([0, d]))])
    np.testing.assert_allclose(fl.monodromy, M_fd, rtol=1e-6, atol=1e-7)
    S_fd = (flow(m, om + d, s0, periods=2, steps_per_period=N).state
            - flow(m, om - d, s0, periods=2, steps_per_period=N).state) / (2 * d)
    np.testing.assert_allclose(fl.sensitivity, S_fd, rtol=1e-6, atol=1e-7)
    fl_F = flow(m, om, s0, periods=2, sensitivity=True, steps_per_period=N,
                sensitivity_to="load")
    S_F = (flow(m.replace(load=0.1 + d), om, s0, periods=2, steps_per_period=N).state
           - flow(m.replace(load=0.1 - d), om, s0, periods=2, steps_per_period=N).state) / (2 * d)
    np.testing.assert_allclose(fl_F.sensitivity, S_F, rtol=1e-6, atol=1e-7)


def _steady_harmonics(m, om, s0, periods):
    fl = flow(m, om, s0, periods=periods)
    last = flow(m, om, fl.state, periods=1, history=True, record_from=0)
    u = last.history[:-1, 1]
    X = np.fft.rfft(u) / len(u)
    return X, last


@pytest.mark.parametrize("om, A_ref", [(0.5, 0.00665190), (1.5, 0.03574357),
                                       (2.5, 0.02378257), (3.0, 0.02248420)])
def test_linear_limit_amplitude_and_phase(om, A_ref):
    # docs/validation.md §6.1: α = 0, NI: x = 1 + F + A cos(Ωτ − φ), amplitude and phase to 1e-9
    F, Fa = 0.1, 0.02
    m = hl.Model(zeta=Z, load=F, te=[Fa])
    A = Fa * om**2 / np.hypot(1 - om**2, 2 * Z * om)
    phi = np.arctan2(2 * Z * om, 1 - om**2)
    X, last = _steady_harmonics(m, om, [1 + F + A * np.cos(phi), 0.0], 600)
    assert last.u_min > 1  # no impact
    assert abs(X[0].real - (1 + F)) < 1e-9
    assert abs(2 * abs(X[1]) - A) < 1e-9
    assert abs(np.angle(X[1]) + phi) < 1e-9 / A
    assert A == pytest.approx(A_ref, abs=1e-8)  # closed form against the table


@pytest.mark.parametrize("alpha, F, Fa, om, xm, c1, c2", [
    (0.3, 1.0, 0.1, 0.5, 2.05390375, 0.38317310, 0.55420570),
    (0.3, 1.0, 0.1, 1.5, 1.99141390, 0.05765376, 0.00108041),
    (0.3, 1.0, 0.1, 2.5, 2.00918776, 0.06132118, 0.00038318),
    (0.2, 0.1, 0.01, 0.5, 1.10232719, 0.02373278, 0.02343704),
    (0.2, 0.1, 0.01, 1.5, 1.10019428, 0.00195681, 0.00002444),
])
def test_fourier_galerkin_table_by_integration_to_steady_state(fg, alpha, F, Fa, om, xm, c1, c2):
    # docs/validation.md §6.5 (k = 1 + α cos Ωτ, forcing +F_aΩ² cos Ωτ): 1e-7 on x_mean, 2|c_n|
    m = hl.Model(zeta=Z, load=F, stiffness=[alpha], te=[Fa])
    idx, c = fg(alpha, F, Fa, om, Z)
    n = len(idx) // 2
    assert 1 + c[n].real == pytest.approx(xm, abs=1e-8)  # oracle reproduces the table
    X, last = _steady_harmonics(m, om, [xm, 0.0], int(60 * om) + 60)
    assert last.u_min > 1
    assert X[0].real == pytest.approx(xm, abs=1e-7)
    assert 2 * abs(X[1]) == pytest.approx(c1, abs=1e-7)
    assert 2 * abs(X[2]) == pytest.approx(c2, abs=1e-7)
    assert 2 * abs(X[1]) == pytest.approx(2 * abs(c[n + 1]), abs=1e-9)


def test_agreement_with_scipy_over_ten_periods_of_an_impacting_orbit():
    # solve_ivp DOP853 rtol 1e-12 with events at u = ±1: 1e-10
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1])
    s0 = [1.1, 0.0]
    y_ref = ref.flow(m, 1.0, s0, periods=10)
    fl = flow(m, 1.0, s0, periods=10)
    assert fl.events >= 10
    np.testing.assert_allclose(fl.state, y_ref, atol=1e-10)
    fl2 = flow(m, 1.0, s0, periods=10, variational=True)
    _, M_ref = ref.flow(m, 1.0, s0, periods=10, variational=True)
    np.testing.assert_allclose(fl2.monodromy, M_ref, atol=1e-9)


def test_observed_order_with_and_without_event_location():
    # impacting orbit over one period; reference = the same scheme with 8x finer grid
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1])
    s0 = [1.1, 0.0]
    y_ref = ref.flow(m, 1.0, s0, periods=1, rtol=1e-13, atol=1e-14)
    Ns = np.array([24, 48, 96])
    err_ev = [np.linalg.norm(flow(m, 1.0, s0, steps_per_period=N).state - y_ref) for N in Ns]
    err_nv = [np.linalg.norm(flow(m, 1.0, s0, steps_per_period=N, locate_events=False).state
                             - y_ref) for N in Ns]
    p_ev = np.polyfit(np.log(Ns), np.log(err_ev), 1)[0]
    p_nv = np.polyfit(np.log(Ns), np.log(err_nv), 1)[0]
    assert -6.8 < p_ev < -5.3, (err_ev, p_ev)  # order 6 kept across the kinks
    assert p_nv > -3.0, (err_nv, p_nv)  # without event location the order collapses


def test_located_extremes_are_as_accurate_as_the_orbit():
    # closed-form linear limit: max/min = 1 + F ± A
    F, Fa, om = 0.1, 0.02, 0.8
    m = hl.Model(zeta=Z, load=F, te=[Fa])
    A = Fa * om**2 / np.hypot(1 - om**2, 2 * Z * om)
    fl = flow(m, om, [1 + F + 0.03, 0.0], periods=400, record_from=399)
    assert fl.u_max == pytest.approx(1 + F + A, abs=1e-10)
    assert fl.u_min == pytest.approx(1 + F - A, abs=1e-10)


def test_flow_many_matches_serial_flow():
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1])
    states = np.array([[1.1, 0.0], [0.5, 0.2], [-0.5, 0.1]])
    ends, ext, poinc = hl.flow_many(m, 0.9, states, periods=5)
    for i, s in enumerate(states):
        np.testing.assert_array_equal(ends[i], flow(m, 0.9, s, periods=5).state)
    assert poinc.shape == (3, 6, 2)


def test_bad_input():
    m = hl.Model(zeta=Z, load=0.1)
    with pytest.raises(ValueError, match="omega"):
        flow(m, 0.0, [1, 0])
    with pytest.raises(ValueError, match="omega"):
        flow(m, float("nan"), [1, 0])
    with pytest.raises(ValueError, match="state"):
        flow(m, 1.0, [1, 0, 3])
    with pytest.raises(ValueError, match="periods"):
        flow(m, 1.0, [1, 0], periods=0)
