"""Single-term harmonic balance (docs/validation.md §6.6) against its closed forms and the exact
shooting solution."""
import numpy as np
import pytest

import hypoidlib as hl

Z = 0.05


@pytest.mark.parametrize("fa, fold_a, fold_b", [(0.02, 0.9265, 0.8746), (0.05, 0.8261, 0.6801),
                                                (0.10, 0.7229, 0.5515)])
def test_hb_folds(fa, fold_a, fold_b):
    # §6.7 / T8: HB folds from the closed forms (1e-3)
    r = hl.harmonic_balance_response(hl.Model(zeta=Z, load=0.1, te=[fa]))
    assert sorted(r.folds) == pytest.approx([fold_b, fold_a], abs=1e-3)


def test_hb_is_exact_without_impact():
    # no impact: N_a = 1, N_m = x_m − 1, so HB is the exact linear solution (§6.1)
    r = hl.harmonic_balance_response(hl.Model(zeta=Z, load=0.1, te=[0.005]))
    A = 0.005 * r.omega**2 / np.hypot(1 - r.omega**2, 2 * Z * r.omega)
    np.testing.assert_allclose(r.x_amp, A, rtol=1e-9)
    np.testing.assert_allclose(r.x_mean, 1.1, atol=1e-12)
    assert not r.folds


def test_describing_functions_limits():
    # contact throughout: f(x) = x − 1 exactly; entirely in the gap: f = 0
    assert hl.describing_functions(3.0, 0.5) == pytest.approx((2.0, 1.0))
    assert hl.describing_functions(0.0, 0.5) == pytest.approx((0.0, 0.0))
    # symmetric orbit hitting both flanks equally: zero mean force
    assert hl.describing_functions(0.0, 3.0)[0] == pytest.approx(0.0, abs=1e-14)


def test_hb_places_fold_b_below_the_exact_one():
    # §6.7 trend: HB fold B is lower than the exact one, more so for stronger impacts
    errs = []
    for fa in (0.02, 0.05, 0.10):
        m = hl.Model(zeta=Z, load=0.1, te=[fa])
        exact = min(p.omega for p in hl.frequency_response(m, omega=(0.4, 1.6)).folds())
        hb = min(hl.harmonic_balance_response(m).folds)
        errs.append((exact - hb) / exact)
    assert all(e > 0 for e in errs) and errs[0] < errs[1] < errs[2]
    assert errs == pytest.approx([0.014, 0.039, 0.058], abs=3e-3)


def test_hb_rejects_what_it_cannot_do():
    with pytest.raises(ValueError, match="constant stiffness"):
        hl.harmonic_balance_response(hl.Model(zeta=Z, load=0.1, stiffness=[0.2], te=[0.1]))
