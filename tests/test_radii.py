"""Time-varying directional radii (a hypoid's moving mesh point; model.kinematics,
notebook 11), each against an independent reference —

* the radii of a contact path: closed forms of simple geometries (1e-15) and the fit's
  harmonics of a synthetic series (1e-12);
* a radius table of constant radii reproduces the workbook's mesh model through the
  time-varying code path: every special point of the seed branch (1e-10);
* the kernel's variational and sensitivity equations against central differences (1e-7);
* Liouville with s(τ): the multipliers' product is exp(−(C̃₀₀⟨s²⟩ + Σ C̃_ii) T) (1e-10);
* a SciPy ``solve_ivp`` integration of Lagrange's equations written here in the body
  angles (SI units, λ(t) = λ̄ s(t), events at δ = ±b) closes the driveline's periodic
  orbit with contact loss (1e-8);
* energy balance over that orbit: the dampers dissipate what the mesh's prescribed
  motions (TE, the moving line of action) and its stiffness variation feed in (1e-9,
  relative), while the λ̇ term a Newtonian form leaves out does a work of a stated share.
"""
import dataclasses

import numpy as np
import pytest

import hypoidlib as hl
from _references import assert_same_special_points, integrate_over_kinks, edges
from hypoidlib.model.kinematics import CONJUGATE_TOL

GS = hl.presets.seed_driveline(time_varying_radii=True)
SM = hl.SystemModel(GS)
FN = GS.mesh_natural_frequency_hz()


def test_radii_of_simple_geometries():
    # a spur pair: the mesh point moves along a fixed line of action tangent to the base
    # circles (radii 0.02 and 0.05 m): λ = the base radii at every sample
    t = np.linspace(0.0, 1.0, 9, endpoint=False)
    r = np.column_stack([0.02 + 0.0 * t, -0.004 + 0.008 * t, np.zeros_like(t)])
    n = np.tile([0.0, 1.0, 0.0], (len(t), 1))
    lp, lg = hl.directional_radii(r, n, (0, 0, 1), (0, 0, -1), (0, 0, 0), (0.07, 0, 0))
    np.testing.assert_allclose(lp, 0.02, rtol=0, atol=1e-15)
    np.testing.assert_allclose(lg, 0.05, rtol=0, atol=1e-15)
    # one member with its axis tilted by γ about the line of action's normal: λ cos γ
    g = 0.3
    lp2, _ = hl.directional_radii(r, n, (np.sin(g), 0, np.cos(g)), (0, 0, -1))
    np.testing.assert_allclose(lp2, 0.02 * np.cos(g), rtol=0, atol=1e-15)


def test_the_fit_recovers_the_harmonics_and_refuses_non_conjugate_radii():
    x = np.arange(40) / 40
    s = 1 + 0.04 * np.cos(2 * np.pi * x + 0.3) + 0.01 * np.cos(4 * np.pi * x - 1.0)
    fit = hl.fit_radii(x, 0.016 * s, 0.052 * s, harmonics=2)
    assert fit.radius_pinion == pytest.approx(0.016, rel=1e-12)
    assert fit.radius_gear == pytest.approx(0.052, rel=1e-12)
    np.testing.assert_allclose(fit.variation, (0.04, 0.01), rtol=0, atol=1e-12)
    np.testing.assert_allclose(fit.phase, (0.3, -1.0), rtol=0, atol=1e-10)
    assert fit.ratio_spread < 1e-15
    # the seed path is conjugate by construction: its radii keep the tooth ratio
    lp, lg = hl.presets.seed_contact_path().radii()
    np.testing.assert_allclose(lg / lp, 42 / 13, rtol=1e-13)
    with pytest.raises(ValueError, match="radius_gear.*differ by up to"):
        hl.fit_radii(x, 0.016 * s, 0.052 * s * (1 + 2 * CONJUGATE_TOL * np.sin(2 * np.pi * x)))
    with pytest.raises(ValueError, match="radius_gear must be 1-D with one radius per position"):
        hl.fit_radii(x, 0.016 * s, 0.052 * s[:-1])
    with pytest.raises(ValueError, match="radius_pinion must be positive"):
        hl.fit_radii(x, -0.016 * s, 0.052 * s)
    with pytest.raises(ValueError, match="line_of_action must be unit vectors"):
        hl.directional_radii(np.zeros((3, 3)), np.ones((3, 3)), (0, 0, 1), (1, 0, 0))
    with pytest.raises(ValueError, match="line_of_action must give one 3-vector or one per sample"):
        hl.directional_radii(np.zeros((3, 3)), np.tile([0, 1.0, 0], (2, 1)), (0, 0, 1),
                             (1, 0, 0))


def test_bad_radius_fields_name_the_part_and_field():
    m = GS.meshes[0]
    with pytest.raises(ValueError, match="mesh 'mesh': radius_variation must have"):
        dataclasses.replace(m, radius_variation=(0.3, 0.3), radius_phase=None)
    with pytest.raises(ValueError, match="mesh 'mesh': radius_phase must have one phase per "
                                         "harmonic of radius_variation"):
        dataclasses.replace(m, radius_variation=(0.04, 0.01), radius_phase=(0.0,))
    with pytest.raises(ValueError, match="radius_variation"):
        dataclasses.replace(m, radius_variation=(float("nan"),), radius_phase=None)
    two = hl.GearSystem.from_pair(hl.presets.seed_hypoid())
    two = dataclasses.replace(two, meshes=(dataclasses.replace(
        two.meshes[0], radius_variation=(0.04,), radius_phase=(0.0,)),))
    from hypoidlib.model.lagrange import equations_of_motion
    with pytest.raises(ValueError, match="radius_variation makes the moment arms vary"):
        equations_of_motion(two).mesh_model()


def test_constant_radii_through_the_radius_path_are_the_mesh_model():
    gp = hl.presets.seed_hypoid()
    two = hl.GearSystem.from_pair(gp)
    table = dataclasses.replace(two.meshes[0], radius_variation=(0.0, 0.0),
                                radius_phase=(0.0, 0.0))
    sm = hl.SystemModel(dataclasses.replace(two, meshes=(table,)))
    assert sm._radius.shape == (2, 2)  # the time-varying code path, with s ≡ 1
    m = gp.model()
    ref, got = (hl.frequency_response(x, (0.3, 2.5)) for x in (m, sm))
    assert len(ref.special_points) >= 8
    assert_same_special_points(ref, got)


@pytest.mark.parametrize("omega", [0.6, 1.2])
def test_variational_and_sensitivity_equations_are_the_derivatives(omega):
    o = hl.periodic_orbit(SM, omega)
    f = SM.flow(omega, o.state0, sensitivity=True)
    n, h = SM.n_states, 1e-6
    J = np.column_stack([(SM.flow(omega, o.state0 + h * e).state
                          - SM.flow(omega, o.state0 - h * e).state) / (2 * h)
                         for e in np.eye(n)])
    scale = np.max(np.abs(f.monodromy))
    assert np.max(np.abs(J - f.monodromy)) < 1e-7 * scale
    dw = (SM.flow(omega + h, o.state0).state - SM.flow(omega - h, o.state0).state) / (2 * h)
    assert np.max(np.abs(dw - f.sensitivity)) < 1e-7 * np.max(np.abs(f.sensitivity))
    fl = SM.flow(omega, o.state0, sensitivity=True, sensitivity_to="load")
    dF = (SM.replace(load=SM.load + h).flow(omega, o.state0).state
          - SM.replace(load=SM.load - h).flow(omega, o.state0).state) / (2 * h)
    assert np.max(np.abs(dF - fl.sensitivity)) < 1e-7 * np.max(np.abs(fl.sensitivity))


def test_liouville_with_time_varying_radii():
    C = SM.reduced.damping
    beta = np.array(GS.meshes[0].radius_variation)
    mean = -(C[0, 0] * (1 + 0.5 * np.sum(beta ** 2)) + np.trace(C[1:, 1:]))
    assert SM.trace == pytest.approx(mean, rel=1e-14)
    for w in (0.6, 1.2, 2.0):
        o = hl.periodic_orbit(SM, w)
        assert abs(np.prod(o.multipliers).real - np.exp(mean * 2 * np.pi / w)) < 1e-10


def _lagrange_in_angles(system, omega, newtonian=False):
    """Lagrange's equations of the driveline in body angles and SI units, written from the
    parts: I θ̈ = Q − shaft torques ∓ λ(t) F, λ(t) = λ̄ s(t), F = c_m δ̇ + k_m κ(t) b f(δ/b),
    δ = s(t) (λ̄_p θ_p − λ̄_g θ_g) − e(t) and δ̇ its time derivative (``newtonian``: the rate
    without the ṡ term, as a Newtonian derivation along the moving line of action writes
    it).  Two more states integrate the power the dampers dissipate, Σ c_s q̇_s² + c_m δ̇²,
    and the power fed in, k_m b² κ̇ Φ(δ/b) + F ∂δ/∂t|_θ (Φ' = f)."""
    m = system.meshes[0]
    idx = {b.name: i for i, b in enumerate(system.bodies)}
    nb = len(idx)
    inertia = np.array([b.inertia for b in system.bodies])
    Q = np.zeros(nb)
    for t in system.torques:
        Q[idx[t.body]] += t.value
    wm = omega * 2 * np.pi * system.mesh_natural_frequency_hz()

    def series(amp, phase, t):
        amp, phase = np.atleast_1d(amp), np.atleast_1d(phase)
        r = np.arange(1, len(amp) + 1) * wm
        return (np.sum(amp * np.cos(r * t + phase)), np.sum(-amp * r * np.sin(r * t + phase)),
                np.sum(-amp * r * r * np.cos(r * t + phase)))

    b, p, g = m.half_backlash, idx[m.pinion], idx[m.gear]
    lp, lg = m.radius_pinion, m.radius_gear

    def parts(t, y):
        th, om = y[:nb], y[nb:2 * nb]
        s, ds, _ = series(m.radius_variation, m.radius_phase, t)
        s += 1.0
        e, de, _ = series(m.te, m.te_phase, t)
        q, dq = lp * th[p] - lg * th[g], lp * om[p] - lg * om[g]
        d = s * q - e
        dd = s * dq + (0.0 if newtonian else ds * q) - de
        return s, ds, e, de, q, dq, d, dd

    def rhs(t, y):
        th, om = y[:nb], y[nb:2 * nb]
        s, ds, e, de, q, dq, d, dd = parts(t, y)
        x = d / b
        f = x - 1 if x > 1 else (m.coast_ratio * (x + 1) if x < -1 else 0.0)
        phi = 0.5 * (x - 1) ** 2 if x > 1 else (0.5 * m.coast_ratio * (x + 1) ** 2
                                                 if x < -1 else 0.0)
        kappa, dkappa, _ = series(m.stiffness_variation, m.stiffness_phase, t)
        kappa += 1.0
        fm = m.damping * dd + m.mesh_stiffness * kappa * b * f
        torque = Q.copy()
        torque[p] -= s * lp * fm
        torque[g] += s * lg * fm
        dissipated = m.damping * (s * dq + ds * q - de) ** 2  # c_m δ̇², δ̇ the true rate
        for sh in system.shafts:
            a_, c_ = idx[sh.a], idx[sh.b]
            ts = sh.stiffness * (th[a_] - th[c_]) + sh.damping * (om[a_] - om[c_])
            torque[a_] -= ts
            torque[c_] += ts
            dissipated += sh.damping * (om[a_] - om[c_]) ** 2
        fed = m.mesh_stiffness * b * b * dkappa * phi + fm * (ds * q - de)
        return np.concatenate((om, torque / inertia, [dissipated, fed]))
    return rhs, parts, wm


def _one_period(rhs, parts, y, T, b):
    """Over [0, T] from y, stepping over each flank δ = ±b."""
    return integrate_over_kinks(rhs, y, T, [lambda t, y, c=c: parts(t, y)[6] - c * b
                                            for c in (1.0, -1.0)], atol=1e-18)


def test_lagrange_in_body_angles_closes_the_orbit_and_balances_the_energy():
    omega = 1.2  # contact is lost twice a period
    orbit = hl.periodic_orbit(SM, omega)
    assert orbit.u_min < 1 < orbit.u_max
    rhs, parts, wm = _lagrange_in_angles(GS, omega)
    E, L = edges(GS)
    wn = 2 * np.pi * FN
    m = GS.meshes[0]
    nb = E.shape[1]
    pinv = np.linalg.pinv(E)

    def to_angles(x):  # at t = 0: q₀ = (δ + e)/s, q̇₀ = (δ̇ + ė − ṡ q₀)/s
        s, ds, e, de = parts(0.0, np.zeros(2 * nb))[:4]
        q, dq = L * x[0::2], wn * L * x[1::2]
        q[0] = (q[0] + e) / s
        dq[0] = (dq[0] + de - ds * q[0]) / s
        return np.concatenate((pinv @ q, pinv @ dq, [0.0, 0.0]))

    def to_state(y, t):
        d, dd = parts(t, y)[6:8]
        q, dq = E @ y[:nb], E @ y[nb:2 * nb]
        q[0], dq[0] = d, dd
        x = np.empty(2 * len(L))
        x[0::2], x[1::2] = q / L, dq / (wn * L)
        return x

    T = 2 * np.pi / wm
    y, crossings = _one_period(rhs, parts, to_angles(orbit.state0), T, m.half_backlash)
    assert crossings == 2
    np.testing.assert_allclose(to_state(y, T), orbit.state0, rtol=0, atol=1e-8)
    dissipated, fed = y[-2], y[-1]
    assert dissipated > 0
    assert abs(dissipated - fed) < 1e-9 * dissipated
    # the λ̇ term: the work of c_m δ̇ ṡ q₀, which a Newtonian form leaves out of the
    # damping force, is this share of the dissipated energy (docs/validation.md §10.2)
    rhs_n, _, _ = _lagrange_in_angles(GS, omega, newtonian=True)

    def missing(t, y):
        s, ds, e, de, q, dq, d, dd = parts(t, y)
        return np.concatenate((rhs(t, y)[:-2], [m.damping * dd * ds * q, 0.0]))
    yw, _ = _one_period(missing, parts, to_angles(orbit.state0), T, m.half_backlash)
    share = abs(yw[-2]) / dissipated
    assert 1e-3 < share < 1.0, share


@pytest.mark.parametrize("harmonic, omega", [(1, 2.4), (5, 2.0), (10, 2.5)])
def test_the_step_policy_resolves_fast_radius_terms(harmonic, omega):
    # β_r = 0.45 in harmonic r: the radius terms reach β (rΩ)², far beyond the mesh's own
    # frequency; the default grid stays within 1e-8 of a grid four times finer
    beta = (0.0,) * (harmonic - 1) + (0.45,)
    m = dataclasses.replace(GS.meshes[0], radius_variation=beta, radius_phase=None)
    sm = hl.SystemModel(dataclasses.replace(GS, meshes=(m,)))
    n, s0 = sm.steps(omega), sm.default_start()
    a = sm.flow(omega, s0, periods=4, variational=True)
    b = sm.flow(omega, s0, periods=4, variational=True, steps_per_period=4 * n)
    assert np.max(np.abs(a.state - b.state)) < 1e-8
    assert np.max(np.abs(a.monodromy - b.monodromy)) < 1e-8 * np.max(np.abs(b.monodromy))


def test_bad_contact_paths_and_fits_are_refused():
    x = np.r_[np.linspace(0, 0.45, 20), 0.95]  # a gap of half the cycle
    s = 1 + 0.04 * np.cos(2 * np.pi * x) + 1e-3 * np.cos(37 * x)
    with pytest.raises(ValueError, match="harmonics = 8: the positions cannot resolve"):
        hl.fit_radii(x, 0.016 * s, 0.052 * s, harmonics=8)
    xs = np.arange(40) / 40
    with pytest.raises(ValueError, match="position must be a 1-D sequence"):
        hl.fit_radii(np.c_[xs, xs], np.r_[xs, xs] + 1, np.r_[xs, xs] + 1)
    with pytest.raises(ValueError, match="position must be a 1-D sequence"):
        hl.fit_radii([], [], [])
    with pytest.raises(ValueError, match="mesh_point must hold at least one sample"):
        hl.directional_radii(np.zeros((0, 3)), np.zeros((0, 3)), (0, 0, 1), (1, 0, 0))
    for bad in (3, 2.5, True, "8", None):
        with pytest.raises(ValueError, match="samples .per mesh cycle"):
            hl.presets.seed_contact_path(bad)
    with pytest.raises(ValueError, match="time_varying_radii must be True or False"):
        hl.presets.seed_driveline(time_varying_radii="no")
    with pytest.raises(ValueError, match="radius_variation has 65 harmonics, more than 64"):
        dataclasses.replace(GS.meshes[0], radius_variation=(1e-6,) * 65, radius_phase=None)
    # a 0-d array is one harmonic, like a scalar
    m = dataclasses.replace(GS.meshes[0], radius_variation=np.array(0.04), radius_phase=None)
    assert m.radius_variation == (0.04,) and m.radius_phase == (0.0,)


def test_the_operating_map_with_time_varying_radii():
    # a fold curve of the driveline with the path's radii meets the back flank and lands on
    # the torque bound along the grazing boundary (the landing uses the parameter's axis in
    # z = (6 states, Ω, p)); at the corner the orbit closes and its u_min is −1 (1e-9)
    om = hl.operating_map(GS, omega=(0.95, 1.2), torque=(30.0, 70.0), probes=2,
                          subharmonics=False, regions=0)
    corners = [(c, p) for c in om.curves for p in c.corners()]
    assert corners and all("u_min=-1" in p.note for _, p in corners)
    for c, p in corners:
        k = c.index_of(p)
        f = SM.replace(load=float(c.values[k])).flow(float(c.omega[k]), c.state[k])
        assert abs(f.u_min + 1.0) < 1e-9 and np.max(np.abs(f.state - c.state[k])) < 1e-9
    for c in om.of("fold"):
        assert c.values.min() == pytest.approx(om.bounds[0], rel=1e-12)
        assert c.values.max() == pytest.approx(om.bounds[1], rel=1e-12)
