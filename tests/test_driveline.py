"""The nonlinear model of a gear system of several degrees of freedom (``hl.SystemModel``,
engine.coupled): its reduced equations, its period map and the continuation on it, each
against an independent reference —

* the two-body system is the workbook's mesh model: the same period map (1e-12) and the same
  special points of the seed branch (folds, period doublings, grazings 1e-10 in Ω; peaks
  1e-10 in u_max);
* the reduced equations' engaged modes are the Lagrange equations' (1e-10);
* a SciPy ``solve_ivp`` integration of the driveline written here in the body angles
  (SI units, events at δ = ±b) closes the model's periodic orbit (1e-8);
* Liouville: the product of the n multipliers is exp(−tr C̃ T) (1e-10);
* the Neimark–Sacker points in continuous contact are the edges of the combination
  resonance's instability tongue from Hill's method, computed here (1e-8);
* stiff shafts: the driveline's special points converge to those of the lumped pair
  (I₁ on the pinion, I₄ on the gear), the gap shrinking at least fivefold per decade.
"""
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import hypoidlib as hl
from _references import assert_same_special_points, integrate_over_kinks, edges

GS = hl.presets.seed_driveline()
DL = hl.SystemModel(GS)
FN = GS.mesh_natural_frequency_hz()


def test_the_two_body_system_is_the_mesh_model():
    gp = hl.presets.seed_hypoid()
    m, sm = gp.model(), hl.SystemModel(hl.GearSystem.from_pair(gp))
    assert sm.n_states == 2 and sm.zeta == pytest.approx(m.zeta, rel=1e-14)
    assert sm.load == pytest.approx(m.load, rel=1e-13)
    for w in (0.5, 0.88, 1.2, 2.0):
        o = hl.periodic_orbit(m, w)
        a = hl.flow(m, w, o.state0, variational=True, sensitivity=True)
        b = sm.flow(w, o.state0, variational=True, sensitivity=True)
        for x, y in ((a.state, b.state), (a.monodromy, b.monodromy),
                     (a.sensitivity, b.sensitivity), (a.u_max, b.u_max), (a.u_min, b.u_min)):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
    ref, got = (hl.frequency_response(x, (0.3, 2.5)) for x in (m, sm))
    assert_same_special_points(ref, got)


def test_reduced_modes_are_the_lagrange_modes():
    red = DL.reduced
    nq = len(red.coordinates)
    k = red.stiffness + np.outer(red.mesh_column, np.eye(nq)[0])
    f = np.sort(np.sqrt(np.linalg.eigvals(k).real)) * red.omega_n / (2 * np.pi)
    np.testing.assert_allclose(f, GS.modes().frequencies_hz, rtol=1e-10)
    # the static state carries the mean mesh force: u = 1 + F, F = F̄/(k_m b)
    m = GS.meshes[0]
    assert DL.default_start()[0] == pytest.approx(
        1 + GS.mean_mesh_forces()[0] / (m.mesh_stiffness * m.half_backlash), rel=1e-12)


def _angles_rhs(system, omega):
    """The driveline in body angles and SI units, written from the parts: I θ̈ = Q − shaft
    torques − λ F_m, F_m = c_m δ̇ + k_m κ(t) b f(δ/b), δ = λ_p θ_p − λ_g θ_g − e(t)."""
    m = system.meshes[0]
    idx = {b.name: i for i, b in enumerate(system.bodies)}
    inertia = np.array([b.inertia for b in system.bodies])
    Q = np.zeros(len(inertia))
    for t in system.torques:
        Q[idx[t.body]] += t.value
    wm = omega * 2 * np.pi * system.mesh_natural_frequency_hz()  # mesh frequency [rad/s]
    alpha, te = np.atleast_1d(m.stiffness_variation), np.atleast_1d(m.te)
    phi = np.zeros_like(alpha) if m.stiffness_phase is None else np.array(m.stiffness_phase)
    psi = np.zeros_like(te) if m.te_phase is None else np.array(m.te_phase)
    r = np.arange(1, len(te) + 1)
    b, p, g = m.half_backlash, idx[m.pinion], idx[m.gear]

    def te_of(t):
        return (np.sum(te * np.cos(r * wm * t + psi)),
                np.sum(-te * r * wm * np.sin(r * wm * t + psi)))

    def delta(t, y):
        n = len(inertia)
        e, de = te_of(t)
        return (m.radius_pinion * y[p] - m.radius_gear * y[g] - e,
                m.radius_pinion * y[n + p] - m.radius_gear * y[n + g] - de)

    def rhs(t, y):
        n = len(inertia)
        th, om = y[:n], y[n:]
        d, dd = delta(t, y)
        x = d / b
        f = x - 1 if x > 1 else (m.coast_ratio * (x + 1) if x < -1 else 0.0)
        kappa = 1 + np.sum(alpha * np.cos(np.arange(1, len(alpha) + 1) * wm * t + phi))
        fm = m.damping * dd + m.mesh_stiffness * kappa * b * f
        torque = Q.copy()
        torque[p] -= m.radius_pinion * fm
        torque[g] += m.radius_gear * fm
        for s in system.shafts:
            a_, c_ = idx[s.a], idx[s.b]
            ts = s.stiffness * (th[a_] - th[c_]) + s.damping * (om[a_] - om[c_])
            torque[a_] -= ts
            torque[c_] += ts
        return np.concatenate((om, torque / inertia))
    return rhs, delta, wm


def test_an_independent_integration_closes_the_orbit():
    # Ω = 1.2: the orbit loses contact twice a period (two located events)
    omega = 1.2
    orbit = hl.periodic_orbit(DL, omega)
    assert orbit.u_min < 1 < orbit.u_max
    rhs, delta, wm = _angles_rhs(GS, omega)
    E, L = edges(GS)
    wn = 2 * np.pi * FN
    m = GS.meshes[0]

    def to_angles(x, t):
        q, dq = L * x[0::2], wn * L * x[1::2]
        e = np.sum(np.atleast_1d(m.te) * np.cos(np.arange(1, len(m.te) + 1) * wm * t))
        de = np.sum(-np.atleast_1d(m.te) * np.arange(1, len(m.te) + 1) * wm
                    * np.sin(np.arange(1, len(m.te) + 1) * wm * t))
        q[0] += e
        dq[0] += de
        pinv = np.linalg.pinv(E)
        return np.concatenate((pinv @ q, pinv @ dq))

    def to_state(y, t):
        n = E.shape[1]
        d, dd = delta(t, y)
        q, dq = E @ y[:n], E @ y[n:]
        q[0], dq[0] = d, dd
        x = np.empty(2 * len(L))
        x[0::2], x[1::2] = q / L, dq / (wn * L)
        return x

    T = 2 * np.pi / wm
    y, crossings = integrate_over_kinks(
        rhs, to_angles(orbit.state0, 0.0), T,
        [lambda t, y, c=c: delta(t, y)[0] - c * m.half_backlash for c in (1.0, -1.0)],
        atol=1e-16)
    assert crossings == 2
    np.testing.assert_allclose(to_state(y, T), orbit.state0, rtol=0, atol=1e-8)


def test_liouville_along_the_driveline_branch():
    br = hl.frequency_response(DL, (1.0, 1.6))
    for w, mu in zip(br.omega[::10], br.multipliers[::10]):
        T = 2 * np.pi / w
        assert abs(np.prod(mu).real - np.exp(DL.trace * T)) < 1e-10
    assert br.multipliers.shape[1] == 6


def _hill_growth(model, omega, harmonics=16):
    """The largest real part of the Floquet exponents of the engaged driveline's
    homogeneous equations x'' + C̃x' + (K̃ + a e₀ᵀ κ(τ))x = 0 at Ω, by Hill's method: the
    eigenvalues s of the truncated Hill matrix (blocks A₀ − i m Ω for m = −R … R, coupled
    by the stiffness harmonics), those with |Im s| ≤ Ω/2 (the converged copy)."""
    red = model.reduced
    nq = len(red.coordinates)
    n = 2 * nq
    A0 = np.zeros((n, n))
    A0[:nq, nq:] = np.eye(nq)
    A0[nq:, :nq] = -(red.stiffness + np.outer(red.mesh_column, np.eye(nq)[0]))
    A0[nq:, nq:] = -red.damping
    Bk = np.zeros((n, n))
    Bk[nq:, :nq] = -np.outer(red.mesh_column, np.eye(nq)[0])
    mesh = model.response_mesh
    R = harmonics
    H = np.zeros((n * (2 * R + 1),) * 2, dtype=complex)
    for i, m in enumerate(range(-R, R + 1)):
        H[i * n:(i + 1) * n, i * n:(i + 1) * n] = A0 - 1j * m * omega * np.eye(n)
        for r, (al, ph) in enumerate(zip(mesh.stiffness, mesh.stiffness_phase), start=1):
            for sgn in (1, -1):
                j = i + sgn * r
                if 0 <= j <= 2 * R:
                    H[i * n:(i + 1) * n, j * n:(j + 1) * n] += 0.5 * al * np.exp(
                        -1j * sgn * ph) * Bk
    s = np.linalg.eigvals(H)
    s = s[np.abs(s.imag) <= 0.5 * omega + 1e-9]
    return float(np.max(s.real))


def test_neimark_sacker_points_are_the_hill_tongue_edges():
    # at a heavy load the orbit never leaves drive contact: its variational equation is
    # the engaged system's, whose instability tongue the Hill matrix gives independently
    heavy = DL.replace(load=10.0)
    br = hl.frequency_response(heavy, (1.3, 1.7))
    assert br.u_min.min() > 1
    ns = [p for p in br.special_points if p.kind == "neimark-sacker"]
    assert len(ns) == 2
    for p in ns:
        edge = brentq(lambda w: _hill_growth(heavy, w), p.omega - 0.02, p.omega + 0.02,
                      xtol=1e-13)
        assert abs(edge - p.omega) < 1e-8, (edge, p.omega)
        pair = [m for m in p.multipliers if m.imag > 1e-8 and abs(abs(m) - 1) < 1e-6]
        assert pair and "torus" in p.note
    # between the edges the orbit is unstable through a complex pair (a torus tongue)
    mid = 0.5 * sum(p.omega for p in ns)
    o = hl.periodic_orbit(heavy, mid)
    big = [m for m in o.multipliers if abs(m) > 1]
    assert len(big) == 2 and abs(big[0].imag) > 1e-3 and _hill_growth(heavy, mid) > 0


def _stiffer(system, factor):
    """The system with both shafts ``factor`` times stiffer (each shaft's damping ratio
    kept: c ∝ √k)."""
    return dataclasses.replace(system, shafts=tuple(
        dataclasses.replace(s, stiffness=s.stiffness * factor,
                            damping=s.damping * np.sqrt(factor)) for s in system.shafts))


def test_stiff_shafts_converge_to_the_lumped_pair():
    B = {b.name: b.inertia for b in GS.bodies}
    lumped = hl.GearSystem(
        (hl.Body("pinion", B["pinion"] + B["input"]), hl.Body("gear", B["gear"] + B["output"])),
        (), GS.meshes, (hl.Torque("pinion", GS.torques[0].value),
                        hl.Torque("gear", GS.torques[1].value)))
    m, fl = lumped.mesh_model(), lumped.mesh_natural_frequency_hz()
    ref = hl.frequency_response(m, (0.3, 2.5))

    def first(points, scale, kind, lo, hi, pick):  # of one kind in [lo, hi] Hz
        f = [p.omega * scale for p in points if p.kind == kind]
        f = [x for x in f if lo <= x <= hi]
        return pick(f) if f else None
    # the first period doubling, and the upper fold of the pair near 650 Hz
    cases = [("period-doubling", min, np.inf), ("fold", max, 700.0)]
    refs = [first(ref.special_points, fl, kind, 0.0, top, pick) for kind, pick, top in cases]
    gaps = {kind: [] for kind, _, _ in cases}
    for k, factor in enumerate((10, 100, 1000)):
        w = 0.1 / 5 ** k  # the window shrinks as fast as the claimed convergence
        dl = hl.SystemModel(_stiffer(GS, factor))
        for (kind, pick, _), f_ref in zip(cases, refs):
            lo, hi = f_ref * (1 - w), f_ref * (1 + w)
            br = hl.frequency_response(dl, (lo / FN, hi / FN))
            got = first(br.special_points, FN, kind, lo, hi, pick)
            assert got is not None, (kind, factor)
            gaps[kind].append(abs(got - f_ref))
    for kind, g in gaps.items():
        assert g[0] / g[1] >= 5 and g[1] / g[2] >= 5, (kind, g)


@pytest.mark.parametrize("build, error, match", [
    (lambda: hl.SystemModel("driveline"), TypeError, "GearSystem"),
    (lambda: hl.SystemModel(dataclasses.replace(GS, torques=tuple(
        dataclasses.replace(t, value=-t.value) for t in GS.torques))), ValueError, "torques"),
    (lambda: DL.replace(zeta=0.1), ValueError, "only the load"),
    (lambda: DL.replace(load=-1.0), ValueError, "load"),
    (lambda: DL.flow(1.2, (1.0, 0.0)), ValueError, "state"),
    (lambda: hl.periodic_orbit(DL, 1.2, guess=(1.0, 0.0)), ValueError, "guess"),
])
def test_bad_driveline_inputs(build, error, match):
    with pytest.raises(error, match=match):
        build()


def test_loops_and_several_meshes_are_refused_by_name():
    m = GS.meshes[0]
    second = dataclasses.replace(m, name="second", pinion="input", gear="output")
    with pytest.raises(ValueError, match="meshes: the reduced"):
        hl.SystemModel(dataclasses.replace(GS, meshes=(m, second)))


def test_the_unbounded_band_is_the_engaged_systems_tongues():
    # κ_c = 1: a response large against the backlash sees the engaged linear system, whose
    # instability tongues (parametric at 2ω₁, 2ω₃ and the combination ω₁ + ω₃) are the
    # band; in contact the branch's period doublings and Neimark–Sacker points are their
    # edges (the same variational equation)
    band = hl.unbounded_band(DL, (0.3, 2.5))
    br = hl.frequency_response(DL.replace(load=10.0), (0.3, 2.5))
    edges = sorted(p.omega for p in br.special_points
                   if p.kind in ("period-doubling", "neimark-sacker"))
    np.testing.assert_allclose(band.edges, edges, rtol=0, atol=1e-9)
    assert band.locked == (2, 0, 2)  # −1, a complex pair, −1
    for (a, b), w in zip(band.intervals, band.peak_omega):
        assert a < w < b and _hill_growth(DL, w) > 0 > _hill_growth(DL, a - 1e-4)


def test_what_the_motion_settles_on_between_the_neimark_sacker_points():
    from hypoidlib.analysis.motion import classify_motion
    ns = [p for p in hl.frequency_response(DL, (1.3, 1.7)).special_points
          if p.kind == "neimark-sacker"]

    def kicked(w):
        o = hl.periodic_orbit(DL, w)
        assert not o.stable
        mu, vec = np.linalg.eig(o.monodromy)
        v = np.real(vec[:, np.argmax(np.abs(mu))])
        return o.state0 + 0.05 * v / np.linalg.norm(v)
    # near the upper edge: a small torus, its rotation number that of the critical pair
    w = ns[1].omega - 0.003
    m = classify_motion(DL, w, kicked(w))
    assert m.kind == "quasi-periodic" and m.period == 0
    theta = abs(np.angle([mu for mu in ns[1].multipliers if mu.imag > 0][0]))
    assert abs(m.rotation - theta / (2 * np.pi)) < 3e-3
    assert abs(m.lyapunov[0]) <= max(2 * m.error, 0.1 * abs(m.lyapunov[1]))
    assert m.lyapunov[1] < 0 and m.line_power > 0.99
    # inside: locked on the torus at 1:5, a stable period-5 orbit (Newton confirms)
    m = classify_motion(DL, 1.45, kicked(1.45))
    assert (m.kind, m.period) == ("periodic", 5)
    o5 = hl.periodic_orbit(DL, 1.45, period=5, guess=m.samples[-1])
    assert o5.stable and np.max(np.abs(o5.state0 - m.samples[-1])) < 1e-5
    # a slowly contracting run from the static state (settling runs of 400 periods) is the
    # period-5 orbit Newton finds, not a torus (both exponents negative)
    m = classify_motion(DL, 1.5, DL.default_start(), settle=400)
    assert (m.kind, m.period) == ("periodic", 5)
    # near the lower edge the run leaves the orbit and grows without bound (the band)
    assert classify_motion(DL, 1.415, kicked(1.415)).kind == "unbounded"
    assert hl.unbounded_band(DL, (1.3, 1.7)).contains(1.415)


def test_response_diagram_of_the_driveline_classifies_the_tongue():
    d = hl.response_diagram(DL, (1.3, 1.7), max_period=2, progress=False,
                            probe_frequencies=21)
    kinds = [p.kind for p in d.special_points]
    assert kinds.count("neimark-sacker") == 2
    lo, hi = sorted(p.omega for p in d.special_points if p.kind == "neimark-sacker")
    verdicts = {p.verdict for p in d.nonperiodic}
    assert "quasi-periodic" in verdicts and 5 in {p.period for p in d.nonperiodic}
    assert all(lo < p.omega < hi for p in d.nonperiodic)  # only where nothing is stable
    assert d.unbounded_intervals() == [(lo, hi)] or np.allclose(d.unbounded_intervals(),
                                                                [(lo, hi)], atol=1e-9)
    text = d.summary()
    assert "quasi-periodic" in text and "period 5" in text and "neimark-sacker" in text


def test_orbit_loads_balance_the_applied_torques():
    # over a periodic orbit every body's mean acceleration is zero, so the mean input-shaft
    # torque is T₁, the mean mesh force T₁/λ_p and the mean output-shaft torque T₄.  The
    # means are over the grid points: 1e-10 in contact (found 8e-12); with contact loss
    # (Ω = 1.2) the mesh force has kinks and its grid mean is good to 1e-4 (found 1.4e-5),
    # the smoother shaft torques to 1e-8 (found 5e-9)
    t1, t4 = GS.torques[0].value, -GS.torques[1].value
    m = GS.meshes[0]
    for w, tol_shaft, tol_mesh in ((0.2, 1e-10, 1e-10), (0.9, 1e-10, 1e-10),
                                   (1.2, 1e-8, 1e-4)):
        o = hl.periodic_orbit(DL, w)
        L = DL.loads(w, o.state0)
        assert L.shaft_torque_nm["input shaft"][2] == pytest.approx(t1, rel=tol_shaft)
        assert L.shaft_torque_nm["output shaft"][2] == pytest.approx(t4, rel=tol_shaft)
        assert L.mesh_force_n[2] == pytest.approx(t1 / m.radius_pinion, rel=tol_mesh)
        assert L.dynamic_factor == pytest.approx(L.mesh_force_n[0] / (t1 / m.radius_pinion),
                                                 rel=1e-12)
        assert L.dte_pp_um == pytest.approx(1e6 * m.half_backlash * (o.u_max - o.u_min),
                                            rel=1e-9)


def test_curves_of_the_driveline():
    # in contact the period doubling at 2ω₁ is the linear system's: its curve in the load
    # is vertical, Ω = the tongue edge at every load (1e-10)
    br = hl.frequency_response(DL, (0.5, 0.7))
    pd = [p for p in br.special_points if p.kind == "period-doubling"][0]
    c = hl.period_doubling_curve(DL, pd, bounds=(0.5, 3.0))
    assert c.values.min() <= 0.5 + 1e-9 and c.values.max() >= 3.0 - 1e-9
    assert np.ptp(c.omega) < 1e-10
    # a system's curves move the load only; the message says so (not the mesh model's axes)
    for name in ("input shaft", "zeta"):
        with pytest.raises(ValueError, match="only Ω and the common load"):
            hl.period_doubling_curve(DL, pd, parameter=name, bounds=(0.5, 3.0))


def _with_law(system, law):
    m = system.meshes[0]
    return dataclasses.replace(system, meshes=(dataclasses.replace(m, contact=law),))


PAIR = hl.GearSystem.from_pair(hl.presets.seed_hypoid())


def test_power_law_orbit_against_solve_ivp():
    # the seed pair with a Hertzian-type law g(d) = d^1.5 (SI: F = k_m b (δ/b − 1)^1.5):
    # written here as u'' + 2ζu' + k(τ) f(u) = F − ε''(τ) and integrated by DOP853 with
    # events at u = ±1, the model's periodic orbit closes: in contact (Ω = 0.6) to 1e-8
    # (found 8e-12).  With contact loss (Ω = 1.2) g'' is infinite at contact, so the
    # fixed-grid RK6 loses order on the steps after each contact event: the default grid
    # closes to 1e-6 (found 2e-8), four times the grid to 1e-8 (found 5e-10)
    sm = hl.SystemModel(_with_law(PAIR, hl.ContactLaw.power(1.5)))
    assert sm.default_start()[0] == pytest.approx(1 + sm.load ** (1 / 1.5), rel=1e-14)
    m = hl.presets.seed_hypoid().model()
    for omega, grid, tol in ((0.6, 1, 1e-8), (1.2, 1, 1e-6), (1.2, 4, 1e-8)):
        o = hl.periodic_orbit(sm, omega, steps_per_period=grid * sm.steps(omega))

        def rhs(t, y):
            th = omega * t
            k = 1 + sum(a * np.cos(r * th + p) for r, (a, p) in
                        enumerate(zip(m.stiffness, m.stiffness_phase), start=1))
            med = sum(e * (r * omega) ** 2 * np.cos(r * th + p) for r, (e, p) in
                      enumerate(zip(m.te, m.te_phase), start=1))
            u = y[0]
            f = (u - 1) ** 1.5 if u > 1 else (-(-u - 1) ** 1.5 if u < -1 else 0.0)
            return [y[1], m.load + med - 2 * m.zeta * y[1] - k * f]

        y, crossings = integrate_over_kinks(rhs, o.state0.copy(), 2 * np.pi / omega,
                                            [lambda t, y, c=c: y[0] - c for c in (1.0, -1.0)])
        assert crossings == (0 if omega == 0.6 else 2)
        np.testing.assert_allclose(y, o.state0, rtol=0, atol=tol)


def test_a_linear_table_is_the_linear_law_and_a_fine_table_the_power_law():
    m = PAIR.meshes[0]
    b, km = m.half_backlash, m.mesh_stiffness
    d = np.linspace(0.0, 10 * b, 11)
    lin = hl.SystemModel(_with_law(PAIR, hl.ContactLaw.table(d, km * d)))
    ref = hl.SystemModel(PAIR)
    o = hl.periodic_orbit(ref, 1.2)
    a, c = ref.flow(1.2, o.state0, variational=True), lin.flow(1.2, o.state0, variational=True)
    # the cubic Hermite interpolant of a straight line is that line (1e-12)
    np.testing.assert_allclose(c.state, a.state, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.monodromy, a.monodromy, rtol=0, atol=1e-12)
    # a table of d^1.5 on 401 points up to 20 b: the orbit within the interpolation error
    # (1e-4; found 4e-5)
    d = np.linspace(0.0, 20 * b, 401)
    tab = hl.SystemModel(_with_law(PAIR, hl.ContactLaw.table(d, km * b * (d / b) ** 1.5)))
    pw = hl.SystemModel(_with_law(PAIR, hl.ContactLaw.power(1.5)))
    o1, o2 = hl.periodic_orbit(tab, 1.2), hl.periodic_orbit(pw, 1.2)
    assert np.max(np.abs(o1.state0 - o2.state0)) < 1e-4


def test_bad_contact_laws():
    for build, match in (
            (lambda: hl.ContactLaw.power(0.5), "exponent"),
            (lambda: hl.ContactLaw.table([0, 1e-5], [0, 1.0]), "3 to"),
            (lambda: hl.ContactLaw.table([0, 2e-5, 1e-5], [0, 1.0, 2.0]), "increase"),
            (lambda: hl.ContactLaw.table([1e-6, 2e-5, 3e-5], [0, 1.0, 2.0]), "starts at"),
            (lambda: hl.ContactLaw.table([0, 1e-5, 2e-5], [0, 2.0, 1.0]), "force_n"),
            (lambda: hl.ContactLaw("cubic"), "kind"),
            (lambda: dataclasses.replace(PAIR.meshes[0], contact="hertz"), "ContactLaw")):
        with pytest.raises(ValueError, match=match):
            build()
    hertz = hl.SystemModel(_with_law(GS, hl.ContactLaw.power(1.5)))
    with pytest.raises(ValueError, match="contact law"):
        hl.unbounded_band(hertz)


def _with_shafts(system, **changes):
    return dataclasses.replace(system, shafts=tuple(dataclasses.replace(s, **changes)
                                                    for s in system.shafts))


def test_heavy_shaft_damping_is_resolved_by_the_step_policy():
    # the step policy resolves the engaged Jacobian's spectral radius, damping included:
    # with c = 500 N m s/rad (a damping rate ~90 ω_n) the default grid gives what a grid
    # of 20 000 steps gives (1e-10); it gave a wrong state before
    heavy = hl.SystemModel(_with_shafts(GS, damping=500.0))
    s0 = heavy.default_start()
    a = heavy.flow(0.8, s0, periods=5)
    b = heavy.flow(0.8, s0, periods=5, steps_per_period=20_000)
    assert heavy.omega_max > 50
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-10)


def test_what_classify_motion_and_loads_refuse():
    from hypoidlib.analysis.motion import classify_motion
    s0 = DL.default_start()
    for kwargs, match in ((dict(escape=0), "escape"), (dict(max_settle=0), "max_settle"),
                          (dict(record=1), "record"), (dict(periods=-10), "periods"),
                          (dict(settle=0), "settle"), (dict(settle=10 ** 7), "settle")):
        with pytest.raises(ValueError, match=match):
            classify_motion(DL, 0.8, s0, **kwargs)
    with pytest.raises(ValueError, match="omega"):
        classify_motion(DL, 0.0, s0)
    with pytest.raises(ValueError, match="state"):
        classify_motion(DL, 0.8, s0[:2])
    for call, match in ((lambda: DL.loads(0.8, [1.0, 0.0]), "state"),
                        (lambda: DL.loads(0.0, s0), "omega"),
                        (lambda: DL.loads(0.8, s0, period=0), "period"),
                        (lambda: DL.engaged_monodromy(np.inf), "omega"),
                        (lambda: hl.SystemModel(_with_shafts(GS, stiffness=1e12)).steps(1.0),
                         "steps per period"),
                        (lambda: hl.SystemModel(_with_shafts(GS, stiffness=1e-3)).default_start(),
                         "too soft"),
                        (lambda: hl.SystemModel(dataclasses.replace(GS, torques=())), "unloaded")):
        with pytest.raises(ValueError, match=match):
            call()
    assert np.isnan(DL.replace(load=0.0).loads(0.8, s0).dynamic_factor)  # no mean force
    band = hl.unbounded_band(DL, (1.3, 1.7))
    assert "κ_c = 1" in repr(band) and "complex pair" in band.summary()
    assert band.growth(band.peak_omega[0]) == pytest.approx(band.peak_growth[0], rel=1e-9)


def test_the_studies_take_the_system_not_its_model():
    # the explorer and a study move the parts' fields (SI units): they take the GearSystem
    with pytest.raises(ValueError, match="give its GearSystem"):
        hl.explore(DL)
    with pytest.raises(ValueError, match="give the GearSystem itself"):
        hl.tolerance_study(DL, vary={"te": ("normal", 1e-6, 1e-7)})


def test_the_generic_layers_use_the_systems_own_grid():
    # steps_for defers to SystemModel.steps (its fastest mode resolved), so the mesh force
    # of an orbit read by the generic layers (special points, readings) is the one loads()
    # integrates on the system's grid (1e-12; on the mesh model's coarser grid they differed)
    from hypoidlib.analysis.branch import orbit_mesh_force
    from hypoidlib.engine.integrator import steps_for
    assert steps_for(DL, 1.0) == DL.steps(1.0) > hl.default_steps(1.0)
    m = GS.meshes[0]
    o = hl.periodic_orbit(DL, 0.9)
    hi, lo = orbit_mesh_force(DL, 0.9, o.state0, 1)
    ref = DL.loads(0.9, o.state0).mesh_force_n
    scale = m.mesh_stiffness * m.half_backlash
    assert abs(hi * scale - ref[0]) < 1e-12 * ref[0] and abs(lo * scale - ref[1]) < 1e-12 * ref[0]


def test_the_two_body_fold_curve_through_its_corner_is_the_mesh_models():
    # the coupled kernel follows u's extrema itself (corners.Setup.free_extremum): the
    # seed pair at F = 0.05, ε = 0.1 from parts has the mesh model's upper fold curve
    # through its grazing corner (docs/validation.md §6.11): the corner to 1e-12, every
    # curve point to 1e-8 (the generic bordered Newton against the compiled corrector)
    gp = hl.presets.seed_hypoid()
    gp = dataclasses.replace(gp, te=[0.05 * gp.backlash],
                             torque_pinion=float(gp.torque_from_load(0.05)))
    m, sm = gp.model(), hl.SystemModel(hl.GearSystem.from_pair(gp))
    curves = []
    for x in (m, sm):
        fold = max(hl.frequency_response(x, omega=(0.3, 1.2)).folds(), key=lambda p: p.omega)
        curves.append(hl.fold_curve(x, fold, bounds=(0.02, 0.3), omega=(0.3, 2.5)))
    ref, got = curves
    (a,), (b,) = ref.corners(), got.corners()
    assert "u=1 (a local maximum)" in b.note and "continued" in b.note
    assert abs(a.omega - b.omega) < 1e-12 and abs(a.value - b.value) < 1e-12
    assert len(ref) == len(got)
    assert np.max(np.abs(ref.omega - got.omega)) < 1e-8
    assert np.max(np.abs(ref.values - got.values)) < 1e-8


def test_the_driveline_fold_curve_passes_its_back_flank_corner():
    # the primary resonance's fold pair of the driveline, continued in the load: one curve
    # through a cusp, which meets the back flank (u_min = −1) at F ≈ 2.52 and goes on.
    # At the corner an independent SciPy integration in the body angles (events at
    # δ = ±b) closes the orbit and its lowest deflection is −b (1e-8); points on both
    # sides are folds of the one-parameter response at their own load (1e-8)
    f = [p for p in hl.frequency_response(DL, (1.0, 1.2)).special_points
         if p.kind == "fold"][0]
    c = hl.fold_curve(DL, f, bounds=(0.5, 3.0))
    (corner,) = c.corners()
    assert "u_min=-1" in corner.note and "continued" in corner.note
    assert len(c.cusps()) == 1
    k = c.index_of(corner)
    s, w, F = c.state[k], c.omega[k], c.values[k]
    gs = GS if F == DL.load else dataclasses.replace(GS, torques=tuple(
        dataclasses.replace(t, value=t.value * F / DL.load) for t in GS.torques))
    rhs, delta, wm = _angles_rhs(gs, w)
    E, L = edges(gs)
    wn = 2 * np.pi * FN
    m = gs.meshes[0]
    pinv = np.linalg.pinv(E)
    q, dq = L * s[0::2], wn * L * s[1::2]
    q[0] += np.sum(np.atleast_1d(m.te))  # δ + e at t = 0 (the TE's phases are 0)
    lows = []

    def low(t, y):  # δ' = 0: an extremum of the deflection
        return delta(t, y)[1]
    y, _ = integrate_over_kinks(
        lambda t, y: rhs(t, y), np.concatenate((pinv @ q, pinv @ dq)), 2 * np.pi / wm,
        [lambda t, y, c=c: delta(t, y)[0] - c * m.half_backlash for c in (1.0, -1.0)],
        atol=1e-16, extrema=lambda t, y: lows.append(delta(t, y)[0]), turning=low)
    n = E.shape[1]
    back = np.empty_like(s)
    back[0::2], back[1::2] = (E @ y[:n]) / L, (E @ y[n:]) / (wn * L)
    back[0] -= np.sum(np.atleast_1d(m.te)) / L[0]
    np.testing.assert_allclose(back, s, rtol=0, atol=1e-8)
    assert abs(min(lows) / m.half_backlash + 1.0) < 1e-8
    for i in (k - 3, k + 3):
        model = DL.replace(load=float(c.values[i]))
        b = hl.frequency_response(model, (1.0, 1.2))
        assert min(abs(p.omega - c.omega[i]) for p in b.special_points
                   if p.kind == "fold") < 1e-8


def test_the_driveline_operating_map():
    # the load × speed map of the driveline's primary resonance: the fold curve with its
    # cusp and back-flank corner, the contact-loss (u_min = 1) and back-flank (u_min = −1)
    # grazing curves; checked against one-parameter responses at loads either side of
    # the cusp (two folds above, none below) and of the contact-loss curve's lowest load
    # (contact lost on the stable orbits above, never below)
    om = hl.operating_map(DL, omega=(0.9, 1.3), load=(0.5, 3.0), probes=2,
                          subharmonics=False, regions=0)
    kinds = sorted((c.kind, c.boundary) for c in om.curves)
    assert kinds == [("fold", ""), ("grazing", "u_min=-1"), ("grazing", "u_min=1")], kinds
    ((w_cusp, f_cusp),) = om.cusps()
    assert (w_cusp, f_cusp) == pytest.approx((1.1161887, 0.8531877), abs=1e-6)

    def folds(F):
        return [p for p in hl.frequency_response(DL.replace(load=F), (0.9, 1.3)).special_points
                if p.kind == "fold"]
    assert len(folds(f_cusp + 0.01)) == 2 and len(folds(f_cusp - 0.01)) == 0
    loss = [c for c in om.curves if c.boundary == "u_min=1"][0]
    low = float(loss.values.min())
    for F, lost in ((low - 0.01, False), (low + 0.01, True)):
        br = hl.frequency_response(DL.replace(load=F), (0.9, 1.3))
        assert bool(np.any(br.u_min[br.stable] < 1.0)) == lost, F


def test_the_driveline_map_in_engineering_units():
    # a GearSystem's map over its first torque T₁ [N m] is the SystemModel's over the load
    # F = T₁ F₁/T₁⁰ (the same curves; the cusp to 1e-9), plotted in N m and rpm
    from hypoidlib.studies.units import SystemUnits
    units = SystemUnits(GS)
    t_lo, t_hi = (float(units.torque_from_load(F)) for F in (0.5, 3.0))
    om = hl.operating_map(GS, omega=(0.9, 1.3), torque=(t_lo, t_hi), probes=2,
                          subharmonics=False, regions=0)
    assert om.bounds == pytest.approx((0.5, 3.0), rel=1e-12)
    ((w, F),) = om.cusps()
    assert (w, F) == pytest.approx((1.1161887, 0.8531877), abs=1e-6)
    assert float(units.torque_from_load(F)) == pytest.approx(F / DL.load * 50.0, rel=1e-12)
    assert "torque on 'input'" in om.summary() and "11972 rpm" in om.summary()
    ax = om.plot(x="rpm")
    assert ax.get_ylabel() == "torque on 'input' [N m]" and "rpm" in ax.get_xlabel()
    ax = om.plot(x="hz")  # the mesh frequency: Ω f_n
    assert ax.get_xlim()[0] == pytest.approx(0.9 * FN, rel=1e-6) and "Hz" in ax.get_xlabel()
    with pytest.raises(ValueError, match="torque= needs a GearPair or a GearSystem"):
        hl.operating_map(DL, omega=(0.9, 1.3), torque=(20.0, 100.0))
