"""Comparisons and independent reference computations that the test modules share."""
import numpy as np



def assert_same_special_points(ref, got, omega_tol=1e-10, peak_omega_tol=1e-7):
    """The branches ``ref`` and ``got`` have the same special points: the same kinds in
    order, each Ω within ``omega_tol``; a peak (a flat maximum: its value is sharp, its Ω
    is not) within 1e-10 in u_max and ``peak_omega_tol`` in Ω."""
    assert [p.kind for p in ref.special_points] == [p.kind for p in got.special_points]
    for p, q in zip(ref.special_points, got.special_points):
        if p.kind == "peak":
            assert abs(p.u_max - q.u_max) < 1e-10 and abs(p.omega - q.omega) < peak_omega_tol
        else:
            assert abs(p.omega - q.omega) < omega_tol, (p.kind, p.omega, q.omega)


def integrate_over_kinks(rhs, y, T, surfaces, rtol=1e-13, atol=1e-15, extrema=None,
                         turning=None):
    """SciPy DOP853 from y over [0, T], stopped at each zero of ``surfaces`` (functions
    (t, y), e.g. the flanks δ = ±b) and restarted just past it, so that no step straddles
    a kink of the right-hand side; returns (y(T), the number of crossings).  With
    ``turning`` (t, y) -> float, ``extrema(t, y)`` is called at each of its zeros (located
    by the integrator, e.g. δ' = 0)."""
    from scipy.integrate import solve_ivp
    events = [lambda t, y, f=f: f(t, y) for f in surfaces]
    for ev in events:
        ev.terminal = True
    if turning is not None:
        events = events + [lambda t, y: turning(t, y)]
    t, crossings = 0.0, 0
    while t < T:
        sol = solve_ivp(rhs, (t, T), y, method="DOP853", rtol=rtol, atol=atol, events=events)
        if turning is not None:
            for te, ye in zip(sol.t_events[-1], sol.y_events[-1]):
                extrema(te, ye)
        t, y = sol.t[-1], sol.y[:, -1]
        if sol.status == 1:
            crossings += 1
            k = [len(e) > 0 for e in sol.t_events[:len(surfaces)]].index(True)
            t, y = sol.t_events[k][0], sol.y_events[k][0]
            nxt = solve_ivp(rhs, (t, min(T, t + 1e-9 * T)), y, method="DOP853", rtol=rtol,
                            atol=atol)
            t, y = nxt.t[-1], nxt.y[:, -1]
    return y, crossings


def edges(system):
    """E (rows: the mesh's λ_p θ_p − λ_g θ_g at the mean radii, then each shaft's
    θ_a − θ_b) and the coordinate scales L (L₀ = b, L_s = b √(A_ss/A₀₀), A = E I⁻¹ Eᵀ) of
    a tree-shaped system, from its parts."""
    idx = {b.name: i for i, b in enumerate(system.bodies)}
    m = system.meshes[0]
    rows = [np.zeros(len(idx))]
    rows[0][idx[m.pinion]], rows[0][idx[m.gear]] = m.radius_pinion, -m.radius_gear
    for s in system.shafts:
        row = np.zeros(len(idx))
        row[idx[s.a]], row[idx[s.b]] = 1.0, -1.0
        rows.append(row)
    E = np.array(rows)
    A = E @ np.diag(1 / np.array([b.inertia for b in system.bodies])) @ E.T
    return E, m.half_backlash * np.sqrt(np.diag(A) / A[0, 0])
