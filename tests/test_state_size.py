"""The layers above the engine are generic in the number of states.

A system of four states — two uncoupled copies of the mesh equation with different
damping, TE and coast ratio (``hl.UncoupledMeshes``) — goes through shooting,
continuation, branch switching, load continuation, the curves (with a grazing corner) and
the response diagram.  Its period map is the pair of the copies' maps, so (closed forms):
its periodic orbits are the pairs of the copies' orbits, its multipliers the union of
theirs, their product exp(−2(ζ_a + ζ_b) nT) (Liouville), its folds and period doublings
the union of the copies' (det(M ∓ I) is the product of theirs), and its grazing points,
peaks and curves those of copy a (whose deflection is the response quantity u).
"""
import json

import numpy as np
import pytest

import hypoidlib as hl

A = hl.presets.seed_model()
B = A.replace(zeta=0.07, te=(0.06,), coast_ratio=0.7)  # period doublings apart from A's
DAMPED = A.replace(zeta=0.1)  # no fold, no period doubling on Ω 0.5–1.5
RANGE = (1.2, 2.5)


def _closes(model, omega, s, periods=1):
    """‖φⁿ(s) − s‖ of the copy ``model`` (the engine's own period map), and the
    multipliers of its monodromy there."""
    fl = hl.flow(model, omega, s, periods=periods, variational=True)
    return float(np.max(np.abs(fl.state - s))), hl.multipliers_of(fl.monodromy)


def _union(*mus):
    mu = np.concatenate(mus)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def _key(points, kinds=("fold", "period-doubling")):
    return sorted(round(p.omega, 8) for p in points if p.kind in kinds)


@pytest.fixture(scope="module")
def system():
    return hl.UncoupledMeshes(A, B)


@pytest.fixture(scope="module")
def branches(system):
    return (hl.frequency_response(system, RANGE), hl.frequency_response(A, RANGE),
            hl.frequency_response(B, RANGE))


def test_orbit_is_the_pair_of_orbits(system):
    o = hl.periodic_orbit(system, 1.2)
    oa, ob = hl.periodic_orbit(A, 1.2), hl.periodic_orbit(B, 1.2)
    np.testing.assert_allclose(o.state0, np.r_[oa.state0, ob.state0], rtol=0, atol=1e-10)
    # multipliers: the union of the copies' (1e-9: each orbit is converged to 1e-10)
    np.testing.assert_allclose(np.sort_complex(o.multipliers),
                               np.sort_complex(np.r_[oa.multipliers, ob.multipliers]),
                               rtol=0, atol=1e-9)
    # Liouville: trace of the Jacobian −2(ζ_a + ζ_b) over T = 2π/Ω (1e-10, as for the
    # mesh model: the integration's accuracy, docs/validation.md §6.2)
    T = 2 * np.pi / 1.2
    assert abs(np.prod(o.multipliers) - np.exp(-2 * (A.zeta + B.zeta) * T)) < 1e-10
    assert (o.u_max, o.u_min) == (oa.u_max, oa.u_min)
    assert o.monodromy.shape == (4, 4) and o.stroboscopic().shape == (1, 4)
    # continued from the orbit, each half stays an orbit of its copy
    br = hl.continue_orbit(o, (1.1, 1.3))
    assert br.ends == (hl.Status.BOUND, hl.Status.BOUND) and br.state.shape[1] == 4
    for w, s in zip(br.omega[::6], br.state[::6]):
        assert max(_closes(A, w, s[:2])[0], _closes(B, w, s[2:])[0]) < 1e-9


def test_multipliers_of_any_size():
    rng = np.random.default_rng(3)
    M = rng.normal(size=(5, 5))
    mu = hl.multipliers_of(M)
    np.testing.assert_allclose(np.sort_complex(mu), np.sort_complex(np.linalg.eigvals(M)),
                               rtol=0, atol=1e-12)
    assert np.all(np.diff(np.abs(mu)) <= 1e-15)  # decreasing modulus


def test_branch_is_the_product(branches):
    both, a, b = branches
    assert both.state.shape[1] == 4 and both.multipliers.shape[1] == 4
    # special points: the union of the copies' period doublings (located to ~1e-12 in Ω
    # on each branch; 1e-8 allows for the different arclength brackets)
    assert len(_key(both.special_points)) == 4
    np.testing.assert_allclose(_key(both.special_points),
                               sorted(_key(a.special_points) + _key(b.special_points)),
                               rtol=0, atol=1e-8)
    # grazing points and peaks are copy a's
    np.testing.assert_allclose(_key(both.special_points, ("grazing", "peak")),
                               _key(a.special_points, ("grazing", "peak")), rtol=0,
                               atol=1e-8)
    # every point: each half is an orbit of its copy at that Ω (the copy's own period map
    # closes it to the corrector's tolerance, 1e-10 relative), and the multipliers there
    # are the union of the copies'
    for i in np.linspace(0, len(both.omega) - 1, 9).astype(int):
        w, s = both.omega[i], both.state[i]
        (ra, mua), (rb, mub) = _closes(A, w, s[:2]), _closes(B, w, s[2:])
        assert max(ra, rb) < 1e-9
        np.testing.assert_allclose(np.sort_complex(both.multipliers[i]),
                                   np.sort_complex(_union(mua, mub)), rtol=0, atol=1e-9)


def test_switching_onto_either_copy(branches):
    both, a, b = branches
    pd_b = min((p for p in both.period_doublings()), key=lambda p: abs(p.omega - 1.9385))
    own = hl.switch(min(b.period_doublings(), key=lambda p: abs(p.omega - 1.9385)), RANGE)
    sw = hl.switch(pd_b, RANGE)
    assert sw.period == 2 and sw.status == own.status == hl.Status.MERGED
    # it merges at b's other period doubling, as b's own switched branch does
    np.testing.assert_allclose(sw.omega[-1], own.omega[-1], rtol=0, atol=1e-3)
    for i in np.linspace(1, len(sw.omega) - 2, 5).astype(int):
        w, s = sw.omega[i], sw.state[i]
        # copy a stays on its period-1 orbit, copy b is on a period-2 orbit (not period 1)
        assert _closes(A, w, s[:2])[0] < 1e-9
        assert _closes(B, w, s[2:], periods=2)[0] < 1e-9
        assert _closes(B, w, s[2:], periods=1)[0] > 1e-3


def test_load_continuation(system):
    br = hl.load_response(system, 1.5, (0.2, 2.0))
    assert br.status == hl.Status.BOUND and br.state.shape[1] == 4
    for i in np.linspace(0, len(br.load) - 1, 5).astype(int):
        F, s = br.load[i], br.state[i]
        assert _closes(A.replace(load=F), 1.5, s[:2])[0] < 1e-9
        assert _closes(B.replace(load=F), 1.5, s[2:])[0] < 1e-9


def test_fold_curve_through_a_grazing_corner():
    system = hl.UncoupledMeshes(A, DAMPED)
    fold = next(p for p in hl.frequency_response(system, (0.5, 1.5)).special_points
                if p.kind == "fold")
    own = next(p for p in hl.frequency_response(A, (0.5, 1.5)).special_points
               if p.kind == "fold")
    curve = hl.fold_curve(system, fold, bounds=(0.1, 2.5))
    ref = hl.fold_curve(A, own, bounds=(0.1, 2.5))
    assert curve.state.shape[1] == 4
    assert [p.kind for p in curve.special_points] == [p.kind for p in ref.special_points]
    for p, q in zip(curve.special_points, ref.special_points):  # cusp, corner, ends
        assert abs(p.omega - q.omega) < 1e-6 and abs(p.value - q.value) < 1e-6
    # every point is a fold of copy a: a multiplier of its orbit at (Ω, F) is +1 (the
    # condition det(M − I) = 0 is solved to 1e-10, the corner passed included)
    for i in np.linspace(0, len(curve.omega) - 1, 7).astype(int):
        r, mu = _closes(A.replace(load=curve.values[i]), curve.omega[i], curve.state[i, :2])
        assert r < 1e-9 and np.min(np.abs(mu - 1.0)) < 1e-8  # at most 6.4e-10 seen


def test_response_diagram(system, tmp_path):
    d = hl.response_diagram(system, RANGE, search=False, progress=False)
    assert [br.period for br in d.branches] == [1, 2, 2, 2]
    # one period-2 branch per copy's pair of doublings: a's two grow without bound, b's
    # joins its two doublings
    assert sorted(br.status.name for br in d.branches[1:]) == ["MERGED", "UNBOUNDED",
                                                                "UNBOUNDED"]
    with pytest.raises(ValueError, match="search=False"):
        hl.response_diagram(system, RANGE, progress=False)
    # the mesh force is copy a's: the same integration of a's half of the state
    br = d.branches[0]
    force = br.mesh_force_extremes()
    for i in (0, len(br.omega) // 2, len(br.omega) - 1):
        assert tuple(force[i]) == hl.mesh_force_of_orbit(A, br.omega[i], br.state[i, :2], 1)
    # the results of a system export and print like a model's
    env = d.envelope()
    assert np.all(np.isfinite(env.dte_pp[~env.escape])) and env.escape.any()
    doc = json.loads(d.to_json(tmp_path / "d.json").read_text())
    assert doc["model"]["b"]["zeta"] == B.zeta
    assert "unbounded response" in d.summary()


def test_unbounded_band_is_the_union(system):
    band = hl.unbounded_band(system)
    ba, bb = hl.unbounded_band(A), hl.unbounded_band(B)
    w = np.linspace(0.3, 4.0, 4001)
    np.testing.assert_array_equal(band.contains(w), ba.contains(w) | bb.contains(w))
    assert set(band.edges) <= set(ba.edges) | set(bb.edges)


@pytest.mark.parametrize("call", [
    lambda m: hl.sweep(m, np.linspace(1.2, 1.3, 3)),
    lambda m: hl.flow_many(m, 1.2, np.zeros((2, 4))),
    lambda m: hl.lyapunov_exponents(m, 1.5),
    lambda m: hl.time_response(m, 1.5),
])
def test_mesh_kernels_refuse_a_system(system, call):
    with pytest.raises(TypeError, match="UncoupledMeshes .a system of 4 states"):
        call(system)


@pytest.mark.parametrize("make, error, match", [
    (lambda: hl.UncoupledMeshes(A, A.replace(load=0.5)), ValueError, "a.load"),
    (lambda: hl.UncoupledMeshes(A, "B"), TypeError, "UncoupledMeshes.b"),
    (lambda: hl.UncoupledMeshes(A, B).replace(zeta=0.1), ValueError, "zeta"),
    (lambda: hl.periodic_orbit(hl.UncoupledMeshes(A, B), 1.2, guess=(1.0, 0.0)),
     ValueError, "4 finite numbers"),
    (lambda: hl.flow(hl.UncoupledMeshes(A, B), 1.2, (1.0, 0.0)), ValueError,
     "4 finite numbers"),
    (lambda: hl.frequency_response(hl.UncoupledMeshes(A.replace(load=0.0),
                                                      B.replace(load=0.0)), (0.5, 1.0)),
     ValueError, "load = 0"),
    (lambda: hl.periodic_orbit(hl.UncoupledMeshes(A, B), 1.2, guess=(1, 0, 1e7, 0)),
     ValueError, "guess must be 4 finite numbers"),
])
def test_bad_system_inputs(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_only_the_load_is_an_axis_of_the_system(system):
    fold = hl.SpecialPoint(kind=hl.PointKind.FOLD, omega=0.87, load=A.load, u_max=3.8,
                           u_min=0.9, multipliers=np.ones(4), state=np.zeros(4), period=1,
                           index=0)
    with pytest.raises(ValueError, match="parameter 'zeta' is not an axis"):
        hl.fold_curve(system, fold, parameter="zeta", bounds=(0.01, 0.2))
