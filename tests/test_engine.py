"""The engine layer: named parameters and state layout, the cached phase table, the
per-step propagators, the period map, switching from a SpecialPoint, no hidden compute."""
import numpy as np
import pytest

import hypoidlib as hl
from hypoidlib.engine import integrator as engine

Z = 0.05
SEED_LIKE = hl.Model(zeta=Z, load=0.1, stiffness=[0.3], te=[0.1])


def test_kernel_params_name_every_scalar():
    P = engine.kernel_params(SEED_LIKE.replace(coast_ratio=1.7), 1.3, "load")
    assert P == (1.3, Z, 0.1, 1.7, True, True)
    assert P.omega == 1.3 and P.sensitivity_to_load and P.locate_events
    with pytest.raises(ValueError, match="sensitivity_to"):
        engine.kernel_params(SEED_LIKE, 1.0, "zeta")


def test_state_layout_and_default_start():
    y0 = engine.augmented_start([1.2, -0.3], engine.NV_SENSITIVITY)
    np.testing.assert_array_equal(y0[engine.STATE], [1.2, -0.3])
    np.testing.assert_array_equal(y0[engine.MONODROMY].reshape(2, 2), np.eye(2))
    np.testing.assert_array_equal(y0[engine.SENSITIVITY], [0.0, 0.0])
    np.testing.assert_array_equal(engine.default_start(SEED_LIKE), [1.1, 0.0])
    assert engine.steps_for(SEED_LIKE, 1.0) == hl.default_steps(1.0) == 112
    assert engine.steps_for(SEED_LIKE, 1.0, 64) == 64


def test_phase_table_is_the_excitation_at_the_stage_nodes():
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.2, 0.05], te=[0.1, 0.03],
                 te_phase=[0.4, -1.0], external_force=[0.02])
    N, phase, omega = 40, 0.7, 1.3
    tab = engine.phase_table(m, N, phase)
    assert engine.phase_table(m, N, phase) is tab  # cached per grid
    nodes = np.array([0, 1 / 3, 2 / 3, 1 / 2, 1])
    theta = phase + (np.arange(N)[:, None] + nodes) * 2 * np.pi / N
    tau = theta / omega
    np.testing.assert_allclose(tab[:, :, 0], m.stiffness_at(tau, omega), atol=1e-14)
    # −e'' = Ω² ẽ: the table is Ω-free
    np.testing.assert_allclose(omega ** 2 * tab[:, :, 1], m.te_force_at(tau, omega),
                               atol=1e-13)


@pytest.mark.parametrize("omega, s0", [(1.0, [1.1, 0.0]), (0.9, [3.5, 0.0]),
                                       (2.2, [0.5, 0.2])])
def test_propagators_give_the_runge_kutta_steps(omega, s0):
    # many periods at one Ω reuse per-step affine propagators; the result equals the same
    # periods taken one at a time (plain RK steps) to round-off, impacts included
    m = SEED_LIKE.replace(coast_ratio=0.7, te=[0.3])
    n = 12
    many = hl.flow(m, omega, s0, periods=n, variational=True, record_from=n - 1)
    s, M = np.asarray(s0, float), np.eye(2)
    for _ in range(n):
        one = hl.flow(m, omega, s, periods=1, variational=True)
        s, M = one.state, one.monodromy @ M
    assert many.events > 0 or omega == 1.0
    np.testing.assert_allclose(many.state, s, atol=1e-11)
    np.testing.assert_allclose(many.monodromy, M, rtol=1e-9, atol=1e-11)
    assert np.linalg.det(many.monodromy) == pytest.approx(
        np.exp(-2 * Z * n * 2 * np.pi / omega), rel=1e-9)  # Liouville


def test_period_map_is_the_flow_with_its_derivatives():
    P = engine.kernel_params(SEED_LIKE, 0.8)
    N = engine.steps_for(SEED_LIKE, 0.8)
    pm = engine.period_map(SEED_LIKE, P, np.array([1.2, 0.1]), 2, N)
    fl = hl.flow(SEED_LIKE, 0.8, [1.2, 0.1], periods=2, sensitivity=True)
    np.testing.assert_array_equal(pm.state, fl.state)
    np.testing.assert_array_equal(pm.monodromy, fl.monodromy)
    np.testing.assert_array_equal(pm.sensitivity, fl.sensitivity)
    assert (pm.u_max, pm.u_min) == (fl.u_max, fl.u_min)
    one = hl.flow(SEED_LIKE, 0.8, [1.2, 0.1], periods=1).state
    np.testing.assert_allclose(pm.poincare[1], one, atol=1e-13)


def test_flow_many_returns_a_named_batch():
    b = hl.flow_many(SEED_LIKE, 0.9, [[1.1, 0.0], [0.0, 1.0]], periods=4)
    assert isinstance(b, hl.FlowBatch) and b.states.shape == (2, 2)
    np.testing.assert_allclose(b.states[1], hl.flow(SEED_LIKE, 0.9, [0, 1], periods=4).state,
                               atol=1e-12)


@pytest.fixture(scope="module")
def hill():
    # constant stiffness variation, heavy load: period doubling in the first Hill band
    return hl.frequency_response(hl.Model(zeta=Z, load=1.0, stiffness=[0.4], te=[0.02]),
                                 omega=(1.5, 2.5), guess=[2.0, 0.0])


def test_switching_is_a_method_of_the_point_and_of_the_branch(hill):
    pd = hill.period_doublings()[0]
    assert pd.model == hill.model
    mu = np.linalg.eigvals(pd.monodromy)
    assert np.min(np.abs(mu + 1)) < 1e-8  # the located multiplier −1
    v = pd.critical_vector
    np.testing.assert_allclose(pd.monodromy @ v, -v, atol=1e-7)
    a = hl.switch(pd, omega=(1.5, 2.5), max_points=40)
    b = hl.switch(hill.period_doublings()[0], omega=(hill.omega.min(), hill.omega.max()),
                  max_points=40)
    c = hl.period_doubling_branch(hill.model, pd, omega=(1.5, 2.5), max_points=40)
    assert a.period == 2 and len(a) == len(b) == len(c)
    np.testing.assert_array_equal(a.state, c.state)
    np.testing.assert_allclose(a.state, b.state, atol=1e-9)
    with pytest.raises(ValueError, match="model differs"):
        hl.period_doubling_branch(hill.model.replace(zeta=0.06), pd)
    from dataclasses import replace
    with pytest.raises(ValueError, match="period-doubling"):
        hl.switch(replace(pd, kind="fold"))
    with pytest.raises(ValueError, match="SpecialPoint"):
        hl.switch(hill)


def test_results_and_plots_never_integrate_behind_the_callers_back(hill):
    gp = hl.presets.seed_hypoid()
    br = hl.frequency_response(hill.model, omega=(1.5, 2.5), guess=[2.0, 0.0])
    assert br.mesh_force is None
    rows = br.rows(gp)
    assert "mesh_force_max_n" not in rows[0]  # not computed, not reported
    import matplotlib
    matplotlib.use("Agg")
    with pytest.raises(ValueError, match="mesh_force_extremes"):
        br.plot(quantity="mesh_force_max")
    w = br.mesh_force_extremes()  # the named computation, once
    assert br.mesh_force is w and br.mesh_force_extremes() is w
    assert "mesh_force_max_n" in br.rows(gp)[0]
    assert all(p.mesh_force_known is not None for p in br.special_points)
    # in permanent contact the force is k f(u) + 2ζu' exactly: check one point by hand
    i = len(br) // 2
    tr = hl.time_response(hill.model, br.omega[i], state=br.state[i], transient=0,
                          periods=1)
    assert w[i, 0] == pytest.approx(tr.mesh_force.max(), rel=1e-12)


def test_period_map_in_batches_equals_one_at_a_time():
    om = np.array([0.7, 0.9, 1.3])
    ld = np.array([0.1, 0.5, 0.1])
    s = np.array([[1.1, 0.0], [1.4, -0.2], [0.8, 0.3]])
    b = hl.period_map_many(SEED_LIKE, om, s, periods=2, load=ld)
    bl = hl.period_map_many(SEED_LIKE, om, s, load=ld, sensitivity_to="load")
    for i in range(3):
        m = SEED_LIKE.replace(load=ld[i])
        fl = hl.flow(m, om[i], s[i], periods=2, sensitivity=True)
        np.testing.assert_array_equal(b.states[i], fl.state)
        np.testing.assert_array_equal(b.monodromy[i], fl.monodromy)
        np.testing.assert_array_equal(b.sensitivity[i], fl.sensitivity)
        assert tuple(b.extremes[i]) == (fl.u_max, fl.u_min)
        fl = hl.flow(m, om[i], s[i], sensitivity=True, sensitivity_to="load")
        np.testing.assert_array_equal(bl.sensitivity[i], fl.sensitivity)
    with pytest.raises(ValueError, match="one value per state"):
        hl.period_map_many(SEED_LIKE, [0.7, 0.9], s)


def test_default_grid_is_converged_along_a_branch_grazing_orbits_included():
    # the reported case: at Ω = 2.2 the orbit dips below u = 1 by 2e-4 for a short time
    m = SEED_LIKE
    ref = hl.periodic_orbit(m, 2.2, steps_per_period=1024)
    o = hl.periodic_orbit(m, 2.2)
    assert o.u_min < 1 < o.u_max
    assert abs(o.u_max - ref.u_max) < 1e-9 and abs(o.u_min - ref.u_min) < 1e-9
    # along the whole branch, at its grazing points and at every 8th point: default grid
    # against 4× the grid (1e-9)
    br = hl.frequency_response(m, omega=(0.3, 2.5))
    omegas = [p.omega for p in br.grazings()] + list(br.omega[::8])
    assert len(br.grazings()) >= 2
    for w in omegas:
        i = int(np.argmin(np.abs(br.omega - w)))
        a = hl.periodic_orbit(m, w, guess=br.state[i])
        b = hl.periodic_orbit(m, w, guess=a.state0, steps_per_period=4 * a.steps_per_period)
        assert np.abs(a.state0 - b.state0).max() < 1e-9, w
        assert abs(a.u_max - b.u_max) < 1e-9 and abs(a.u_min - b.u_min) < 1e-9, w


def test_flow_many_can_keep_an_escaping_trajectory():
    # α = 0.9 at Ω = 1.8 lies in the unbounded band: from u = 7.1 the response overflows
    # within 4000 periods; by default that is a FloatingPointError naming Ω, with
    # escapes="keep" the batch comes back with that run not finite and the other intact
    m = hl.Model(zeta=Z, load=0.1, stiffness=[0.9], te=[0.1])
    s0 = [[7.1, 0.0], [1.1, 0.0]]
    with pytest.raises(FloatingPointError, match="Ω = 1.8 "):
        hl.flow_many(m, [1.8, 1.0], s0, periods=4000)
    out = hl.flow_many(m, [1.8, 1.0], s0, periods=4000, escapes="keep")
    assert not np.isfinite(out.states[0]).all() and np.isfinite(out.states[1]).all()
    np.testing.assert_array_equal(out.states[1],
                                  hl.flow_many(m, 1.0, [s0[1]], periods=4000).states[0])
    with pytest.raises(ValueError, match="escapes"):
        hl.flow_many(m, 1.0, [s0[1]], escapes="no")


def test_the_batched_mesh_forces_are_the_sampled_forces_of_each_orbit():
    # orbit_forces integrates many orbits in one parallel call; here each orbit's history
    # comes from flow and its force w = k(τ) f(u) + 2ζu' from Model.mesh_force: the same
    # integration and samples, so the extremes agree bitwise
    from hypoidlib.analysis.branch import orbit_mesh_force
    from hypoidlib.engine.integrator import orbit_forces
    m = hl.presets.seed_model()
    b = hl.frequency_response(m, omega=(0.3, 2.5))

    def sampled(w, s, periods):
        tau, u, du = hl.flow(m, w, s, periods=periods, history=True,
                             steps_per_period=engine.steps_for(m, w)).history.T
        f = m.mesh_force(u, du, m.stiffness_at(tau, w))
        return f.max(), f.min()
    one = np.array([sampled(w, s, 1) for w, s in zip(b.omega, b.state)])
    assert np.array_equal(orbit_forces(m, b.omega, b.state), one)
    assert orbit_mesh_force(m, b.omega[7], b.state[7], 1) == tuple(one[7])
    two = np.array([sampled(w, s, 2) for w, s in zip(b.omega[:20], b.state[:20])])
    assert np.array_equal(orbit_forces(m, b.omega[:20], b.state[:20], periods=2), two)
    u, du, k = np.linspace(-3, 3, 61), np.linspace(-1, 1, 61), np.linspace(0.7, 1.3, 61)
    expected = k * np.where(u > 1, u - 1, np.where(u < -1, m.coast_ratio * (u + 1), 0.0)) \
        + 2 * m.zeta * du
    np.testing.assert_allclose(m.mesh_force(u, du, k), expected, rtol=0, atol=1e-15)
