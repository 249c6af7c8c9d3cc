"""Gear systems from parts (model.system) and their Lagrange equations (model.lagrange):
the two-body system is the workbook's single-mesh model, the driveline's modes are those of
an independent eigen-solve of the equations written by hand, the energy balance holds, stiff
shafts lump the inertias, and bad parts are refused by name."""
import math

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

import hypoidlib as hl
from hypoidlib.model.lagrange import dead_zone_potential
from hypoidlib.model.presets import DRIVELINE

GP = hl.presets.seed_hypoid()
FN = GP.natural_frequency_hz


@pytest.mark.parametrize("pair", [GP, hl.presets.seed_hypoid(20.0),
                                  hl.presets.kahraman_singh_1991()])
def test_the_two_body_system_is_the_single_mesh_model(pair):
    # Lagrange's equations of pinion and gear, with the rigid rotation eliminated, give
    # m_eq, F_eq and so the nondimensional model that GearPair builds by its own formulas
    system = hl.GearSystem.from_pair(pair)
    m, ref = system.mesh_model(), pair.model()
    assert m.zeta == pytest.approx(ref.zeta, rel=1e-12)
    assert m.load == pytest.approx(ref.load, rel=1e-12)
    assert m.te == pytest.approx(ref.te, rel=1e-12) and m.stiffness == ref.stiffness
    assert m.coast_ratio == ref.coast_ratio
    m_eq, f_eq, _ = system.equations().mesh_equation()
    assert float(m_eq.subs(system.equations().values)) == pytest.approx(
        pair.equivalent_mass, rel=1e-12)
    # its one torsional mode is the mesh natural frequency
    f, = system.modes().frequencies_hz
    assert f == pytest.approx(pair.natural_frequency_hz, rel=1e-12)


def _driveline_matrices(d):
    """M, C, K of the 4-body driveline written from its equations (the issue's form):
    I₁θ₁'' + c₁(θ₁' − θ_p') + k₁(θ₁ − θ_p) = T₁, I_pθ_p'' − c₁(…) − k₁(…) + λ_p F_m = 0,
    I_gθ_g'' − λ_g F_m + c₂(θ_g' − θ₄') + k₂(θ_g − θ₄) = 0, I₄θ₄'' − c₂(…) − k₂(…) = −T₄,
    F_m = c_m δ' + k_m δ, δ = λ_p θ_p − λ_g θ_g (engaged, mean stiffness)."""
    (s1, s2), (m,) = d.shafts, d.meshes
    M = np.diag([b.inertia for b in d.bodies])
    lam = np.array([0.0, m.radius_pinion, -m.radius_gear, 0.0])

    def chain(k1, k2, km):
        K = np.zeros((4, 4))
        K[0, 0] = K[1, 1] = k1
        K[0, 1] = K[1, 0] = -k1
        K[2, 2] = K[3, 3] = k2
        K[2, 3] = K[3, 2] = -k2
        return K + km * np.outer(lam, lam)
    return M, chain(s1.damping, s2.damping, m.damping), \
        chain(s1.stiffness, s2.stiffness, m.mesh_stiffness)


def test_driveline_modes_are_an_independent_eigen_solve():
    d = hl.presets.seed_driveline()
    M, C, K = d.linear_matrices()
    M0, C0, K0 = _driveline_matrices(d)
    np.testing.assert_allclose(M, M0, rtol=1e-14)
    np.testing.assert_allclose(C, C0, rtol=1e-12, atol=1e-12 * np.abs(C0).max())
    np.testing.assert_allclose(K, K0, rtol=1e-12, atol=1e-12 * np.abs(K0).max())
    lam = scipy.linalg.eigh(K0, M0, eigvals_only=True)
    assert abs(lam[0]) < 1e-9 * lam[-1]  # the rigid rotation
    f = np.sqrt(lam[1:]) / (2 * math.pi)
    np.testing.assert_allclose(d.modes().frequencies_hz, f, rtol=1e-10)
    # the preset places modes 1 and 2 at 0.30 and 0.70 of the mesh natural frequency
    # (its shaft stiffnesses are given to 4 digits)
    np.testing.assert_allclose(d.modes().frequencies_hz[:2] / FN, [0.30, 0.70], rtol=1e-4)
    # mass-normalised shapes: Vᵀ M V = I, Vᵀ K V = diag(ω²)
    V = d.modes().shapes
    np.testing.assert_allclose(V.T @ M @ V, np.eye(3), atol=1e-10)
    np.testing.assert_allclose(V.T @ K @ V, np.diag(d.modes().omega ** 2),
                               rtol=1e-10, atol=1e-6)


def test_the_lagrange_equations_balance_the_energy():
    # engaged, constant coefficients: Σ θ̇_i (equation i) = d/dt (T + V) + 2D − Σ Q_i θ̇_i
    eq = hl.presets.seed_driveline().equations()
    t = eq.t
    V = eq.V.replace(dead_zone_potential, lambda x, kappa: (x - 1) ** 2 / 2)
    subs = {eq.stiffness_factor[0]: 1, eq.te[0]: 0}
    V, D = V.subs(subs).doit(), eq.D.subs(subs).doit()
    lhs = sum(sp.diff(q, t) * e for q, e in zip(eq.theta, eq.engaged()))
    Q = sum(eq.symbols[("Q", i)] * sp.diff(eq.theta[i], t) for i in (0, 3))
    assert sp.simplify(sp.expand(lhs - (sp.diff(eq.T + V, t) + 2 * D - Q))) == 0


def test_stiff_shafts_lump_the_inertias_onto_the_mesh():
    # as k₁, k₂ grow the mesh mode of the driveline tends to that of the pair with I₁ on
    # the pinion and I₄ on the gear; the gap shrinks tenfold per decade (at least fivefold)
    d = hl.presets.seed_driveline()
    (m,) = d.meshes
    lumped = math.sqrt(m.mesh_stiffness * (
        m.radius_pinion ** 2 / (DRIVELINE["inertia_input"] + GP.inertia_pinion)
        + m.radius_gear ** 2 / (GP.inertia_gear + DRIVELINE["inertia_output"]))) \
        / (2 * math.pi)
    gaps = []
    for factor in (10, 100, 1000):
        stiff = hl.GearSystem(d.bodies, [hl.Shaft(s.name, s.a, s.b, s.stiffness * factor,
                                                  s.damping) for s in d.shafts],
                              d.meshes, d.torques)
        f = stiff.modes().frequencies_hz
        gaps.append(np.min(np.abs(f - lumped)) / lumped)
    assert gaps[0] / gaps[1] >= 5 and gaps[1] / gaps[2] >= 5 and gaps[2] < 1e-3


def test_campbell_crossings_are_the_resonance_speeds():
    d = hl.presets.seed_driveline()
    c = d.campbell(rpm=(0.0, 30_000.0), orders=(1, 2))
    f = d.modes().frequencies_hz
    assert len(c.crossings) == sum(60 * fi / (r * 13) <= 30_000 for fi in f for r in (1, 2))
    for i, r, rpm in c.crossings:
        assert r * 13 * rpm / 60.0 == pytest.approx(f[i], rel=1e-12)
    # listed once each, by speed; a repeated order adds nothing
    speeds = [n for _, _, n in c.crossings]
    assert speeds == sorted(speeds) and len({(i, r) for i, r, _ in c.crossings}) == len(speeds)
    assert d.campbell(orders=(1, 1, 2)).crossings == c.crossings


def test_the_campbell_figure():
    import matplotlib
    matplotlib.use("Agg")
    ax = hl.presets.seed_driveline().campbell().plot()
    assert ax.get_xlabel() == "pinion speed [rpm]" and ax.get_ylabel() == "frequency [Hz]"


def _parts():
    d = hl.presets.seed_driveline()
    return list(d.bodies), list(d.shafts), list(d.meshes), list(d.torques)


def _with(bodies=None, shafts=None, meshes=None, torques=None):
    b, s, m, t = _parts()
    return hl.GearSystem(b if bodies is None else bodies, s if shafts is None else shafts,
                         m if meshes is None else meshes, t if torques is None else torques)


MESH = hl.presets.seed_driveline().meshes[0]


def test_a_coast_loaded_mesh_vibrates_on_its_coast_flank():
    # torques reversed: the mean mesh force is negative and the modes use κ_c k_m; for two
    # bodies ω² = κ_c k_m / m_eq exactly
    pair = hl.GearSystem.from_pair(GP)
    mesh = pair.meshes[0].__class__(**{**pair.meshes[0].__dict__, "coast_ratio": 0.5})
    coast = hl.GearSystem(pair.bodies, (), (mesh,),
                          [hl.Torque(t.body, -t.value) for t in pair.torques])
    (force,) = coast.mean_mesh_forces()
    assert force == pytest.approx(-GP.torque_pinion / GP.radius_pinion, rel=1e-12)
    modes = coast.modes()
    assert modes.flanks == ("coast",)
    assert modes.frequencies_hz[0] == pytest.approx(math.sqrt(0.5) * FN, rel=1e-12)
    assert pair.modes().flanks == ("drive",)
    with pytest.raises(ValueError, match="the torques load the coast flank"):
        coast.mesh_model()


def test_a_locked_loop_is_refused_when_built():
    # a shaft and a mesh of ratio 42/13 between the same two bodies cannot turn together
    b, _, (m,), _ = _parts()
    with pytest.raises(ValueError, match="closes a loop whose ratios disagree"):
        hl.GearSystem(b, [hl.Shaft("s1", "input", "pinion", 1e4),
                          hl.Shaft("s2", "gear", "output", 1e4),
                          hl.Shaft("lock", "pinion", "gear", 1e4)], [m], [])
    # a loop whose ratios agree turns: two meshes of the same ratio in parallel
    m2 = m.__class__(**{**m.__dict__, "name": "second mesh"})
    both = hl.GearSystem(b, _parts()[1], [m, m2], [])
    np.testing.assert_allclose(both.rigid_rotation(),
                               [1, 1, m.radius_pinion / m.radius_gear,
                                m.radius_pinion / m.radius_gear], rtol=1e-15)
    assert len(both.modes().frequencies_hz) == 3


def test_equations_are_derived_once_per_system():
    d = hl.presets.seed_driveline()
    assert d.equations() is d.equations()
    assert d.equations() is hl.presets.seed_driveline().equations()  # equal systems


@pytest.mark.parametrize("build, match", [
    (lambda: _with(meshes=[]), "meshes: a gear system needs at least one Mesh"),
    (lambda: hl.Body("pinion", 0.0), r"body 'pinion': inertia \(kg m²\) must be .*> 0"),
    (lambda: hl.Body("pinion", float("nan")), "body 'pinion': inertia"),
    (lambda: hl.Body("", 1.0), "body: name must be a non-empty string"),
    (lambda: hl.Shaft("s", "pinion", "pinion", 1e4), "shaft 's': a and b must be two "
                                                      "bodies, got 'pinion' to itself"),
    (lambda: hl.Shaft("s", "input", "pinion", -1e4), r"shaft 's': stiffness \(N m/rad\)"),
    (lambda: hl.Shaft("s", "input", "pinion", 1e4, -1.0), r"shaft 's': damping"),
    (lambda: _with(shafts=[hl.Shaft("s", "input", "hub", 1e4)] + _parts()[1][1:]),
     "shaft 's': b = 'hub' is not a body of the system"),
    (lambda: _with(torques=[hl.Torque("wheel", 5.0)]), "torque on 'wheel': not a body"),
    (lambda: _with(bodies=_parts()[0] + [hl.Body("input", 1.0)]),
     "bodies: names must be unique"),
    (lambda: _with(shafts=_parts()[1][:1]), "the system falls apart"),
    (lambda: _with(bodies=_parts()[0][:1], shafts=[], meshes=[MESH]),
     "needs at least two bodies"),
    (lambda: _with(bodies=[("input", 1.0)]), "bodies: every item must be a Body"),
    (lambda: hl.Mesh("m", "pinion", "pinion", 0.01, 0.03, 2.5e8, 1500, 2e-5, 13, 42),
     "mesh 'm': pinion and gear must be two bodies"),
    (lambda: hl.Mesh("m", "pinion", "gear", -0.01, 0.03, 2.5e8, 1500, 2e-5, 13, 42),
     r"mesh 'm': radius_pinion \(m\)"),
    (lambda: hl.Mesh("m", "pinion", "gear", 0.01, 0.03, 2.5e8, 1500, 0.0, 13, 42),
     r"mesh 'm': backlash"),
    (lambda: hl.Mesh("m", "pinion", "gear", 0.01, 0.03, 2.5e8, 1500, 2e-5, 13, 42,
                     stiffness_variation=[0.7, 0.4]), r"Σ\|α_r\| < 1"),
    (lambda: hl.Mesh("m", "pinion", "gear", 0.01, 0.03, 2.5e8, 1500, 2e-5, 13, 42,
                     te=[1e-6, 2e-7], te_phase=[0.0]),
     "te_phase must have one phase per harmonic of te"),
    (lambda: hl.Mesh("m", "pinion", "gear", 0.01, 0.03, 2.5e8, 1500, 2e-5, 0, 42),
     "mesh 'm': teeth_pinion"),
    (lambda: hl.presets.seed_driveline().mesh_model(), "mesh_model: only a system of two"),
    (lambda: hl.presets.seed_driveline().campbell(rpm=(100.0, 50.0)), "rpm must be"),
    (lambda: hl.presets.seed_driveline().campbell(orders=()), "orders"),
    (lambda: hl.presets.seed_driveline().campbell(mesh="spur"), "mesh 'spur' is not in"),
    (lambda: hl.presets.seed_driveline().campbell(rpm=5000), r"rpm must be \(low, high\)"),
    (lambda: hl.presets.seed_driveline().campbell(rpm=(0, 1000, 5000)), "rpm must be"),
    (lambda: hl.presets.seed_driveline().campbell(orders=2), "orders must be a sequence"),
    (lambda: hl.GearSystem.from_pair(GP.model()), "gear_pair must be a GearPair"),
    (lambda: hl.Mesh("m", "pinion", "gear", 20.0, 60.0, 2.5e8, 1500, 2e-5, 13, 42),
     "radii are in metres"),
    (lambda: hl.Mesh("m", "pinion", "gear", 0.01, 0.03, 2.5e8, 1500, 2e-5, 13, 42,
                     te=[5e-3]), "te amplitudes are in metres"),
    (lambda: hl.Body("pinion", 1e300), "inertias are in kg m²"),
    (lambda: hl.GearSystem(_parts()[0], _parts()[1], _parts()[2], _parts()[3], name=""),
     "gear system: name must be a non-empty string"),
    (lambda: hl.GearSystem.from_pair(GP).__class__(
        hl.GearSystem.from_pair(GP).bodies, (),
        (MESH.__class__(**{**MESH.__dict__, "damping": 1e5}),),
        hl.GearSystem.from_pair(GP).torques).mesh_model(),
     r"damping c_m = 100000 N s/m gives the damping ratio .* ≥ 1"),
])
def test_bad_parts_are_refused_by_name(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_a_set_is_no_harmonic_list():
    # as for Model and GearPair (the same check): a wrong type is a TypeError
    with pytest.raises(TypeError, match="mesh 'm': te must be a sequence of real numbers "
                                        r"\(one per mesh harmonic\), got a set"):
        hl.Mesh("m", "pinion", "gear", 0.01, 0.03, 2.5e8, 1500, 2e-5, 13, 42,
                te={1e-6, 2e-7})
