"""Event-located fixed-step integration of the mesh model, its monodromy and Ω-sensitivity.

Integrates, over ``n`` excitation periods from mesh phase θ0 (τ0 = θ0/Ω),

    y' = g(y, τ),  y = (u, u'),        Φ' = J Φ,        S' = J S + ∂g/∂Ω|_θ − g/Ω

with Butcher's explicit 7-stage Runge–Kutta method of order 6 (rational coefficients) on a
**fixed grid of N steps per period**.  On each step the contact region (drive contact
u > 1, gap, coast contact u < −1) is frozen and f is evaluated on that linear piece,
extended past the kink; when the step ends in another region the crossing of u = ±1 is
located by a safeguarded Newton iteration on the sub-step length, the step is cut there
and resumed on the new region up to the same grid point.  f is continuous, so the state,
Φ and S carry over unchanged (the saltation matrix is the identity, notebook 02).

Why a fixed grid: the flow map s ↦ y(T; s) is then a smooth function of s and Ω (the only
non-smoothness is physical, at grazing), so Newton shooting converges quadratically down
to round-off and the variational Φ is the exact derivative of the discrete map up to the
truncation error.  Adaptive error control would make the map noisy at the 1e-10 level.
Extremes of u are located where u' = 0 within a step (periods ≥ ``record_from``), so u_max and
u_min are as accurate as the orbit.  See notebook 02 for the accuracy study.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from ._generated import (backlash_piece, backlash_piece_slope, excitation, state_dOmega,
                         state_jacobian, state_rhs)

__all__ = ["flow", "flow_many", "default_steps", "Flow", "region_of"]

# Butcher (1964) 7-stage, order-6 explicit Runge–Kutta tableau.
_C = np.array([0.0, 1 / 3, 2 / 3, 1 / 3, 1 / 2, 1 / 2, 1.0])
_A = np.array([
    [0, 0, 0, 0, 0, 0, 0],
    [1 / 3, 0, 0, 0, 0, 0, 0],
    [0, 2 / 3, 0, 0, 0, 0, 0],
    [1 / 12, 1 / 3, -1 / 12, 0, 0, 0, 0],
    [-1 / 16, 9 / 8, -3 / 16, -3 / 8, 0, 0, 0],
    [0, 9 / 8, -3 / 8, -3 / 4, 1 / 2, 0, 0],
    [9 / 44, -9 / 11, 63 / 44, 18 / 11, 0, -16 / 11, 0],
], dtype=np.float64)
_B = np.array([11 / 120, 0, 27 / 40, 27 / 40, -4 / 15, -4 / 15, 11 / 120])
H_MAX = 0.06  # default largest step in τ (error ~1e-12 per period, notebook 02)

NV_STATE, NV_MONODROMY, NV_SENSITIVITY = 2, 6, 8
NAIVE = 9  # pseudo-region: switch f per stage value, no event location (accuracy study)


@numba.njit(cache=True)
def region_of(u, v):
    """Contact region of a state: +1 drive contact, 0 gap, -1 coast contact.

    On a boundary the direction of motion decides."""
    if u > 1.0 or (u == 1.0 and v > 0.0):
        return 1
    if u < -1.0 or (u == -1.0 and v < 0.0):
        return -1
    return 0


# Work-array rows used by the stepping kernels (one 2-D array keeps call overhead low).
_Y, _YT, _YN, _KEEP, _K0 = 0, 1, 2, 3, 4


@numba.njit(cache=True)
def _excite(tau, H, P):
    """(k, force, d force/dΩ, dk/dΩ) at time τ, force = F − e'' + external force.

    H rows: α, φ, ε, ψ, Fa, χ (zero-padded); P = (Ω, ζ, F, κ_c)."""
    omega = P[0]
    k, e, med, dmed, dk, ext = excitation(omega * tau, omega, H)
    return k, P[2] + med + ext, dmed, dk


@numba.njit(cache=True)
def _rhs(y0, y1, y2, y3, y4, y5, y6, y7, reg, nv, omega, zeta, kc, k, force, dforce, dk,
         sens_load):
    """Right-hand side of state (+ variational Φ' = JΦ, + sensitivity
    S' = J S + ∂g/∂Ω|_θ − g/Ω) on contact region ``reg``, from the generated kernels."""
    if reg == NAIVE:  # no event location: f and f' evaluated at the stage value itself
        reg = 1 if y0 > 1.0 else (-1 if y0 < -1.0 else 0)
    fu = backlash_piece(y0, reg, kc)
    du, dv = state_rhs(y0, y1, zeta, k, force, fu)
    if nv <= 2:
        return du, dv, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    j00, j01, j10, j11 = state_jacobian(zeta, k, backlash_piece_slope(reg, kc))
    p00 = j00 * y2 + j01 * y4
    p01 = j00 * y3 + j01 * y5
    p10 = j10 * y2 + j11 * y4
    p11 = j10 * y3 + j11 * y5
    if nv <= 6:
        return du, dv, p00, p01, p10, p11, 0.0, 0.0
    if sens_load:  # ∂g/∂F = (0, 1), no time rescaling
        return du, dv, p00, p01, p10, p11, j00 * y6 + j01 * y7, j10 * y6 + j11 * y7 + 1.0
    g0, g1 = state_dOmega(dk, dforce, fu)
    return (du, dv, p00, p01, p10, p11, j00 * y6 + j01 * y7 + g0 - du / omega,
            j10 * y6 + j11 * y7 + g1 - dv / omega)


@numba.njit(cache=True)
def _step(tau, h, reg, nv, W, tab, jrow, H, P):
    """One RK6 step of length h from τ on region ``reg``: W[_Y] -> W[_YN].

    Excitation values come from the precomputed grid table ``tab[jrow]`` when jrow ≥ 0
    (full grid steps), else are evaluated directly (event-shortened sub-steps)."""
    omega, zeta, kc, sens_load = P[0], P[1], P[3], P[4] != 0.0
    for s in range(7):
        # all six earlier stages, zero coefficients included: no branches in the loop
        # (the K rows are always finite: zero-initialised, then overwritten)
        a0, a1, a2, a3, a4, a5 = _A[s, 0], _A[s, 1], _A[s, 2], _A[s, 3], _A[s, 4], _A[s, 5]
        for i in range(nv):
            W[_YT, i] = W[_Y, i] + h * (a0 * W[_K0, i] + a1 * W[_K0 + 1, i]
                                        + a2 * W[_K0 + 2, i] + a3 * W[_K0 + 3, i]
                                        + a4 * W[_K0 + 4, i] + a5 * W[_K0 + 5, i])
        if jrow >= 0:
            k, force, dforce, dk = tab[jrow, s, 0], tab[jrow, s, 1], tab[jrow, s, 2], \
                tab[jrow, s, 3]
        else:
            k, force, dforce, dk = _excite(tau + _C[s] * h, H, P)
        d = _rhs(W[_YT, 0], W[_YT, 1], W[_YT, 2], W[_YT, 3], W[_YT, 4], W[_YT, 5],
                 W[_YT, 6], W[_YT, 7], reg, nv, omega, zeta, kc, k, force, dforce, dk,
                 sens_load)
        for i in range(nv):
            W[_K0 + s, i] = d[i]
    b0, b2, b3, b4, b5, b6 = _B[0], _B[2], _B[3], _B[4], _B[5], _B[6]  # _B[1] = 0
    for i in range(nv):
        W[_YN, i] = W[_Y, i] + h * (b0 * W[_K0, i] + b2 * W[_K0 + 2, i] + b3 * W[_K0 + 3, i]
                                    + b4 * W[_K0 + 4, i] + b5 * W[_K0 + 5, i]
                                    + b6 * W[_K0 + 6, i])


@numba.njit(cache=True)
def _locate(tau, h, reg, nv, W, tab, H, P, comp, target, f0, f1):
    """Sub-step length s in (0, h] where component ``comp`` (0: u, 1: u') of the step
    solution equals ``target``; f0, f1 = value − target at s = 0 and s = h (opposite
    signs).  Newton on s with the derivative of that component (u' or u''), kept inside a
    shrinking bracket by bisection.  Leaves the state at s in W[_YN]."""
    lo, hi = 0.0, h
    flo = f0
    s = h * f0 / (f0 - f1)  # secant start
    for it in range(60):
        _step(tau, s, reg, nv, W, tab, -1, H, P)
        fs = W[_YN, comp] - target
        if fs == 0.0:
            break
        if (fs > 0.0) == (flo > 0.0):
            lo, flo = s, fs
        else:
            hi = s
        if hi - lo <= 4e-16 * h:
            break
        k, force, dforce, dk = _excite(tau + s, H, P)
        d = _rhs(W[_YN, 0], W[_YN, 1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, reg, 2, P[0], P[1], P[3],
                 k, force, dforce, dk, False)
        snew = s - fs / d[comp] if d[comp] != 0.0 else 0.5 * (lo + hi)
        if not (lo < snew < hi):
            snew = 0.5 * (lo + hi)
        if abs(snew - s) <= 1e-16 * h:
            s = snew
            _step(tau, s, reg, nv, W, tab, -1, H, P)
            break
        s = snew
    return s


@numba.njit(cache=True)
def _locate_extremum(tau, h, reg, W, tab, H, P):
    """For a step W[_Y] -> W[_YN] over which u' changes sign: (sub-step length, u) at
    u' = 0.  W[_YN] is left as it was."""
    for i in range(8):
        W[_KEEP, i] = W[_YN, i]
    s_e = _locate(tau, h, reg, 2, W, tab, H, P, 1, 0.0, W[_Y, 1], W[_YN, 1])
    ue = W[_YN, 0]
    for i in range(8):
        W[_YN, i] = W[_KEEP, i]
    return s_e, ue


@numba.njit(cache=True)
def _extremum(tau, h, reg, W, tab, H, P, umax, umin):
    """(umax, umin) updated with the extremum inside the step just taken, if u' changes
    sign over it."""
    v0, v1 = W[_Y, 1], W[_YN, 1]
    if v0 == 0.0 or (v0 > 0.0) == (v1 > 0.0):
        return umax, umin
    s_e, u = _locate_extremum(tau, h, reg, W, tab, H, P)
    return max(umax, u), min(umin, u)


@numba.njit(cache=True)
def _integrate(theta0, nper, N, y0, nv, rec_from, want_hist, H, P):
    """Core loop over ``nper`` periods of N grid steps from phase θ0.

    Returns (y_end[8], region_end, u_max, u_min, poincare[nper+1, 2],
    history[(nper*N+1) or 1, 3], n_events)."""
    omega = P[0]
    T = 2.0 * math.pi / omega
    h = T / N
    tau0 = theta0 / omega
    # excitation at every stage node of the grid: identical in every period.  The seven
    # stages use only the nodes 0, 1/3, 2/3, 1/2 and 1 of a step (node 1 = node 0 of the
    # next step), so four evaluations per step fill the table.
    tab = np.empty((N, 7, 4))
    for j in range(N + 1):
        k, force, dforce, dk = _excite(tau0 + j * h, H, P)
        for q, v in enumerate((k, force, dforce, dk)):
            if j < N:
                tab[j, 0, q] = v
            if j > 0:
                tab[j - 1, 6, q] = v
        if j == N:
            break
        for node, first, second in ((_C[1], 1, 3), (_C[2], 2, 2), (_C[4], 4, 5)):
            k, force, dforce, dk = _excite(tau0 + (j + node) * h, H, P)
            for q, v in enumerate((k, force, dforce, dk)):
                tab[j, first, q] = v
                tab[j, second, q] = v
    W = np.zeros((_K0 + 7, 8))
    for i in range(nv):
        W[_Y, i] = y0[i]
    locate = P[5] == 0.0
    reg = region_of(W[_Y, 0], W[_Y, 1]) if locate else NAIVE
    poinc = np.empty((nper + 1, 2))
    poinc[0, 0] = W[_Y, 0]
    poinc[0, 1] = W[_Y, 1]
    nh = nper * N + 1 if want_hist else 1
    hist = np.empty((nh, 3))
    hist[0, 0] = tau0
    hist[0, 1] = W[_Y, 0]
    hist[0, 2] = W[_Y, 1]
    umax = -np.inf
    umin = np.inf
    if rec_from == 0:
        umax = W[_Y, 0]
        umin = W[_Y, 0]
    nev = 0
    for per in range(nper):
        record = per >= rec_from
        for j in range(N):
            t = tau0 + (per * N + j) * h
            t_end = tau0 + (per * N + j + 1) * h
            nloc = 0
            while True:
                hs = t_end - t
                _step(t, hs, reg, nv, W, tab, j if nloc == 0 else -1, H, P)
                u1 = W[_YN, 0]
                r1 = 1 if u1 > 1.0 else (-1 if u1 < -1.0 else 0)
                if not locate:
                    r1 = NAIVE
                c = 0.0
                if r1 != reg and nloc < 8:
                    # a boundary u = c was crossed inside the step
                    if reg == 1:
                        c = 1.0
                    elif reg == -1:
                        c = -1.0
                    else:
                        c = 1.0 if u1 > 1.0 else -1.0
                    s_end, f1 = hs, u1 - c
                elif locate and W[_Y, 1] != 0.0 and (W[_Y, 1] > 0.0) != (W[_YN, 1] > 0.0):
                    # u' changes sign: locate the extremum; if it lies in another region the
                    # step hides a crossing and return (grazing excursion), else record it
                    s_e, ue = _locate_extremum(t, hs, reg, W, tab, H, P)
                    re = 1 if ue > 1.0 else (-1 if ue < -1.0 else 0)
                    if re != reg and nloc < 8:
                        c = 1.0 if (reg == 1 or (reg == 0 and ue > 1.0)) else -1.0
                        s_end, f1 = s_e, ue - c
                    elif record:
                        umax = max(umax, ue)
                        umin = min(umin, ue)
                if c == 0.0:  # no crossing: accept the step
                    if r1 != reg:
                        reg = region_of(W[_YN, 0], W[_YN, 1])
                    if record and not locate:
                        umax, umin = _extremum(t, hs, reg, W, tab, H, P, umax, umin)
                    for i in range(nv):
                        W[_Y, i] = W[_YN, i]
                    break
                f0 = W[_Y, 0] - c
                if f0 == 0.0:  # starts on the boundary and returns: near-grazing excursion
                    reg = r1 if r1 != reg else (1 - abs(reg)) * (1 if c > 0 else -1)
                    nloc += 1
                    continue
                s = _locate(t, s_end, reg, nv, W, tab, H, P, 0, c, f0, f1)
                if record:
                    umax, umin = _extremum(t, s, reg, W, tab, H, P, umax, umin)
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
                hist[kk, 1] = W[_Y, 0]
                hist[kk, 2] = W[_Y, 1]
        poinc[per + 1, 0] = W[_Y, 0]
        poinc[per + 1, 1] = W[_Y, 1]
    y = W[_Y].copy()
    return y, reg, umax, umin, poinc, hist, nev


def default_steps(omega: float, harmonics: int = 1, h_max: float = H_MAX) -> int:
    """Grid steps per excitation period: N = max(48 r_max, 2π/(Ω h_max)), rounded up to a
    multiple of 8 (so that N changes rarely along a branch)."""
    n = max(48 * harmonics, 2 * math.pi / (omega * h_max))
    return int(8 * math.ceil(n / 8))


class Flow(NamedTuple):
    """Result of ``flow``: end state, monodromy Φ (2x2), Ω-sensitivity S (2,), located
    u extremes over the recorded periods, stroboscopic samples, history (τ, u, u')."""

    state: np.ndarray
    monodromy: np.ndarray | None
    sensitivity: np.ndarray | None
    u_max: float
    u_min: float
    poincare: np.ndarray
    history: np.ndarray | None
    events: int
    steps_per_period: int


def pack(model, omega, sensitivity_to="omega", locate_events=True):
    """(H, P) arrays of the kernels: H = ``model.harmonic_table()``,
    P = (Ω, ζ, F, κ_c, 1 if the sensitivity is ∂y/∂F else 0 for ∂y/∂Ω,
    0 to locate the crossings of u = ±1 else 1)."""
    if sensitivity_to not in ("omega", "load"):
        raise ValueError(f"sensitivity_to must be 'omega' or 'load', got {sensitivity_to!r}")
    return model.harmonic_table(), np.array([float(omega), model.zeta, model.load,
                                             model.coast_ratio,
                                             1.0 if sensitivity_to == "load" else 0.0,
                                             0.0 if locate_events else 1.0])


def _check_omega(omega):
    omega = float(omega)
    if not math.isfinite(omega) or omega <= 0:
        raise ValueError(f"omega (frequency ratio Ω = ω_mesh/ω_n) must be finite and > 0, "
                         f"got {omega!r}")
    return omega


def flow(model, omega, state, periods=1, phase=0.0, variational=False, sensitivity=False,
         steps_per_period=None, record_from=0, history=False, sensitivity_to="omega",
         locate_events=True) -> Flow:
    """Integrate ``periods`` excitation periods of ``model`` at frequency ratio ``omega``.

    ``state`` = (u, u') at mesh phase ``phase`` [rad].  ``variational`` adds the monodromy
    (Φ after ``periods`` periods), ``sensitivity`` adds ∂y/∂Ω at fixed phase (or ∂y/∂F
    with ``sensitivity_to="load"``).  u_max/u_min are located (u' = 0) over periods
    ``record_from`` … ``periods``.  ``locate_events=False`` switches f per stage value
    without locating the kinks (only for the accuracy study of notebook 02: it loses the
    method's order).
    """
    omega = _check_omega(omega)
    periods = int(periods)
    if periods < 1:
        raise ValueError(f"periods must be ≥ 1, got {periods}")
    s0 = np.asarray(state, dtype=float).reshape(-1)
    if s0.shape != (2,) or not np.all(np.isfinite(s0)):
        raise ValueError(f"state must be two finite numbers (u, u'), got {state!r}")
    N = int(steps_per_period or default_steps(omega, model.harmonics))
    nv = NV_SENSITIVITY if sensitivity else (NV_MONODROMY if variational else NV_STATE)
    y0 = np.zeros(8)
    y0[:2] = s0
    if nv > 2:
        y0[2], y0[5] = 1.0, 1.0
    y, _, umax, umin, poinc, hist, nev = _integrate(
        float(phase), periods, N, y0, nv, int(record_from), bool(history),
        *pack(model, omega, sensitivity_to, locate_events))
    return Flow(state=y[:2].copy(),
                monodromy=y[2:6].reshape(2, 2).copy() if nv > 2 else None,
                sensitivity=y[6:8].copy() if nv > 6 else None,
                u_max=float(umax), u_min=float(umin), poincare=poinc,
                history=hist if history else None, events=int(nev), steps_per_period=N)


@numba.njit(cache=True, parallel=True)
def _many(omegas, states, nper, Ns, rec_from, H, P0):
    n = omegas.shape[0]
    ends = np.empty((n, 2))
    ext = np.empty((n, 2))
    poinc = np.empty((n, nper + 1, 2))
    for i in prange(n):
        P = P0.copy()
        P[0] = omegas[i]
        y0 = np.zeros(8)
        y0[0] = states[i, 0]
        y0[1] = states[i, 1]
        y, reg, umax, umin, pc, hist, nev = _integrate(0.0, nper, Ns[i], y0, 2, rec_from,
                                                       False, H, P)
        ends[i, 0] = y[0]
        ends[i, 1] = y[1]
        ext[i, 0] = umax
        ext[i, 1] = umin
        poinc[i] = pc
    return ends, ext, poinc


def flow_many(model, omega, states, periods=100, record_from=None, steps_per_period=None):
    """Integrate many independent trajectories in parallel (numba ``prange``).

    ``omega``: scalar or one value per trajectory; ``states``: (n, 2) initial states at
    phase 0.  Returns (end states (n, 2), located (u_max, u_min) over the recorded periods
    (n, 2), stroboscopic samples (n, periods + 1, 2)).
    """
    states = np.ascontiguousarray(np.atleast_2d(np.asarray(states, dtype=float)))
    n = states.shape[0]
    om = np.broadcast_to(np.asarray(omega, dtype=float), (n,)).copy()
    for w in np.unique(om):
        _check_omega(w)
    if steps_per_period is None:
        Ns = np.array([default_steps(w, model.harmonics) for w in om], dtype=np.int64)
    else:
        Ns = np.full(n, int(steps_per_period), dtype=np.int64)
    rec = int(periods) - 1 if record_from is None else int(record_from)
    H, P = pack(model, 1.0)
    return _many(om, states, int(periods), Ns, rec, H, P)
