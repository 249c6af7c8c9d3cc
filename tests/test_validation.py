"""More reference values from docs/validation.md (sections cited per test; tolerances as stated
there or tighter where our event-located method is more accurate)."""
import numpy as np
import pytest
from scipy.optimize import brentq

import hypoidlib as hl

Z = 0.05


@pytest.fixture(scope="module")
def fa10():
    # §6.7: constant stiffness, F = 0.1, F_a = 0.10
    return hl.frequency_response(hl.Model(zeta=Z, load=0.1, te=[0.1]), omega=(0.4, 2.2))


def test_pd_band_of_the_constant_stiffness_impacting_branch(fa10):
    # §6.7 / T7: period-1 unstable by PD for 1.226701 < Ω < 1.952685 (±1e-4)
    pd = sorted(p.omega for p in fa10.period_doublings())
    assert pd == pytest.approx([1.226701, 1.952685], abs=1e-4)
    inside = (fa10.omega > 1.3) & (fa10.omega < 1.9)
    assert not fa10.stable[inside].any()
    assert (fa10.u_min[fa10.omega <= 2.0] >= 0.38 - 1e-3).all()  # SSI, not DSI, for Ω ≤ 2


@pytest.mark.parametrize("fa, fold_a, fold_b", [(0.05, 0.8285, 0.7080), (0.10, 0.7314, 0.5853)])
def test_folds_of_the_constant_stiffness_family(fa, fold_a, fold_b):
    # §6.7: folds quoted to ±3e-4 from an implementation without event location; ±1e-3
    br = hl.frequency_response(hl.Model(zeta=Z, load=0.1, te=[fa]), omega=(0.4, 1.6))
    f = sorted(p.omega for p in br.folds())
    assert f == pytest.approx([fold_b, fold_a], abs=1e-3)


def test_ssi_orbit_at_resonance_for_the_strongest_forcing():
    # §6.7: F_a = 0.10, Ω = 1.0: x_mean 1.0395, max 1.3044, min 0.8036 (1e-3)
    o = hl.periodic_orbit(hl.Model(zeta=Z, load=0.1, te=[0.1]), 1.0)
    tau, u, du, k = o.time_history()
    assert o.regime == "single-sided"
    assert np.mean(u[:-1]) == pytest.approx(1.0395, abs=1e-3)
    assert o.u_max == pytest.approx(1.3044, abs=1e-3) and o.u_min == pytest.approx(0.8036, abs=1e-3)


def test_quasi_static_limit():
    # §6.5 / T10: α = 0.3, F = 1, F_a = 0.1, Ω = 0.01: mean(x − 1) = 1.0482889 (1e-5),
    # approaching F/√(1 − α²) = 1.0482848 as Ω → 0
    m = hl.Model(zeta=Z, load=1.0, stiffness=[0.3], te=[0.1])
    o = hl.periodic_orbit(m, 0.01, guess=[1 + 1 / 0.7, 0.0])
    tau, u, du, k = o.time_history()
    assert np.mean(u[:-1] - 1) == pytest.approx(1.0482889, abs=1e-5)
    assert abs(np.mean(u[:-1] - 1) - 1 / np.sqrt(1 - 0.09)) < 1e-5


def _max_mu(alpha, omega, zeta):
    hill = hl.Model(zeta=zeta, load=20.0, stiffness=[alpha])
    fl = hl.flow(hill, omega, [21.0, 0.0], variational=True, record_from=0)
    assert fl.u_min > 1
    return np.max(np.abs(np.linalg.eigvals(fl.monodromy)))


@pytest.mark.parametrize("zeta, alpha_c", [(0.01, 0.0400009), (0.02, 0.0800070),
                                           (0.10, 0.4008740)])
def test_hill_threshold_for_other_dampings(zeta, alpha_c):
    # §6.3: critical α at Ω = 2 (1e-6)
    a = brentq(lambda a: _max_mu(a, 2.0, zeta) - 1, 0.5 * alpha_c, 1.5 * alpha_c, xtol=1e-12)
    assert a == pytest.approx(alpha_c, abs=1e-6)


@pytest.mark.parametrize("alpha, lo, hi", [(0.25, 1.920647, 2.070519), (0.40, 1.820141, 2.165411)])
def test_hill_instability_bands(alpha, lo, hi):
    # §6.3: principal tongue edges for ζ = 0.05 (1e-6), μ = −1 at both
    f = lambda w: np.linalg.det(  # noqa: E731
        hl.flow(hl.Model(zeta=Z, load=20.0, stiffness=[alpha]), w, [21.0, 0.0],
                variational=True).monodromy + np.eye(2))
    assert brentq(f, 1.6, 1.99626, xtol=1e-12) == pytest.approx(lo, abs=1e-6)
    assert brentq(f, 1.99626, 2.4, xtol=1e-12) == pytest.approx(hi, abs=1e-6)


def test_phase_cancellation_keeps_contact():
    # §6.4(c): F = 0.35, F_a = 0.1, α = 0.3 (in phase) stays NI and stable on 0.3 ≤ Ω ≤ 1.75;
    # the largest half peak-to-peak, 0.250, occurs near the Ω ≈ 0.494 super-harmonic
    br = hl.frequency_response(hl.Model(zeta=Z, load=0.35, stiffness=[0.3], te=[0.1]),
                               omega=(0.3, 1.75))
    assert (br.regime == "no-impact").all() and br.stable.all()
    i = np.argmax(br.half_peak_to_peak)
    assert br.half_peak_to_peak[i] == pytest.approx(0.250, abs=1e-3)
    assert br.omega[i] == pytest.approx(0.494, abs=5e-3)
