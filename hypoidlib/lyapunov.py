"""Lyapunov exponents from the variational equations (notebook 07).

Over each excitation period the tangent map Φ_k (the one-period monodromy at the current
state) is applied to an orthonormal frame and re-orthonormalised (QR, Gram–Schmidt in 2-D):

    λ_i = lim (1/(n T)) Σ_k log r_ii^(k)        [per unit nondimensional time τ]

Identities: λ₁ + λ₂ = −2ζ exactly (tr J = −2ζ); on a stable periodic orbit with complex
multipliers λ₁ = λ₂ = −ζ; λ₁ > 0 signals chaos.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from .integrate import NV_MONODROMY, _integrate, default_steps, pack

__all__ = ["lyapunov_exponents", "lyapunov_spectrum"]


@numba.njit(cache=True)
def _lyap_core(s0, transient, periods, N, H, P):
    T = 2.0 * math.pi / P[0]
    y0 = np.zeros(8)
    y0[0] = s0[0]
    y0[1] = s0[1]
    if transient > 0:
        y, reg, a, b, pc, hist, nev = _integrate(0.0, transient, N, y0, 2, transient, False,
                                                 H, P)
        y0[0] = y[0]
        y0[1] = y[1]
    q00, q01, q10, q11 = 1.0, 0.0, 0.0, 1.0
    s1 = 0.0
    s2 = 0.0
    run1 = np.empty(periods)
    for k in range(periods):
        y0[2] = 1.0
        y0[3] = 0.0
        y0[4] = 0.0
        y0[5] = 1.0
        y, reg, a, b, pc, hist, nev = _integrate(0.0, 1, N, y0, NV_MONODROMY, 1, False, H, P)
        m00, m01, m10, m11 = y[2], y[3], y[4], y[5]
        # A = M Q, then QR by Gram–Schmidt
        a00 = m00 * q00 + m01 * q10
        a10 = m10 * q00 + m11 * q10
        a01 = m00 * q01 + m01 * q11
        a11 = m10 * q01 + m11 * q11
        r11 = math.sqrt(a00 * a00 + a10 * a10)
        q00, q10 = a00 / r11, a10 / r11
        r12 = q00 * a01 + q10 * a11
        b0, b1 = a01 - r12 * q00, a11 - r12 * q10
        r22 = math.sqrt(b0 * b0 + b1 * b1)
        q01, q11 = b0 / r22, b1 / r22
        s1 += math.log(r11)
        s2 += math.log(r22)
        run1[k] = s1 / ((k + 1) * T)
        y0[0] = y[0]
        y0[1] = y[1]
    return s1 / (periods * T), s2 / (periods * T), run1, y0[:2].copy()


@numba.njit(cache=True, parallel=True)
def _lyap_many(omegas, s0s, transient, periods, Ns, H, P0):
    n = omegas.shape[0]
    out = np.empty((n, 2))
    for i in prange(n):
        P = P0.copy()
        P[0] = omegas[i]
        l1, l2, run, end = _lyap_core(s0s[i], transient, periods, Ns[i], H, P)
        out[i, 0] = l1
        out[i, 1] = l2
    return out


def lyapunov_exponents(model, omega, state=None, transient=200, periods=500,
                       steps_per_period=None, running=False):
    """(λ₁, λ₂) per unit τ at frequency ratio ``omega`` after ``transient`` periods,
    averaged over ``periods`` periods; with ``running=True`` also the running estimate of
    λ₁ after each period (to judge convergence)."""
    omega = float(omega)
    if not omega > 0:
        raise ValueError(f"omega must be > 0, got {omega!r}")
    if int(periods) < 1 or int(transient) < 0:
        raise ValueError("periods must be ≥ 1 and transient ≥ 0")
    N = int(steps_per_period or default_steps(omega, model.harmonics))
    s0 = np.array([1.0 + model.load, 0.0]) if state is None else np.asarray(state, float)
    H, P = pack(model, omega)
    l1, l2, run, end = _lyap_core(s0, int(transient), int(periods), N, H, P)
    return (l1, l2, run) if running else (l1, l2)


def lyapunov_spectrum(model, omega, states=None, transient=200, periods=500,
                      steps_per_period=None):
    """(n, 2) Lyapunov exponents over a frequency grid, in parallel (numba prange); each
    frequency starts from ``states[i]`` (default the static equilibrium)."""
    om = np.asarray(omega, dtype=float).reshape(-1)
    if np.any(~(om > 0)):
        raise ValueError("omega must be a grid of frequency ratios > 0")
    if states is None:
        states = np.tile([1.0 + model.load, 0.0], (len(om), 1))
    Ns = np.array([int(steps_per_period or default_steps(w, model.harmonics)) for w in om],
                  dtype=np.int64)
    H, P = pack(model, 1.0)
    return _lyap_many(om, np.ascontiguousarray(states, dtype=float), int(transient),
                      int(periods), Ns, H, P)
