"""The compiled engine of a coupled system of several degrees of freedom with one mesh
(``engine.coupled``; the equations from ``model.lagrange.reduced_equations``, notebook 11):

    x'' + C̃ x' + K̃ x + a k(τ) f(x₀) = F ĝ + e₀ (−ε''(τ)),   y = (x₀, x₀', x₁, x₁', …),

f the mesh's contact law on each flank (``model.contact``: linear, power or tabulated),

the mesh deflection u = x₀ first (so (u, u') = y[0:2], as in the mesh model), with the
variational equations Φ' = J Φ and the sensitivity S' = J S + ∂g/∂Ω|_θ − g/Ω (or + ĝ for
the load F), J = ∂g/∂y on the contact region.

The method is the mesh engine's (notebook 02): Butcher's 7-stage RK6 (the tableau
generated into ``_rk_stages`` from ``model/rk_tableau.py``) on a fixed grid of N steps
per period; on each step the contact region of the mesh is frozen, a crossing of u = ±1
is located by safeguarded Newton on the sub-step length, the step cut there and resumed on
the new region (f is continuous: the saltation matrix is the identity); extremes of u are
located where u' = 0, and a step whose extremum lies in another region hides a crossing
(a grazing excursion) and is cut there too.  The right-hand side is a loop over the
SymPy-derived matrices: one compiled kernel serves every system (no compilation per
system, so a tolerance study over shaft stiffnesses compiles nothing).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from ..model._generated import excitation
from ..model.contact import law_value
from ._rk_stages import TABLEAU_A, TABLEAU_B, TABLEAU_C, region_of
from .integrator import _hermite_root  # the mesh engine's: one definition

__all__ = ["CoupledParams", "coupled_integrate"]

_A = np.array(TABLEAU_A)
_B = np.array(TABLEAU_B)
_C = np.array(TABLEAU_C)
_S = len(TABLEAU_B)
MAX_EVENTS_PER_STEP = 8
LOCATE_MAX_ITER = 60
_Y, _YN, _KEEP = 0, 1, 2


class CoupledParams(NamedTuple):
    """What the compiled kernel needs (a typed record): the matrices of the reduced
    equation, the load, the coast ratio, Ω and which sensitivity S carries."""

    damping: np.ndarray        # C̃ (nq, nq)
    stiffness: np.ndarray      # K̃ (nq, nq)
    mesh_column: np.ndarray    # a (nq,)
    load_direction: np.ndarray  # ĝ (nq,)
    load: float                # F
    coast_ratio: float         # κ_c
    omega: float               # Ω
    sensitivity_to_load: bool  # S = ∂y/∂F (else ∂y/∂Ω at fixed phase)
    engaged: bool = False      # always on the drive flank (the engaged linear system)
    law: int = 0               # the flanks' contact law (model.contact.LAW_CODES)
    exponent: float = 1.0      # of the power law
    knots: np.ndarray = None   # (m, 3) of the table law: (d, g, g')
    radius: np.ndarray = None  # (2, R): β_r, ψ_r of s(τ) (R = 0: constant radii)


@numba.njit(cache=True)
def radius_terms(theta, om, R, H):
    """(s, s', s'', ε, ε') at mesh phase θ = Ωτ: the radii's common factor
    s = 1 + Σ β_r cos(rθ + ψ_r) and its τ-derivatives, the TE ε = Σ ε_r cos(rθ + ψ_r)
    (H rows 2, 3) and ε'."""
    sv, s1, s2, e0, e1 = 1.0, 0.0, 0.0, 0.0, 0.0
    for i in range(R.shape[1]):
        r = i + 1.0
        if R[0, i] != 0.0:
            c, sn = math.cos(r * theta + R[1, i]), math.sin(r * theta + R[1, i])
            sv += R[0, i] * c
            s1 -= R[0, i] * r * om * sn
            s2 -= R[0, i] * (r * om) ** 2 * c
    for i in range(H.shape[1]):
        r = i + 1.0
        if H[2, i] != 0.0:
            e0 += H[2, i] * math.cos(r * theta + H[3, i])
            e1 -= H[2, i] * r * om * math.sin(r * theta + H[3, i])
    return sv, s1, s2, e0, e1


@numba.njit(cache=True, inline="always")
def _contact(Y, reg, P):
    """(f, f') of the contact law at u = Y[0] on contact region ``reg`` (the force per
    k(τ) and its slope; 0 in the gap)."""
    if reg == 1:
        return law_value(Y[0] - 1.0, P.law, P.exponent, P.knots)
    if reg == -1:
        gc, gpc = law_value(-Y[0] - 1.0, P.law, P.exponent, P.knots)
        return -P.coast_ratio * gc, P.coast_ratio * gpc
    return 0.0, 0.0


@numba.njit(cache=True, inline="always")
def _couple(out, Y, n, nq, vi, i, first, rho, C, K):
    """Φ row vi −= ρ Σ_{j ≥ first} (C̃_ij Φ(x_j') + K̃_ij Φ(x_j)): the coupling of row i's
    variational equation to the coordinates from ``first`` on."""
    for j in range(first, nq):
        cij, kij = rho * C[i, j], rho * K[i, j]
        xj, vj = n + 2 * j * n, n + (2 * j + 1) * n
        for c in range(n):
            out[vi + c] -= cij * Y[vj + c] + kij * Y[xj + c]


@numba.njit(cache=True, inline="always")
def _rhs(Y, n, nv, reg, k, med, dmed, rad, P, out):
    """out[:nv] = the augmented right-hand side at Y on contact region ``reg`` with the
    stiffness k(τ), −ε'' = ``med`` and its Ω-derivative at fixed phase ``dmed``, and
    ``rad`` = ``radius_terms`` (used when the radii vary)."""
    if P.radius.shape[1] > 0:
        _rhs_radii(Y, n, nv, reg, k, med, dmed, rad, P, out)
        return
    nq = n // 2
    C, K, a, g = P.damping, P.stiffness, P.mesh_column, P.load_direction
    f, fp = _contact(Y, reg, P)
    kf = k * fp
    for i in range(nq):
        acc = P.load * g[i] - a[i] * k * f
        if i == 0:
            acc += med
        for j in range(nq):
            acc -= C[i, j] * Y[2 * j + 1] + K[i, j] * Y[2 * j]
        out[2 * i] = Y[2 * i + 1]
        out[2 * i + 1] = acc
    if nv == n:
        return
    for i in range(nq):  # Φ row-major from offset n: Φ[r, c] at n + r n + c (c innermost)
        xi, vi = n + 2 * i * n, n + (2 * i + 1) * n
        aik = a[i] * kf
        for c in range(n):
            out[xi + c] = Y[vi + c]
            out[vi + c] = -aik * Y[n + c]
        _couple(out, Y, n, nq, vi, i, 0, 1.0, C, K)
    if nv == n + n * n:
        return
    base = n + n * n
    for i in range(nq):
        acc = -a[i] * kf * Y[base]
        for j in range(nq):
            acc -= C[i, j] * Y[base + 2 * j + 1] + K[i, j] * Y[base + 2 * j]
        if P.sensitivity_to_load:
            acc += g[i]
        elif i == 0:
            acc += dmed
        out[base + 2 * i] = Y[base + 2 * i + 1]
        out[base + 2 * i + 1] = acc
    if not P.sensitivity_to_load:
        for i in range(n):
            out[base + i] -= out[i] / P.omega


@numba.njit(cache=True)
def _rhs_radii(Y, n, nv, reg, k, med, dmed, rad, P, out):
    """``_rhs`` with time-varying radii (``ReducedEquations``): row i is
    ρ_i (F ĝ_i − shafts) − ρ_i s (a_i k f + C̃_i0 x₀'), ρ₀ = s, ρ_i = 1, and the mesh row
    adds 2 (s'/s)(x₀' + ε') + (s''/s − 2 s'²/s²)(x₀ + ε) − ε''."""
    nq = n // 2
    C, K, a, g = P.damping, P.stiffness, P.mesh_column, P.load_direction
    sv, s1, s2, e0, e1 = rad
    q1, q2 = s1 / sv, s2 / sv - 2.0 * (s1 / sv) ** 2
    f, fp = _contact(Y, reg, P)
    kf = k * fp
    for i in range(nq):
        rho = sv if i == 0 else 1.0
        rest = P.load * g[i]
        for j in range(1, nq):
            rest -= C[i, j] * Y[2 * j + 1] + K[i, j] * Y[2 * j]
        mesh = a[i] * k * f + C[i, 0] * Y[1] + K[i, 0] * Y[0]
        acc = rho * rest - rho * sv * mesh
        if i == 0:
            acc += med + 2.0 * q1 * (Y[1] + e1) + q2 * (Y[0] + e0)
        out[2 * i] = Y[2 * i + 1]
        out[2 * i + 1] = acc
    if nv == n:
        return
    for i in range(nq):  # Φ row-major from offset n: Φ[r, c] at n + r n + c
        rho = sv if i == 0 else 1.0
        xi, vi = n + 2 * i * n, n + (2 * i + 1) * n
        m0, m1 = rho * sv * (a[i] * kf + K[i, 0]), rho * sv * C[i, 0]
        if i == 0:
            m0 -= q2
            m1 -= 2.0 * q1
        for c in range(n):
            out[xi + c] = Y[vi + c]
            out[vi + c] = -m0 * Y[n + c] - m1 * Y[n + n + c]
        _couple(out, Y, n, nq, vi, i, 1, rho, C, K)
    if nv == n + n * n:
        return
    base = n + n * n
    om = P.omega
    for i in range(nq):
        rho = sv if i == 0 else 1.0
        m0, m1 = rho * sv * (a[i] * kf + K[i, 0]), rho * sv * C[i, 0]
        if i == 0:
            m0 -= q2
            m1 -= 2.0 * q1
        acc = -m0 * Y[base] - m1 * Y[base + 1]
        for j in range(1, nq):
            acc -= rho * (C[i, j] * Y[base + 2 * j + 1] + K[i, j] * Y[base + 2 * j])
        if P.sensitivity_to_load:
            acc += rho * g[i]
        elif i == 0:  # at fixed phase s' ∝ Ω, s'' ∝ Ω², ε' ∝ Ω
            acc += dmed + (2.0 * q1 * (Y[1] + e1) + 2.0 * q1 * e1 + 2.0 * q2 * (Y[0] + e0)) / om
        out[base + 2 * i] = Y[base + 2 * i + 1]
        out[base + 2 * i + 1] = acc
    if not P.sensitivity_to_load:
        for i in range(n):
            out[base + i] -= out[i] / om


@numba.njit(cache=True, inline="always")
def _radius_at(theta, om, H, P):
    if P.radius.shape[1] == 0:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    return radius_terms(theta, om, P.radius, H)


@numba.njit(cache=True)
def _substep(tau, h, reg, n, nv, W, H, P, Ks, Yt):
    """One RK6 step of length h from τ on region ``reg``: W[_Y] -> W[_YN] (nv entries)."""
    om = P.omega
    c_prev, k, med, dmed = -1.0, 0.0, 0.0, 0.0
    rad = (1.0, 0.0, 0.0, 0.0, 0.0)
    for s in range(_S):
        for q in range(nv):
            Yt[q] = W[_Y, q]
        for j in range(s):  # the same sums, term by term in j, as y + h Σ_j a_sj k_j
            coef = h * _A[s, j]
            if coef != 0.0:
                for q in range(nv):
                    Yt[q] += coef * Ks[j, q]
        if _C[s] != c_prev:  # stages at one node share its excitation
            c_prev = _C[s]
            k, e, med, dmed, dk, ext = excitation(om * (tau + c_prev * h), om, H)
            rad = _radius_at(om * (tau + c_prev * h), om, H, P)
        _rhs(Yt, n, nv, reg, k, med, dmed, rad, P, Ks[s])
    for q in range(nv):
        W[_YN, q] = W[_Y, q]
    for s in range(_S):
        coef = h * _B[s]
        if coef != 0.0:
            for q in range(nv):
                W[_YN, q] += coef * Ks[s, q]


@numba.njit(cache=True)
def _acceleration(W, row, tau, reg, n, H, P, Ks, Yt):
    """u'' of the state in W[row] at τ (the derivative of u' for locating extrema)."""
    k, e, med, dmed, dk, ext = excitation(P.omega * tau, P.omega, H)
    rad = _radius_at(P.omega * tau, P.omega, H, P)
    for q in range(n):
        Yt[q] = W[row, q]
    _rhs(Yt, n, n, reg, k, med, dmed, rad, P, Ks[_S])
    return Ks[_S, 1]


@numba.njit(cache=True)
def _locate(tau, h, reg, n, nv, W, H, P, Ks, Yt, comp, target, f0, f1, d0, d1):
    """Sub-step length s in (0, h] where component ``comp`` (0: u, 1: u') of the step
    solution equals ``target`` (f0, f1 = value − target at 0 and h, of opposite signs;
    d0, d1 their derivatives): Hermite start, Newton inside a shrinking bracket; the first
    ``nv`` components at s are left in W[_YN]."""
    lo, hi = 0.0, h
    flo = f0
    s = _hermite_root(f0, d0, f1, d1, h)
    for it in range(LOCATE_MAX_ITER):
        _substep(tau, s, reg, n, n, W, H, P, Ks, Yt)
        fs = W[_YN, comp] - target
        if fs == 0.0:
            break
        if (fs > 0.0) == (flo > 0.0):
            lo, flo = s, fs
        else:
            hi = s
        if hi - lo <= 4e-16 * h:
            break
        d = W[_YN, 1] if comp == 0 else _acceleration(W, _YN, tau + s, reg, n, H, P, Ks, Yt)
        snew = s - fs / d if d != 0.0 else 0.5 * (lo + hi)
        if not (lo < snew < hi):
            snew = 0.5 * (lo + hi)
        if abs(snew - s) <= 1e-16 * h:
            break
        s = snew
    if nv > n:
        _substep(tau, s, reg, n, nv, W, H, P, Ks, Yt)
    return s


@numba.njit(cache=True)
def _extremum_at(tau, h, reg, n, W, H, P, Ks, Yt):
    """(sub-step length, u) at u' = 0 inside the step W[_Y] -> W[_YN] (u' changes sign);
    W[_YN] is left as it was."""
    nk = W.shape[1]
    for i in range(nk):
        W[_KEEP, i] = W[_YN, i]
    a0 = _acceleration(W, _Y, tau, reg, n, H, P, Ks, Yt)
    a1 = _acceleration(W, _YN, tau + h, reg, n, H, P, Ks, Yt)
    s_e = _locate(tau, h, reg, n, n, W, H, P, Ks, Yt, 1, 0.0, W[_Y, 1], W[_YN, 1], a0, a1)
    ue = W[_YN, 0]
    for i in range(nk):
        W[_YN, i] = W[_KEEP, i]
    return s_e, ue


@numba.njit(cache=True)
def coupled_integrate(theta0, nper, N, y0, nv, rec_from, want_hist, H, P):
    """``nper`` periods of N grid steps from mesh phase θ0 of the augmented state ``y0``
    (its first ``nv`` entries: the state, Φ row-major, S).

    Returns (y_end[nv], u_max, u_min, poincare[nper+1, n], history[(nper N + 1) or 1,
    1 + n] of (τ, state) at the grid points, n_events)."""
    n = 2 * P.mesh_column.shape[0]
    omega = P.omega
    h = 2.0 * math.pi / omega / N
    tau0 = theta0 / omega
    W = np.zeros((3, nv))
    Ks = np.zeros((_S + 1, nv))
    Yt = np.zeros(nv)
    for i in range(nv):
        W[_Y, i] = y0[i]
    reg = 1 if P.engaged else region_of(W[_Y, 0], W[_Y, 1])
    poinc = np.empty((nper + 1, n))
    for i in range(n):
        poinc[0, i] = W[_Y, i]
    nh = nper * N + 1 if want_hist else 1
    hist = np.empty((nh, 1 + n))
    hist[0, 0] = tau0
    for i in range(n):
        hist[0, 1 + i] = W[_Y, i]
    umax, umin = -np.inf, np.inf
    if rec_from == 0:
        umax = umin = W[_Y, 0]
    nev = 0
    for per in range(nper):
        record = per >= rec_from
        for j in range(N):
            t = tau0 + (per * N + j) * h
            t_end = tau0 + (per * N + j + 1) * h
            nloc = 0
            while True:
                hs = t_end - t
                _substep(t, hs, reg, n, nv, W, H, P, Ks, Yt)
                u1 = W[_YN, 0]
                if P.engaged:  # no contact boundary: accept the step
                    for i in range(nv):
                        W[_Y, i] = W[_YN, i]
                    break
                r1 = 1 if u1 > 1.0 else (-1 if u1 < -1.0 else 0)
                c = 0.0
                s_end, f1 = hs, 0.0
                if r1 != reg and nloc < MAX_EVENTS_PER_STEP:  # crossed u = c in the step
                    c = 1.0 if (reg == 1 or (reg == 0 and u1 > 1.0)) else -1.0
                    s_end, f1 = hs, u1 - c
                elif W[_Y, 1] != 0.0 and (W[_Y, 1] > 0.0) != (W[_YN, 1] > 0.0):
                    # u' changes sign: the extremum; in another region it hides a crossing
                    s_e, ue = _extremum_at(t, hs, reg, n, W, H, P, Ks, Yt)
                    re = 1 if ue > 1.0 else (-1 if ue < -1.0 else 0)
                    if re != reg and nloc < MAX_EVENTS_PER_STEP:
                        c = 1.0 if (reg == 1 or (reg == 0 and ue > 1.0)) else -1.0
                        s_end, f1 = s_e, ue - c
                    elif record:
                        umax = max(umax, ue)
                        umin = min(umin, ue)
                if c == 0.0:  # no crossing: accept the step
                    if r1 != reg:
                        reg = region_of(W[_YN, 0], W[_YN, 1])
                    for i in range(nv):
                        W[_Y, i] = W[_YN, i]
                    break
                f0 = W[_Y, 0] - c
                if f0 == 0.0:  # starts on the boundary u = c and ends beyond it
                    v0, v1 = W[_Y, 1], W[_YN, 1]
                    if v0 != 0.0 and (v0 > 0.0) != (v1 > 0.0) and nloc < MAX_EVENTS_PER_STEP:
                        # a short excursion that returns within the step: advance to its
                        # extremum; the return crossing is located from there
                        s_e, ue = _extremum_at(t, hs, reg, n, W, H, P, Ks, Yt)
                        _substep(t, s_e, reg, n, nv, W, H, P, Ks, Yt)
                        if record:
                            umax = max(umax, W[_YN, 0])
                            umin = min(umin, W[_YN, 0])
                        for i in range(nv):
                            W[_Y, i] = W[_YN, i]
                        t = t + s_e
                        nloc += 1
                        continue
                    reg = r1 if r1 != reg else (1 - abs(reg)) * (1 if c > 0 else -1)
                    nloc += 1
                    continue
                d1 = W[_YN, 1] if s_end == hs else 0.0
                s = _locate(t, s_end, reg, n, nv, W, H, P, Ks, Yt, 0, c, f0, f1, W[_Y, 1],
                            d1)
                if record:  # an extremum before the crossing
                    v0, v1 = W[_Y, 1], W[_YN, 1]
                    if v0 != 0.0 and (v0 > 0.0) != (v1 > 0.0):
                        s_e, ue = _extremum_at(t, s, reg, n, W, H, P, Ks, Yt)
                        umax = max(umax, ue)
                        umin = min(umin, ue)
                for i in range(nv):
                    W[_Y, i] = W[_YN, i]
                W[_Y, 0] = c
                t = t + s
                if c > 0.0:
                    reg = 1 if W[_Y, 1] > 0.0 else 0
                else:
                    reg = -1 if W[_Y, 1] < 0.0 else 0
                nev += 1
                nloc += 1
            if record:
                umax = max(umax, W[_Y, 0])
                umin = min(umin, W[_Y, 0])
            if want_hist:
                kk = per * N + j + 1
                hist[kk, 0] = t_end
                for i in range(n):
                    hist[kk, 1 + i] = W[_Y, i]
        for i in range(n):
            poinc[per + 1, i] = W[_Y, i]
    return W[_Y].copy(), umax, umin, poinc, hist, nev


@numba.njit(cache=True)
def coupled_free_extremum(tau, y, reg, h, nmax, H, P):
    """(τ_e, u_e): the first extremum (u' = 0) of the dynamics of contact region ``reg``
    (kept throughout: no switching, as the grazing corners need it) from the state ``y``
    (n entries) at τ, in RK6 steps of h; (nan, nan) if u' keeps its sign for ``nmax``
    steps.  The coupled form of ``engine._extrema.free_extremum``."""
    n = y.shape[0]
    W = np.zeros((3, n))
    Ks = np.zeros((_S + 1, n))
    Yt = np.zeros(n)
    for i in range(n):
        W[_Y, i] = y[i]
    for k in range(nmax):
        _substep(tau, h, reg, n, n, W, H, P, Ks, Yt)
        v0, v1 = W[_Y, 1], W[_YN, 1]
        if v0 != 0.0 and (v0 > 0.0) != (v1 > 0.0):
            s_e, ue = _extremum_at(tau, h, reg, n, W, H, P, Ks, Yt)
            return tau + s_e, ue
        for i in range(n):
            W[_Y, i] = W[_YN, i]
        tau += h
    return math.nan, math.nan
