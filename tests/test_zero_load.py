"""Gear rattle at idle: without mean load (F = 0) the impacting orbits are isolated and are
traced; the floating motions (a continuum) are reported, never returned as a branch."""
import numpy as np
import pytest

import hypoidlib as hl

RATTLE = hl.Model(zeta=0.05, load=0.0, stiffness=[0.3], te=[1.0])


@pytest.fixture(scope="module")
def rattle():
    return hl.frequency_response(RATTLE, omega=(0.3, 1.2))


def test_rattle_branch_is_made_of_impacting_orbits(rattle):
    assert len(rattle) > 50 and "rattle" in rattle.origin
    touches = (rattle.u_max >= 1.0 - 1e-9) | (rattle.u_min <= -1.0 + 1e-9)
    assert touches.all()  # no floating member of the continuum
    assert set(rattle.regime) <= {"single-sided", "double-sided"}
    assert "double-sided" in set(rattle.regime)
    # Liouville: μ₁μ₂ = exp(−2ζT) at every point (1e-9)
    prod = np.prod(rattle.multipliers, axis=1).real
    np.testing.assert_allclose(prod, np.exp(-2 * 0.05 * 2 * np.pi / rattle.omega), rtol=1e-9)
    # every point closes under an independent integration
    for i in range(0, len(rattle), 25):
        back = hl.flow(RATTLE, rattle.omega[i], rattle.state[i]).state
        assert np.linalg.norm(back - rattle.state[i]) < 1e-8 * max(1, np.abs(rattle.state[i]).max())


def test_stable_rattle_orbits_attract_a_time_integration(rattle):
    # independent of shooting: integrate from a perturbed start; the stroboscopic samples
    # return to the orbit
    idx = np.flatnonzero(rattle.stable)[::60][:4]
    assert len(idx) >= 2
    for i in idx:
        w, s = rattle.omega[i], rattle.state[i]
        tr = hl.time_response(RATTLE, w, state=s + [1e-3, -1e-3], transient=400, periods=2)
        np.testing.assert_allclose(tr.poincare[-1], s, atol=1e-6)


def test_floating_motions_are_refused_with_the_reason():
    with pytest.raises(hl.ShootingError, match="no mean load"):
        hl.frequency_response(hl.Model(zeta=0.05, load=0.0, stiffness=[0.3], te=[0.1]),
                              omega=(0.5, 1.5))


def test_regime_of_names_floating_motions():
    assert hl.regime_of(-0.5, 0.5) == "floating"
    assert hl.regime_of(-0.5) == "single-sided"  # without u_max: drive-side convention
    assert hl.regime_of(-1.5, 0.5) == "double-sided"
    assert hl.regime_of(1.2, 2.0) == "no-impact"
