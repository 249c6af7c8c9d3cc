"""Plain-SciPy reference implementation of the same model: what an engineer would write.

``solve_ivp`` (DOP853, tight tolerances) with terminal events at u = ±1 and a restart at
each crossing; the monodromy from the 2x2 variational equations integrated alongside;
Newton shooting with M − I; pseudo-arclength continuation with the Ω-derivative of the
residual by central finite differences.  Used by ``benchmarks/`` for timing ratios and by
the tests as an independent method.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def excitation(model, omega, tau):
    th = omega * tau
    k = 1.0
    force = model.load
    for r, (a, p) in enumerate(zip(model.stiffness, model.stiffness_phase), start=1):
        k += a * np.cos(r * th + p)
    for r, (e, p) in enumerate(zip(model.te, model.te_phase), start=1):
        force += e * (r * omega) ** 2 * np.cos(r * th + p)
    for r, (f, p) in enumerate(zip(model.external_force, model.external_force_phase), 1):
        force += f * np.cos(r * th + p)
    return k, force


def _region(u, v):
    if u > 1 or (u == 1 and v > 0):
        return 1
    if u < -1 or (u == -1 and v < 0):
        return -1
    return 0


def rhs_factory(model, omega, variational):
    z, kc = model.zeta, model.coast_ratio

    def rhs(t, y, reg):
        k, force = excitation(model, omega, t)
        u, v = y[0], y[1]
        fu = (u - 1.0) if reg == 1 else (kc * (u + 1.0) if reg == -1 else 0.0)
        d = [v, force - 2 * z * v - k * fu]
        if variational:
            df = 1.0 if reg == 1 else (kc if reg == -1 else 0.0)
            P = y[2:].reshape(2, 2)
            J = np.array([[0.0, 1.0], [-k * df, -2 * z]])
            d += list((J @ P).ravel())
        return d
    return rhs


def flow(model, omega, state, periods=1, variational=False, rtol=1e-12, atol=1e-13):
    """State (and monodromy) after ``periods`` periods, events located by solve_ivp."""
    return _event_flow(rhs_factory(model, omega, variational), state, 2,
                       periods * 2 * np.pi / omega, variational, rtol, atol)


def _event_flow(rhs, state, n, t_end, variational, rtol, atol):
    """Integrate ``rhs(t, y, region)`` of n states (and its n×n variational block) to
    ``t_end``, restarting at every crossing of u = y[0] = ±1 on the new region."""
    t = 0.0
    y = np.concatenate([np.asarray(state, float), np.eye(n).ravel() if variational else []])
    reg = _region(y[0], y[1])
    while t < t_end:
        # leaving drive contact downwards, the gap up or down, coast contact upwards
        bounds = {1: [(1.0, -1)], 0: [(1.0, 1), (-1.0, -1)], -1: [(-1.0, 1)]}[reg]
        events = []
        for c, direction in bounds:
            ev = (lambda c: (lambda tt, yy, rr: yy[0] - c))(c)
            ev.terminal = True
            ev.direction = direction
            events.append(ev)
        sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol,
                        events=events, args=(reg,))
        y = sol.y[:, -1].copy()
        t = sol.t[-1]
        if sol.status == 1:  # crossed a boundary: snap and switch the region
            c = 1.0 if abs(y[0] - 1.0) < abs(y[0] + 1.0) else -1.0
            y[0] = c
            reg = (1 if y[1] > 0 else 0) if c > 0 else (-1 if y[1] < 0 else 0)
    if variational:
        return y[:n], y[n:].reshape(n, n)
    return y[:n]


def periodic_orbit(model, omega, guess, tol=1e-10, max_iter=30):
    s = np.asarray(guess, float)
    for _ in range(max_iter):
        y, M = flow(model, omega, s, variational=True)
        H = y - s
        if np.linalg.norm(H) < tol * max(1, np.linalg.norm(s)):
            return s, M
        s = s - np.linalg.solve(M - np.eye(2), H)
    raise RuntimeError(f"reference shooting did not converge at Ω = {omega}")


def frequency_response(model, omega=(0.3, 2.5), ds=0.02, ds_max=0.05, max_points=3000,
                       guess=None, max_angle=0.15):
    """Pseudo-arclength continuation of the period-1 branch (FD derivative in Ω), with the
    same step control as hypoidlib (Newton effort and the turn of the tangent) and the
    stability of every point; special points are not located."""
    lo, hi = omega
    s, M = periodic_orbit(model, lo, guess if guess is not None else [1 + model.load, 0])
    z = np.array([s[0], s[1], lo])

    def G(z):
        y, M = flow(model, z[2], z[:2], variational=True)
        d = 1e-6
        dG = (flow(model, z[2] + d, z[:2]) - flow(model, z[2] - d, z[:2])) / (2 * d)
        return y - z[:2], np.column_stack([M - np.eye(2), dG]), M

    return _arclength(G, z, lo, hi, ds, ds_max, max_points, max_angle,
                      first=lambda z, M: (z.copy(), M),
                      record=lambda z, M: (z.copy(), M,
                                           bool(np.max(np.abs(np.linalg.eigvals(M))) < 1)))


def _arclength(G, z, lo, hi, ds, ds_max, max_points, max_angle, first, record):
    """The pseudo-arclength loop of both references: ``G(z)`` -> (residual, [G_x G_λ],
    monodromy), λ the last entry of z; ``first``/``record(z, M)`` the kept points."""
    n = len(z) - 1
    g, J, M = G(z)
    t = np.linalg.svd(J)[2][-1]
    t *= np.sign(t[n])
    pts = [first(z, M)]
    h = ds
    while len(pts) < max_points and lo <= z[n] <= hi:
        zp = z + h * t
        zz = zp.copy()
        for it in range(8):
            g, J, M = G(zz)
            c = t @ (zz - zp)
            if np.linalg.norm(g) < 1e-10 and abs(c) < 1e-10:
                break
            zz = zz + np.linalg.solve(np.vstack([J, t]), -np.append(g, c))
        else:
            h /= 2
            if h < 1e-6:
                raise RuntimeError("reference continuation stalled")
            continue
        tn = np.linalg.svd(J)[2][-1]
        tn *= np.sign(tn @ t)
        angle = np.arccos(min(1.0, abs(float(tn @ t))))
        if angle > max_angle and h > 1e-6:  # same step control as hypoidlib
            h /= 2
            continue
        z, t = zz, tn
        pts.append(record(z, M))
        h = min(ds_max, 1.5 * h) if it <= 3 and angle < 0.5 * max_angle else h
    return pts


# ---------------------------------------------------------------------------------------
# The same plain-SciPy method on a system of several degrees of freedom (hl.SystemModel):
# x'' + C̃x' + K̃x + a k(τ) f(x₀) = F ĝ − e₀ε''(τ), the state (x₀, x₀', x₁, x₁', …).
# ---------------------------------------------------------------------------------------


def system_rhs_factory(model, omega, variational):
    red, mesh = model.reduced, model.response_mesh
    C, K, a, g = red.damping, red.stiffness, red.mesh_column, red.load_direction
    nq = len(a)
    n = 2 * nq
    kc = mesh.coast_ratio

    def rhs(t, y, reg):
        th = omega * t
        k = 1.0 + sum(al * np.cos(r * th + p) for r, (al, p) in
                      enumerate(zip(mesh.stiffness, mesh.stiffness_phase), start=1))
        med = sum(e * (r * omega) ** 2 * np.cos(r * th + p) for r, (e, p) in
                  enumerate(zip(mesh.te, mesh.te_phase), start=1))
        x, v = y[0:n:2], y[1:n:2]
        fu = (x[0] - 1.0) if reg == 1 else (kc * (x[0] + 1.0) if reg == -1 else 0.0)
        acc = model.load * g - C @ v - K @ x - a * k * fu
        acc[0] += med
        d = np.empty(len(y))
        d[0:n:2], d[1:n:2] = v, acc
        if variational:
            df = 1.0 if reg == 1 else (kc if reg == -1 else 0.0)
            J = np.zeros((n, n))
            J[0:n:2, 1:n:2] = np.eye(nq)
            J[1:n:2, 0:n:2] = -K
            J[1:n:2, 0] -= a * k * df
            J[1:n:2, 1:n:2] = -C
            d[n:] = (J @ y[n:].reshape(n, n)).ravel()
        return d
    return rhs


def system_flow(model, omega, state, variational=False, rtol=1e-12, atol=1e-13):
    """One forcing period of ``model`` (a SystemModel), events located by solve_ivp."""
    return _event_flow(system_rhs_factory(model, omega, variational), state, model.n_states,
                       2 * np.pi / omega, variational, rtol, atol)


def system_frequency_response(model, omega, guess, ds=0.02, ds_max=0.05, max_points=2000,
                              max_angle=0.15):
    """Pseudo-arclength continuation of the period-1 branch of a SystemModel from the
    orbit near ``guess`` at Ω = omega[0] (Newton shooting with M − I; the Ω-derivative by
    central differences; the same step control as ``frequency_response`` above), with the
    multipliers of every point; special points are not located."""
    lo, hi = omega
    n = model.n_states
    s = np.asarray(guess, float)
    for _ in range(30):
        y, M = system_flow(model, lo, s, variational=True)
        if np.linalg.norm(y - s) < 1e-10 * max(1, np.linalg.norm(s)):
            break
        s = s - np.linalg.solve(M - np.eye(n), y - s)
    z = np.append(s, lo)

    def G(z):
        y, M = system_flow(model, z[n], z[:n], variational=True)
        d = 1e-6
        dG = (system_flow(model, z[n] + d, z[:n]) - system_flow(model, z[n] - d, z[:n])) \
            / (2 * d)
        return y - z[:n], np.column_stack([M - np.eye(n), dG]), M

    return _arclength(G, z, lo, hi, ds, ds_max, max_points, max_angle,
                      first=lambda z, M: (z.copy(), np.linalg.eigvals(M)),
                      record=lambda z, M: (z.copy(), np.linalg.eigvals(M)))
