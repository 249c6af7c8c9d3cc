"""The unbounded band (docs/validation.md §6.12): the Ω intervals where the homogeneous
limit u'' + 2ζu' + k(τ)g(u) = 0 of the model is unstable.

κ_c = 1: the limit is Hill's equation; its band edges (μ = −1) are checked against the
zeros of Hill's infinite determinant, a Fourier–Galerkin computation written here
(tolerance 1e-8), and against the seed pair's values 1.883144 and 2.106392 (1e-6).
κ_c = 0.5 and 2: the limit is piecewise linear; direct long integrations with SciPy (events
at u = 0, written here) grow inside and decay outside the band at 6 frequencies near each
edge, at the growth factor the band reports (1e-6: slow convergence onto the growing
direction near the edge of the locking range limits the direct estimate)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import hypoidlib as hl

Z, A = 0.05, 0.3


def hill_determinant(omega, zeta=Z, alpha=A, K=24):
    """Normalised Hill determinant for solutions Σ_{k odd} c_k e^{ikΩτ/2} (μ = −1) of
    y'' + 2ζy' + (1 + α cos Ωτ)y = 0: real for real Ω (rows k and −k are conjugate)."""
    ks = np.arange(-(2 * K - 1), 2 * K, 2)
    n = len(ks)
    D = np.zeros((n, n), complex)
    for i, k in enumerate(ks):
        d = 1 - (k * omega / 2) ** 2 + 2j * zeta * k * omega / 2
        D[i, i] = 1.0
        if i > 0:
            D[i, i - 1] = alpha / 2 / d
        if i < n - 1:
            D[i, i + 1] = alpha / 2 / d
    return np.linalg.det(D).real


def test_seed_band_is_hills_tongue():
    band = hl.unbounded_band(hl.Model(Z, 0.1, stiffness=[A], te=[0.1]))
    assert len(band) == 1
    lo, hi = band.intervals[0]
    ref_lo = brentq(hill_determinant, 1.8, 1.95, xtol=1e-14)
    ref_hi = brentq(hill_determinant, 2.05, 2.2, xtol=1e-14)
    assert abs(lo - ref_lo) < 1e-8 and abs(hi - ref_hi) < 1e-8, (lo, hi, ref_lo, ref_hi)
    assert abs(lo - 1.883144) < 1e-6 and abs(hi - 2.106392) < 1e-6
    # period-2 growth (μ < −1) and ρ = 1 at the edges
    assert band.locked == (2,)
    assert abs(band.growth(lo) - 1) < 1e-8 and abs(band.growth(hi) - 1) < 1e-8
    # the band does not depend on the load, the TE or the external force
    other = hl.unbounded_band(hl.Model(Z, 3.0, stiffness=[A], te=[0.4],
                                       external_force=[0.2]))
    assert other.intervals == band.intervals


def test_outside_the_band_the_limit_decays_at_exp_minus_zeta_T():
    # tr J = −2ζ: det M = e^{−2ζT}; with complex multipliers |μ| = e^{−ζT} (identity, 1e-10)
    m = hl.Model(Z, 0.1, stiffness=[A])
    for w in (0.7, 1.5, 2.4):
        g = hl.limit_growth(m, w)
        assert g.locked == 0
        assert abs(g.factor - math.exp(-Z * 2 * math.pi / w)) < 1e-10


def _limit_growth_by_scipy(kc, omega, periods=150):
    """Growth per period of u'' + 2ζu' + (1 + α cos Ωτ) g(u) = 0 (g = u, κ_c u) over the
    last 20 of ``periods`` periods (converged onto the growing direction), integrated with DOP853 restarted at each u = 0."""
    T = 2 * math.pi / omega

    y, t, norms = np.array([1.0, 0.3]), 0.0, []
    for p in range(periods):
        t_end = (p + 1) * T
        while t < t_end:
            side = 1.0 if (y[0] > 0 or (y[0] == 0 and y[1] > 0)) else -1.0
            stiff = 1.0 if side > 0 else kc

            def rhs(tt, yy, stiff=stiff):
                return [yy[1], -2 * Z * yy[1] - (1 + A * math.cos(omega * tt)) * stiff * yy[0]]

            def leaves(tt, yy):
                return yy[0]
            leaves.terminal, leaves.direction = True, -side
            r = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=1e-12,
                          atol=1e-14 * np.linalg.norm(y), events=leaves)
            if r.status == 1:
                t, y = r.t_events[0][-1], r.y_events[0][-1].copy()
                y[0] = 0.0
            else:
                t, y = t_end, r.y[:, -1]
        n = np.linalg.norm(y)
        norms.append(n)
        y = y / n
    return math.exp(np.mean(np.log(norms[-20:])))


@pytest.mark.parametrize("kc", [0.5, 2.0])
def test_piecewise_linear_band_against_direct_integration(kc):
    m = hl.Model(Z, 0.1, stiffness=[A], te=[0.1], coast_ratio=kc)
    band = hl.unbounded_band(m)
    assert len(band) == 1
    lo, hi = band.intervals[0]
    # the principal tongue of the bilinear oscillator lies around 2ω_b, ω_b = 2√κ/(1+√κ)
    wb = 2 * math.sqrt(kc) / (1 + math.sqrt(kc))
    assert lo < 2 * wb < hi
    for edge, inward in ((lo, 1.0), (hi, -1.0)):
        for d in (0.003, 0.01, 0.02):
            for side in (inward, -inward):
                w = edge + side * d
                direct = _limit_growth_by_scipy(kc, w)
                assert (direct > 1.0) == (side == inward), (kc, w, direct)
                assert abs(hl.limit_growth(m, w).factor - direct) < 1e-6, (kc, w, direct)


def test_no_stiffness_variation_gives_an_empty_band_and_bad_input_is_named():
    band = hl.unbounded_band(hl.Model(Z, 0.1, te=[0.1]))
    assert len(band) == 0 and not band and band.edges.size == 0
    assert "none" in band.summary()
    with pytest.raises(ValueError, match="coast_ratio.*> 0"):
        hl.Model(Z, 0.1, stiffness=[A], coast_ratio=0.0)
    with pytest.raises(TypeError, match="model must be a hypoidlib.Model"):
        hl.unbounded_band("seed")
    with pytest.raises(ValueError, match="omega"):
        hl.unbounded_band(hl.Model(Z, 0.1, stiffness=[A]), omega=(2.0, 1.0))


def test_band_of_a_gear_pair_in_rpm():
    gp = hl.presets.seed_hypoid()
    band = hl.unbounded_band(gp)
    assert band.intervals == hl.unbounded_band(gp.model()).intervals
    (r0, r1), = band.in_rpm(gp)
    assert r0 == pytest.approx(float(gp.pinion_rpm(band.intervals[0][0])), rel=1e-12)
    assert "rpm" in band.summary(gp) and r0 < r1
