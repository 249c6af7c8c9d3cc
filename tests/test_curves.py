"""Two-parameter fold curves (first step of operating maps): every point is a fold of the
one-parameter response, and the cusp obeys the scaling identity of the constant-stiffness
model (docs/validation.md §6.4: with α = 0 the response depends on ε/F only)."""
import numpy as np
import pytest

import hypoidlib as hl

Z = 0.05


@pytest.fixture(scope="module")
def curve():
    m = hl.Model(zeta=Z, load=0.1, te=[0.02])
    fold = hl.frequency_response(m, omega=(0.5, 1.5)).folds()[0]
    return m, hl.fold_curve(m, fold, "load", bounds=(0.05, 0.3), omega=(0.5, 1.5))


def test_every_point_of_the_fold_curve_is_a_fold_of_the_frequency_response(curve):
    m, c = curve
    assert len(c) > 20 and len(c.cusps()) == 1
    for i in (len(c) // 5, len(c) // 3, 2 * len(c) // 3):
        w, F = c.omega[i], c.values[i]
        folds = [p.omega for p in hl.frequency_response(m.replace(load=F),
                                                        omega=(0.5, 1.5)).folds()]
        assert min(abs(np.array(folds) - w)) < 1e-8, (w, F, folds)


def test_the_cusp_scales_with_the_excitation(curve):
    # α = 0: u − 1 scales with F, so the folds depend on ε/F only: doubling ε doubles the
    # load of the cusp and keeps its frequency (exact)
    m, c = curve
    _, w1, F1 = c.cusps()[0]
    m2 = hl.Model(zeta=Z, load=0.2, te=[0.04])
    fold2 = hl.frequency_response(m2, omega=(0.5, 1.5)).folds()[0]
    c2 = hl.fold_curve(m2, fold2, "load", bounds=(0.1, 0.6), omega=(0.5, 1.5))
    _, w2, F2 = c2.cusps()[0]
    assert w2 == pytest.approx(w1, abs=1e-7) and F2 == pytest.approx(2 * F1, rel=1e-7)
    # beyond the cusp (lighter excitation relative to the load) there is no jump
    assert not hl.frequency_response(m.replace(load=1.05 * F1), omega=(0.5, 1.5)).folds()


def test_fold_curve_refuses_bad_input(curve):
    m, c = curve
    br = hl.frequency_response(m, omega=(0.5, 1.5))
    with pytest.raises(ValueError, match="point must be a fold"):
        hl.fold_curve(m, br.grazings()[0])
    with pytest.raises(ValueError, match="parameter must be one of"):
        hl.fold_curve(m, br.folds()[0], parameter="mass")
    with pytest.raises(ValueError, match="outside bounds"):
        hl.fold_curve(m, br.folds()[0], bounds=(0.2, 0.3))
