"""Two-parameter curves of folds, period doublings and grazing: every point is a special
point of the one-parameter response at its load; the cusp obeys the scaling identity of the
constant-stiffness model (docs/validation.md §6.4: with α = 0 the response depends on ε/F
only); in permanent contact the period-doubling curve is vertical at the transition
frequencies of Hill's equation (§6.3, computed here independently with SciPy)."""
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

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
    _, w1, F1, _ = c.cusps()[0]
    m2 = hl.Model(zeta=Z, load=0.2, te=[0.04])
    fold2 = hl.frequency_response(m2, omega=(0.5, 1.5)).folds()[0]
    c2 = hl.fold_curve(m2, fold2, "load", bounds=(0.1, 0.6), omega=(0.5, 1.5))
    _, w2, F2, _ = c2.cusps()[0]
    assert w2 == pytest.approx(w1, abs=1e-7) and F2 == pytest.approx(2 * F1, rel=1e-7)
    # beyond the cusp (lighter excitation relative to the load) there is no jump
    assert not hl.frequency_response(m.replace(load=1.05 * F1), omega=(0.5, 1.5)).folds()


def test_fold_curve_refuses_bad_input(curve):
    m, c = curve
    br = hl.frequency_response(m, omega=(0.5, 1.5))
    with pytest.raises(ValueError, match="point must be a fold point"):
        hl.fold_curve(m, br.grazings()[0])
    with pytest.raises(ValueError, match="parameter must be one of"):
        hl.fold_curve(m, br.folds()[0], parameter="mass")
    with pytest.raises(ValueError, match="outside bounds"):
        hl.fold_curve(m, br.folds()[0], bounds=(0.2, 0.3))


SEED = hl.presets.seed_model()  # ζ = 0.05, α = 0.3, ε = 0.1


@pytest.fixture(scope="module")
def light_seed():
    """The seed model at F = 0.08: impacting period doublings and a contact-loss point."""
    return hl.frequency_response(SEED.replace(load=0.08), omega=(0.3, 2.5))


def _nearest(branch, kind, omega):
    return min(abs(p.omega - omega) for p in branch.special_points if p.kind == kind)


def test_the_period_doubling_curve_passes_through_the_impacting_period_doublings(light_seed):
    pd = min(light_seed.period_doublings(), key=lambda p: abs(p.omega - 1.77))
    assert pd.u_min < 1  # single-sided impacts: the nonlinear, non-smooth case
    c = hl.period_doubling_curve(SEED, pd, bounds=(0.04, 0.1))
    assert len(c) > 10 and c.values.min() < 0.05
    for i in (2, len(c) // 2, len(c) - 3):
        b = hl.frequency_response(SEED.replace(load=c.values[i]), omega=(0.3, 2.5))
        assert _nearest(b, "period-doubling", c.omega[i]) < 1e-8, (c.omega[i], c.values[i])
        assert np.min(np.abs(c.multipliers[i] + 1.0)) < 1e-8


def _hill_monodromy_det_plus_identity(omega, zeta=0.05, alpha=0.3):
    """det(M + I) of y'' + 2ζy' + (1 + α cos Ωτ) y = 0 over one period (DOP853, 1e-12)."""
    def rhs(t, y):
        return [y[1], -2 * zeta * y[1] - (1 + alpha * np.cos(omega * t)) * y[0]]
    T = 2 * np.pi / omega
    cols = [solve_ivp(rhs, (0, T), e, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
            for e in ([1.0, 0.0], [0.0, 1.0])]
    return np.linalg.det(np.column_stack(cols) + np.eye(2))


@pytest.mark.parametrize("omega_guess, bracket", [(1.883, (1.85, 1.95)),
                                                   (2.106, (2.05, 2.15))])
def test_the_period_doubling_curve_is_vertical_at_the_hill_values_in_contact(omega_guess,
                                                                          bracket):
    hill = brentq(_hill_monodromy_det_plus_identity, *bracket, xtol=1e-13)
    br = hl.frequency_response(SEED, omega=(0.3, 2.5))
    pd = min(br.period_doublings(), key=lambda p: abs(p.omega - omega_guess))
    c = hl.period_doubling_curve(SEED, pd, bounds=(0.01, 5.0), corners="stop")
    contact = c.u_min > 1.0
    assert contact.sum() > 50 and c.values.max() == pytest.approx(5.0, abs=1e-12)
    # linear in contact: the multipliers do not depend on the load (independent method, 1e-8)
    assert np.max(np.abs(c.omega[contact] - hill)) < 1e-8
    # towards light load the orbit reaches contact loss: the curve ends at that corner
    assert c.special_points[0].kind == "corner" and "u_min=1" in c.special_points[0].note
    assert c.u_min[0] == pytest.approx(1.0, abs=1e-4)


def test_the_grazing_curve_passes_through_the_contact_loss_points(light_seed):
    g = min(light_seed.grazings(), key=lambda p: abs(p.omega - 0.75))
    c = hl.grazing_curve(SEED, g, bounds=(0.04, 0.12), omega=(0.3, 1.5))
    assert c.boundary == "u_min=1" and np.max(np.abs(c.u_min - 1.0)) < 1e-9
    for i in (1, len(c) // 2, len(c) - 2):
        b = hl.frequency_response(SEED.replace(load=c.values[i]), omega=(0.3, 2.5))
        assert _nearest(b, "grazing", c.omega[i]) < 1e-8, (c.omega[i], c.values[i])


def test_curve_exports_in_engineering_units(curve, tmp_path):
    gp = hl.presets.seed_hypoid()
    br = hl.frequency_response(SEED, omega=(0.3, 2.5))
    c = hl.period_doubling_curve(SEED, br.period_doublings()[0], bounds=(0.5, 2.0))
    rows = c.rows(gp)
    assert rows[0]["torque_pinion_nm"] == pytest.approx(gp.torque_from_load(rows[0]["load"]),
                                                        rel=1e-12)
    # the seed pair: 50 N·m is F = 1.2405 (its model's load)
    assert gp.torque_from_load(SEED.load) == pytest.approx(50.0, rel=1e-12)
    assert rows[0]["pinion_rpm"] == pytest.approx(gp.pinion_rpm(c.omega[0]), rel=1e-12)
    c.to_csv(tmp_path / "pd.csv", gp)
    head = (tmp_path / "pd.csv").read_text().splitlines()
    assert len(head) == len(c) + 1 and "torque_pinion_nm" in head[0]
    doc = json.loads(c.to_json(tmp_path / "pd.json", gp).read_text())
    assert doc["kind"] == "period-doubling" and len(doc["points"]) == len(c)
    assert [p["kind"] for p in doc["special_points"]] == ["end", "end"]
    m = curve[0]
    te = hl.fold_curve(m, hl.frequency_response(m, omega=(0.5, 1.5)).folds()[0], "te[0]",
                       bounds=(0.01, 0.04), omega=(0.5, 1.5))
    label, um = te.values_in(gp)
    assert label.endswith("[µm]") and um == pytest.approx(gp.dte_um(te.values), rel=1e-12)


def test_curves_refuse_bad_input(light_seed):
    pd = light_seed.period_doublings()[0]
    with pytest.raises(ValueError, match="point must be a grazing point"):
        hl.grazing_curve(SEED, pd)
    with pytest.raises(ValueError, match="point must be a period-doubling point"):
        hl.period_doubling_curve(SEED, light_seed.grazings()[0])
    with pytest.raises(ValueError, match="parameter must be one of"):
        hl.period_doubling_curve(SEED, pd, parameter=3)
    with pytest.raises(ValueError, match="parameter must be one of"):
        hl.period_doubling_curve(SEED, pd, parameter="te[x]")
    with pytest.raises(ValueError, match="te harmonic index"):
        hl.period_doubling_curve(SEED, pd, parameter="te[4]")
    with pytest.raises(ValueError, match="outside omega"):
        hl.period_doubling_curve(SEED, pd, omega=(2.2, 2.4))


def test_a_curve_does_not_jump_to_another_curve_across_a_grazing_corner():
    # the in-contact period-doubling line at Ω = 1.883144 meets contact loss at F ≈ 0.107;
    # Newton from there once converged on the impacting tongue (Ω ≈ 1.77): refused now
    m = hl.Model(zeta=Z, load=0.3, stiffness=[0.3], te=[0.1])
    pd = min(hl.frequency_response(m).period_doublings(), key=lambda p: p.omega)
    c = hl.period_doubling_curve(m, pd, bounds=(0.05, 0.3), corners="stop")
    assert np.max(np.abs(c.omega - 1.883144)) < 1e-6
    steps = np.hypot(np.diff(c.omega), np.diff(c.values))
    assert steps.max() < 0.06 and steps.min() > 0  # within ds_max, no repeated point
    assert c.special_points[0].kind == "corner"


def test_other_parameters_stay_in_their_domain():
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1])
    fold = hl.frequency_response(m).folds()[0]
    c = hl.fold_curve(m, fold, parameter="zeta", bounds=(0.001, 0.5))
    assert c.values.min() >= 0.001 and len(c) > 10
    # no back-flank contact on this fold: κ_c does not matter (docs/validation.md §6.9)
    k = hl.fold_curve(m, fold, parameter="coast_ratio", bounds=(0.01, 3.0))
    assert np.ptp(k.omega) < 1e-12 and k.values.max() == pytest.approx(3.0)
    with pytest.raises(ValueError, match=r"domain of zeta: \[0, 1\)"):
        hl.fold_curve(m, fold, parameter="zeta", bounds=(0.0, 1.0))
    with pytest.raises(ValueError, match="domain of stiffness"):
        hl.fold_curve(m, fold, parameter="stiffness[0]", bounds=(0.0, 1.0))
    with pytest.raises(ValueError, match="domain of load"):
        hl.fold_curve(m, fold, bounds=(-1.0, 1.0))
    c = hl.fold_curve(m, fold, bounds=(0.0, 0.3))
    assert c.omega.min() >= 0.3  # the omega window holds every point


def test_curve_inputs_are_checked(light_seed):
    import dataclasses
    pd = light_seed.period_doublings()[0]
    with pytest.raises(ValueError, match="steps_per_period"):
        hl.period_doubling_curve(SEED, pd, steps_per_period=0)
    with pytest.raises(ValueError, match="point.period"):
        hl.period_doubling_curve(SEED, dataclasses.replace(pd, period=0))
    with pytest.raises(ValueError, match="point.state"):
        hl.period_doubling_curve(SEED, dataclasses.replace(pd, state=np.array([np.nan, 0])))
    other = SEED.replace(zeta=0.06)
    with pytest.raises(ValueError, match="another model: its zeta"):
        hl.period_doubling_curve(other, pd)
    # the same model up to round-off is accepted (te 0.1 from 1e-6 m / 1e-5 m)
    same = hl.Model(zeta=0.05, load=SEED.load, stiffness=[0.3], te=[0.1])
    assert len(hl.period_doubling_curve(same, pd, bounds=(0.04, 0.1))) > 5
    with pytest.raises(ValueError, match="parameter must be one of"):
        hl.period_doubling_curve(SEED, pd, parameter="te[00]")
