"""The engine: the one module that knows the kernel parameters, the layout of the augmented
state, the step policy and the default start, and that evaluates the period map.

Over ``n`` excitation periods from mesh phase θ0 (τ0 = θ0/Ω) it integrates

    y' = g(y, τ),  y = (u, u'),        Φ' = J Φ,        S' = J S + ∂g/∂Ω|_θ − g/Ω

(or S' = J S + ∂g/∂F for the load), i.e. φ(s), the monodromy M = ∂φ/∂s, the parameter
sensitivity ∂φ/∂λ and the located extremes of u, for one state (``flow``) or for many
(``flow_many``, and the compiled chains of ``sweep``/``lyapunov``).  The right-hand sides
are the generated kernels of ``hypoidlib/model/_generated.py`` (notebook 01).

Method (notebook 02): Butcher's explicit 7-stage Runge–Kutta method of order 6 (its tableau
in ``rk_tableau.py``, the stages unrolled from it into the generated ``_rk_stages.py``) on a
**fixed grid of N steps per period**.  On each step the contact region (drive contact
u > 1, gap, coast contact u < −1) is frozen and f is evaluated on that linear piece; when
the step ends in another region the crossing of u = ±1 is located by a safeguarded Newton
iteration on the sub-step length, the step is cut there and resumed on the new region.
f is continuous, so y, Φ and S carry over unchanged (the saltation matrix is the identity).
Extremes of u are located where u' = 0 within a step, so u_max and u_min are as accurate
as the orbit.  A fixed grid makes s ↦ φ(s) smooth (Newton converges to round-off) and Φ the
exact derivative of the discrete map.

Speed: the excitation at the stage nodes depends on the mesh phase only (−e'' = Ω² ẽ), so
its table is cached per grid; at a fixed Ω and many periods, the RK step of each contact
region is an affine map y ↦ R y + c (the system is linear on each region), computed once
per grid step and region and reused in every period.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from ._runtime import parallel
from ..model import validation as check
from ..model._generated import excitation, excitation_in_phase
from ..model.mesh import mesh_force_value
from ._rk_stages import NODES, g2, region_of, rk2, rk8, rk8_switching

__all__ = ["flow", "flow_many", "default_steps", "Flow", "FlowBatch", "region_of",
           "KernelParams", "kernel_params", "PeriodMap", "period_map", "PeriodMapBatch",
           "period_map_many", "orbit_forces", "default_start", "steps_for", "phase_table",
           "MeshMap", "shooting_map",
           "STATE", "MONODROMY", "SENSITIVITY", "H_MAX", "SWEEP_H_MAX"]

# ---------------------------------------------------------------------------------------
# Named parameters, state layout, step policy, default start
# ---------------------------------------------------------------------------------------


class KernelParams(NamedTuple):
    """The scalars the compiled kernels need (a typed record; numba passes it by value)."""

    omega: float                 # frequency ratio Ω
    zeta: float                  # damping ratio ζ
    load: float                  # mean load F
    coast_ratio: float           # κ_c
    sensitivity_to_load: bool    # S = ∂y/∂F instead of ∂y/∂Ω
    locate_events: bool          # locate the crossings of u = ±1 (False: accuracy study)


def kernel_params(model, omega=1.0, sensitivity_to="omega", locate_events=True,
                  load=None) -> KernelParams:
    """The ``KernelParams`` of ``model`` at frequency ratio ``omega`` (and mean ``load``,
    default the model's)."""
    if sensitivity_to not in ("omega", "load"):
        raise ValueError(f"sensitivity_to must be 'omega' or 'load', got {sensitivity_to!r}")
    return KernelParams(float(omega), float(model.zeta),
                        float(model.load if load is None else load),
                        float(model.coast_ratio), sensitivity_to == "load",
                        bool(locate_events))


@numba.njit(cache=True)
def at_omega(P, omega):
    """The record ``P`` at another frequency ratio (inside compiled loops)."""
    return KernelParams(omega, P.zeta, P.load, P.coast_ratio, P.sensitivity_to_load,
                        P.locate_events)


@numba.njit(cache=True)
def at_load(P, load):
    """The record ``P`` at another mean load (inside compiled loops)."""
    return KernelParams(P.omega, P.zeta, load, P.coast_ratio, P.sensitivity_to_load,
                        P.locate_events)


# Augmented state y = (u, u', Φ00, Φ01, Φ10, Φ11, S0, S1): its named parts and lengths.
STATE = slice(0, 2)
MONODROMY = slice(2, 6)
SENSITIVITY = slice(6, 8)
NV_STATE, NV_MONODROMY, NV_SENSITIVITY = 2, 6, 8
NAIVE = 9  # pseudo-region: switch f per stage value, no event location (accuracy study)

H_MAX = 0.06        # largest step in τ for orbits (error ~1e-12 per period, notebook 02)
SWEEP_H_MAX = 0.1   # largest step in τ for sweeps (transients need less than orbits)
STEPS_PER_HARMONIC = 48  # at least this many steps per period of the highest harmonic
MAX_EVENTS_PER_STEP = 8  # crossings located within one grid step (then the step is taken)
LOCATE_MAX_ITER = 60     # Newton/bisection iterations to locate a crossing or extremum
PROPAGATE_FROM_PERIODS = 3  # reuse per-step affine propagators from this many periods on
MAX_HISTORY = 50_000_000  # samples of a recorded history (3 floats each)
EXTREMUM_MARGIN = 2.0    # |u_extremum − u_endpoint| ≤ this × h (|u'₀| + |u'₁|) (skip test)


def default_steps(omega: float, harmonics: int = 1, h_max: float = H_MAX) -> int:
    """Grid steps per excitation period: N = max(48 r_max, 2π/(Ω h_max)), rounded up to a
    multiple of 8 (so that N changes rarely along a branch).

    What it buys, per domain (against 4× the grid; relative to max(1, |value|); measured
    and tested, docs/validation.md §6.13): for a stiffness variation Σ|α_r| ≤ 0.3 (the
    seed's), 1e-9 in a periodic orbit's phase-0 state and located extremes and 1e-8 in its
    multipliers; for Σ|α_r| up to 0.95, 1e-8 and 2e-7.  Both hold away from folds and
    grazings: near a fold the error of a fixed point is amplified by 1/min|1 − μ| (4e-7 at
    min|1 − μ| = 0.02, α = 0.6), and near a grazing (a global or local extremum of u at
    ±1, where the monodromy varies like the square root of the grazing depth) the
    multipliers are good to about 1e-6 only."""
    n = max(STEPS_PER_HARMONIC * harmonics, 2 * math.pi / (omega * h_max))
    return int(8 * math.ceil(n / 8))


def steps_for(model, omega, steps_per_period=None, h_max=H_MAX) -> int:
    """The step policy: ``steps_per_period`` when given, else ``default_steps``; a system
    with a policy of its own (``model.steps(omega)``, e.g. ``SystemModel``: its fastest
    mode resolved) decides itself."""
    if steps_per_period is None:
        own = getattr(model, "steps", None)
        if own is not None:
            return own(omega)
        return default_steps(omega, model.harmonics, h_max)
    return int(steps_per_period)


def default_start(model) -> np.ndarray:
    """The static equilibrium (u, u') = (1 + F, 0): the default initial state (a
    ValueError naming ``load`` when 1 + F exceeds ``STATE_MAX``); a system of several
    states gives its own (``model.default_start()``)."""
    own = getattr(model, "default_start", None)
    if own is not None:
        return own()
    if not 1.0 + model.load <= check.STATE_MAX:
        raise ValueError(f"load = {model.load:g} is too large: the static equilibrium "
                         f"u = 1 + F = {1.0 + model.load:g} is beyond |u| ≤ "
                         f"{check.STATE_MAX:g} half backlashes (the start states that can "
                         "be integrated without overflow)")
    return np.array([1.0 + model.load, 0.0])


@numba.njit(cache=True)
def start_vector(u, v, nv):
    """The augmented initial vector: state (u, u'), Φ = I (nv ≥ 6), S = 0."""
    y0 = np.zeros(8)
    y0[0] = u
    y0[1] = v
    if nv > NV_STATE:
        y0[2] = 1.0
        y0[5] = 1.0
    return y0


def augmented_start(state, nv) -> np.ndarray:
    """``start_vector`` of a state (u, u')."""
    return start_vector(float(state[0]), float(state[1]), nv)


# ---------------------------------------------------------------------------------------
# Compiled kernels
# ---------------------------------------------------------------------------------------
# The Runge–Kutta stages are generated from the tableau in rk_tableau.py (_rk_stages.py);
# the excitation is evaluated at its distinct stage nodes c = 0, 1/3, 2/3, 1/2, 1.
_NODES = np.array(NODES)


@numba.njit(cache=True)
def _phase_table(theta0, N, H):
    """(N, 5, 3) excitation at the stage nodes of every grid step in mesh phase:
    k, ẽ (with −e'' = Ω² ẽ) and the external force; independent of Ω."""
    tab = np.empty((N, 5, 3))
    dth = 2.0 * math.pi / N
    for j in range(N):
        for q in range(5):
            k, e, te_accel, ext = excitation_in_phase(theta0 + (j + _NODES[q]) * dth, H)
            tab[j, q, 0] = k
            tab[j, q, 1] = te_accel
            tab[j, q, 2] = ext
    return tab


def phase_table(model, N, phase=0.0) -> np.ndarray:
    """The cached excitation table of ``model`` on a grid of N steps from ``phase``."""
    cache = model.__dict__.setdefault("_phase_tables", {})
    key = (int(N), float(phase))
    tab = cache.get(key)
    if tab is None:
        if len(cache) >= 256:
            cache.clear()
        tab = _phase_table(float(phase), int(N), model.harmonic_table())
        cache[key] = tab
    return tab


# Work-array rows used by the stepping kernels: step start, step end, a saved end.
_Y, _YN, _KEEP = 0, 1, 2


@numba.njit(cache=True)
def _excite(tau, H, P):
    """(k, force, d force/dΩ, dk/dΩ) at time τ off the grid, force = F − e'' + external."""
    omega = P.omega
    k, e, med, dmed, dk, ext = excitation(omega * tau, omega, H)
    return k, P.load + med + ext, dmed, dk


@numba.njit(cache=True, inline="always")
def _nodes_from_table(tab, j, P):
    """(k, force, d force/dΩ) at the five stage nodes of grid step j, from the phase
    table: force = F + Ω² ẽ + external force, d force/dΩ = 2Ω ẽ."""
    om = P.omega
    om2 = om * om
    F = P.load
    return ((tab[j, 0, 0], tab[j, 1, 0], tab[j, 2, 0], tab[j, 3, 0], tab[j, 4, 0]),
            (F + om2 * tab[j, 0, 1] + tab[j, 0, 2], F + om2 * tab[j, 1, 1] + tab[j, 1, 2],
             F + om2 * tab[j, 2, 1] + tab[j, 2, 2], F + om2 * tab[j, 3, 1] + tab[j, 3, 2],
             F + om2 * tab[j, 4, 1] + tab[j, 4, 2]),
            (2.0 * om * tab[j, 0, 1], 2.0 * om * tab[j, 1, 1], 2.0 * om * tab[j, 2, 1],
             2.0 * om * tab[j, 3, 1], 2.0 * om * tab[j, 4, 1]))


@numba.njit(cache=True, inline="always")
def _nodes_direct(tau, h, H, P):
    """(k, force, d force/dΩ) at the five stage nodes τ + (0, 1/3, 2/3, 1/2, 1) h (``NODES``)
    of a sub-step off the grid (evaluated directly)."""
    k0, f0, d0, _ = _excite(tau, H, P)
    k1, f1, d1, _ = _excite(tau + h / 3.0, H, P)
    k2, f2, d2, _ = _excite(tau + 2.0 * h / 3.0, H, P)
    k3, f3, d3, _ = _excite(tau + 0.5 * h, H, P)
    k4, f4, d4, _ = _excite(tau + h, H, P)
    return (k0, k1, k2, k3, k4), (f0, f1, f2, f3, f4), (d0, d1, d2, d3, d4)


@numba.njit(cache=True, inline="always")
def _rk_nodes(h, reg, nv, W, K, F, D, P):
    """One RK6 step of length h on region ``reg`` with the node excitation (K, F, D):
    W[_Y] -> W[_YN] (the first ``nv`` components)."""
    if reg == NAIVE:
        _step_naive(h, nv, W, K, F, D, P)
    elif nv <= NV_STATE:
        u, v = rk2(W[_Y, 0], W[_Y, 1], h, reg, K, F, P)
        W[_YN, 0] = u
        W[_YN, 1] = v
    else:
        y = rk8((W[_Y, 0], W[_Y, 1], W[_Y, 2], W[_Y, 3], W[_Y, 4], W[_Y, 5],
                 W[_Y, 6] if nv > NV_MONODROMY else 0.0,
                 W[_Y, 7] if nv > NV_MONODROMY else 0.0), h, reg, K, F, D, P)
        for i in range(nv):
            W[_YN, i] = y[i]


@numba.njit(cache=True, inline="always")
def _step(h, reg, nv, W, tab, j, P):
    """The RK6 step over grid step j (excitation from the phase table)."""
    K, F, D = _nodes_from_table(tab, j, P)
    _rk_nodes(h, reg, nv, W, K, F, D, P)


@numba.njit(cache=True)
def rk_substep(tau, h, reg, nv, W, tab, jrow, H, P):
    """One RK6 step of length h from τ: W[_Y] -> W[_YN]; excitation from the phase table
    row ``jrow`` (a full grid step) or, for jrow < 0, evaluated directly (event-shortened
    sub-steps).  A called function: event sub-steps, locating and propagators are rare
    enough that the call costs nothing, and one compiled copy keeps compilation short."""
    if jrow >= 0:
        K, F, D = _nodes_from_table(tab, jrow, P)
    else:
        K, F, D = _nodes_direct(tau, h, H, P)
    _rk_nodes(h, reg, nv, W, K, F, D, P)


@numba.njit(cache=True)
def _step_naive(h, nv, W, K, F, D, P):
    """RK6 step that switches f at every stage value (no event location; the accuracy
    study of notebook 02 only)."""
    y = rk8_switching((W[_Y, 0], W[_Y, 1], W[_Y, 2], W[_Y, 3], W[_Y, 4], W[_Y, 5], W[_Y, 6],
                       W[_Y, 7]), h, K, F, D, P)
    for i in range(nv):
        W[_YN, i] = y[i]


@numba.njit(cache=True)
def _propagator(tau, h, reg, tab, j, H, P, Wp, R, have):
    """Fill R[j, reg + 1] = (r00, r01, r10, r11, c0, c1): the RK6 step of the state on
    region ``reg`` from grid point j is y ↦ R y + c exactly (the system is affine there)."""
    r = reg + 1
    for col in range(3):  # c from y = 0, then the columns R e_i = step(e_i) − c
        Wp[_Y, 0] = 1.0 if col == 1 else 0.0
        Wp[_Y, 1] = 1.0 if col == 2 else 0.0
        rk_substep(tau, h, reg, 2, Wp, tab, j, H, P)
        if col == 0:
            R[j, r, 4] = Wp[_YN, 0]
            R[j, r, 5] = Wp[_YN, 1]
        else:
            R[j, r, col - 1] = Wp[_YN, 0] - R[j, r, 4]
            R[j, r, col + 1] = Wp[_YN, 1] - R[j, r, 5]
    have[j, r] = True


@numba.njit(cache=True, inline="always")
def _grid_step(t, hs, reg, nv, W, tab, j, H, P, R, have, Wp, use_prop):
    """The full grid step j: by its affine propagator when ``use_prop``, else by RK6."""
    if not use_prop or reg == NAIVE:
        _step(hs, reg, nv, W, tab, j, P)
        return
    r = reg + 1
    if not have[j, r]:
        _propagator(t, hs, reg, tab, j, H, P, Wp, R, have)
    r00, r01, r10, r11, c0, c1 = R[j, r, 0], R[j, r, 1], R[j, r, 2], R[j, r, 3], \
        R[j, r, 4], R[j, r, 5]
    u, v = W[_Y, 0], W[_Y, 1]
    W[_YN, 0] = r00 * u + r01 * v + c0
    W[_YN, 1] = r10 * u + r11 * v + c1
    if nv > NV_STATE:  # Φ ↦ R Φ
        p00, p01, p10, p11 = W[_Y, 2], W[_Y, 3], W[_Y, 4], W[_Y, 5]
        W[_YN, 2] = r00 * p00 + r01 * p10
        W[_YN, 3] = r00 * p01 + r01 * p11
        W[_YN, 4] = r10 * p00 + r11 * p10
        W[_YN, 5] = r10 * p01 + r11 * p11


@numba.njit(cache=True)
def _locate(tau, h, reg, nv, W, tab, H, P, comp, target, f0, f1, d0, d1):
    """Sub-step length s in (0, h] where component ``comp`` (0: u, 1: u') of the step
    solution equals ``target``; f0, f1 = value − target at s = 0 and s = h (opposite
    signs), d0, d1 its derivatives there.  Starts from the root of the cubic Hermite
    interpolant of (f0, d0, f1, d1), then Newton on s with the derivative of that component
    (u' or u''), kept inside a shrinking bracket by bisection, on the state alone; the first
    ``nv`` components at s are left in W[_YN]."""
    lo, hi = 0.0, h
    flo = f0
    s = _hermite_root(f0, d0, f1, d1, h)
    for it in range(LOCATE_MAX_ITER):
        rk_substep(tau, s, reg, NV_STATE, W, tab, -1, H, P)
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
        d = g2(W[_YN, 0], W[_YN, 1], reg, k, force, P)
        snew = s - fs / d[comp] if d[comp] != 0.0 else 0.5 * (lo + hi)
        if not (lo < snew < hi):
            snew = 0.5 * (lo + hi)
        if abs(snew - s) <= 1e-16 * h:
            break  # converged: the state at s (in W[_YN]) is within round-off of the root
        s = snew
    if nv > NV_STATE:  # Φ and S at the located point
        rk_substep(tau, s, reg, nv, W, tab, -1, H, P)
    return s


@numba.njit(cache=True)
def _hermite_root(f0, d0, f1, d1, h):
    """Root in (0, h) of the cubic Hermite interpolant of f (f(0) = f0, f'(0) = d0,
    f(h) = f1, f'(h) = d1; f0 and f1 of opposite signs), by safeguarded Newton from the
    secant root; the secant root if the derivatives are not finite."""
    x = f0 / (f0 - f1)
    if not (math.isfinite(d0) and math.isfinite(d1)):
        return h * x
    a0, a1 = h * d0, h * d1
    lo, hi = 0.0, 1.0
    for it in range(8):
        x2 = x * x
        x3 = x2 * x
        p = ((2 * x3 - 3 * x2 + 1) * f0 + (x3 - 2 * x2 + x) * a0 + (-2 * x3 + 3 * x2) * f1
             + (x3 - x2) * a1)
        if (p > 0.0) == (f0 > 0.0):
            lo = x
        else:
            hi = x
        dp = ((6 * x2 - 6 * x) * f0 + (3 * x2 - 4 * x + 1) * a0 + (-6 * x2 + 6 * x) * f1
              + (3 * x2 - 2 * x) * a1)
        xn = x - p / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-15:
            x = xn
            break
        x = xn
    return h * x


@numba.njit(cache=True)
def locate_extremum(tau, h, reg, W, tab, H, P):
    """For a step W[_Y] -> W[_YN] over which u' changes sign: (sub-step length, u) at
    u' = 0.  W[_YN] is left as it was."""
    for i in range(8):
        W[_KEEP, i] = W[_YN, i]
    k0, f0, df0, dk0 = _excite(tau, H, P)
    k1, f1, df1, dk1 = _excite(tau + h, H, P)
    a0 = g2(W[_Y, 0], W[_Y, 1], reg, k0, f0, P)[1]
    a1 = g2(W[_YN, 0], W[_YN, 1], reg, k1, f1, P)[1]
    s_e = _locate(tau, h, reg, 2, W, tab, H, P, 1, 0.0, W[_Y, 1], W[_YN, 1], a0, a1)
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
    s_e, u = locate_extremum(tau, h, reg, W, tab, H, P)
    return max(umax, u), min(umin, u)


@numba.njit(cache=True)
def _far_from_boundaries(W, h):
    """True when the extremum inside the step W[_Y] -> W[_YN] cannot reach u = ±1: it lies
    within EXTREMUM_MARGIN·h(|u'₀| + |u'₁|) of the end values."""
    u0, u1 = W[_Y, 0], W[_YN, 0]
    margin = EXTREMUM_MARGIN * h * (abs(W[_Y, 1]) + abs(W[_YN, 1]))
    lo = min(u0, u1) - margin
    hi = max(u0, u1) + margin
    return not (lo <= 1.0 <= hi or lo <= -1.0 <= hi)


@numba.njit(cache=True)
def _integrate(theta0, nper, N, y0, nv, rec_from, want_hist, tab, H, P, R, have):
    """Core loop over ``nper`` periods of N grid steps from phase θ0 (``tab`` = the phase
    table of that grid).  (R, have) = ``_workspace``: the per-step propagators, used (and
    filled as needed) when they have N rows, the state is at most (y, Φ) and crossings are
    located; they stay valid for the same grid, Ω and load (pass them to the next call).

    Returns (y_end[8], region_end, u_max, u_min, poincare[nper+1, 2],
    history[(nper*N+1) or 1, 3], n_events)."""
    omega = P.omega
    T = 2.0 * math.pi / omega
    h = T / N
    tau0 = theta0 / omega
    W = np.zeros((3, 8))
    for i in range(nv):
        W[_Y, i] = y0[i]
    locate = P.locate_events
    use_prop = locate and nv <= NV_MONODROMY and R.shape[0] == N
    Wp = np.zeros((3, 8))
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
            if use_prop and reg != NAIVE and not want_hist:
                # fast path: the affine propagator of this grid step and region; taken when
                # the step stays in the region and hides no extremum that could leave it
                r = reg + 1
                if not have[j, r]:
                    _propagator(tau0 + j * h, h, reg, tab, j, H, P, Wp, R, have)
                u0, v0 = W[_Y, 0], W[_Y, 1]
                u1 = R[j, r, 0] * u0 + R[j, r, 1] * v0 + R[j, r, 4]
                v1 = R[j, r, 2] * u0 + R[j, r, 3] * v0 + R[j, r, 5]
                same = (u1 > 1.0) if reg == 1 else ((u1 < -1.0) if reg == -1 else
                                                    (-1.0 <= u1 <= 1.0))
                turn = v0 != 0.0 and (v0 > 0.0) != (v1 > 0.0)
                if same and not turn:
                    if nv > NV_STATE:
                        p00, p01, p10, p11 = W[_Y, 2], W[_Y, 3], W[_Y, 4], W[_Y, 5]
                        W[_Y, 2] = R[j, r, 0] * p00 + R[j, r, 1] * p10
                        W[_Y, 3] = R[j, r, 0] * p01 + R[j, r, 1] * p11
                        W[_Y, 4] = R[j, r, 2] * p00 + R[j, r, 3] * p10
                        W[_Y, 5] = R[j, r, 2] * p01 + R[j, r, 3] * p11
                    W[_Y, 0] = u1
                    W[_Y, 1] = v1
                    if record:
                        umax = max(umax, u1)
                        umin = min(umin, u1)
                    continue
            t = tau0 + (per * N + j) * h
            t_end = tau0 + (per * N + j + 1) * h
            nloc = 0
            while True:
                hs = t_end - t
                if nloc == 0:
                    _grid_step(t, hs, reg, nv, W, tab, j, H, P, R, have, Wp, use_prop)
                else:
                    rk_substep(t, hs, reg, nv, W, tab, -1, H, P)
                u1 = W[_YN, 0]
                r1 = 1 if u1 > 1.0 else (-1 if u1 < -1.0 else 0)
                if not locate:
                    r1 = NAIVE
                c = 0.0
                if r1 != reg and nloc < MAX_EVENTS_PER_STEP:
                    # a boundary u = c was crossed inside the step
                    if reg == 1:
                        c = 1.0
                    elif reg == -1:
                        c = -1.0
                    else:
                        c = 1.0 if u1 > 1.0 else -1.0
                    s_end, f1 = hs, u1 - c
                elif locate and W[_Y, 1] != 0.0 and (W[_Y, 1] > 0.0) != (W[_YN, 1] > 0.0) \
                        and (record or not _far_from_boundaries(W, hs)):
                    # u' changes sign: locate the extremum; if it lies in another region the
                    # step hides a crossing and return (grazing excursion), else record it
                    s_e, ue = locate_extremum(t, hs, reg, W, tab, H, P)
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
                    if record and not locate:
                        umax, umin = _extremum(t, hs, reg, W, tab, H, P, umax, umin)
                    for i in range(nv):
                        W[_Y, i] = W[_YN, i]
                    break
                f0 = W[_Y, 0] - c
                if f0 == 0.0:  # starts on the boundary u = c and ends beyond it
                    v0, v1 = W[_Y, 1], W[_YN, 1]
                    if v0 != 0.0 and (v0 > 0.0) != (v1 > 0.0) and nloc < MAX_EVENTS_PER_STEP:
                        # a short excursion into this region that returns within the step
                        # (a near-grazing dip): advance to its extremum, then the return
                        # crossing is located from there like any other
                        s_e, ue = locate_extremum(t, hs, reg, W, tab, H, P)
                        rk_substep(t, s_e, reg, nv, W, tab, -1, H, P)
                        if record:
                            umax = max(umax, W[_YN, 0])
                            umin = min(umin, W[_YN, 0])
                        for i in range(nv):
                            W[_Y, i] = W[_YN, i]
                        t = t + s_e
                        nloc += 1
                        continue
                    # no turn: the start region was assigned from u' ≈ 0 at the boundary;
                    # take the step on the other side
                    reg = r1 if r1 != reg else (1 - abs(reg)) * (1 if c > 0 else -1)
                    nloc += 1
                    continue
                # u' at the ends: W[_YN] is the state at s_end, or s_end is an extremum
                d1 = W[_YN, 1] if s_end == hs else 0.0
                s = _locate(t, s_end, reg, nv, W, tab, H, P, 0, c, f0, f1, W[_Y, 1], d1)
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


@numba.njit(cache=True)
def _workspace(N, use):
    """Propagator storage (R, have) for a grid of N steps, or an empty one (``use`` False)."""
    n = N if use else 1
    return np.empty((n, 3, 6)), np.zeros((n, 3), dtype=np.bool_)


@numba.njit(cache=True)
def advance(state, nper, N, nv, rec_from, H, P):
    """Compiled-loop helper: ``nper`` periods from ``state`` (u, u') at phase 0, the phase
    table built for this grid.  Returns (y_end[8], u_max, u_min, poincare)."""
    y0 = start_vector(state[0], state[1], nv)
    tab = _phase_table(0.0, N, H)
    R, have = _workspace(N, nper >= PROPAGATE_FROM_PERIODS)
    y, reg, umax, umin, pc, hist, nev = _integrate(0.0, nper, N, y0, nv, rec_from, False,
                                                   tab, H, P, R, have)
    return y, umax, umin, pc


@numba.njit(cache=True)
def period_workspace(N, H):
    """(phase table, propagators, filled flags) for repeated one-period maps at one Ω."""
    R, have = _workspace(N, True)
    return _phase_table(0.0, N, H), R, have


@numba.njit(cache=True)
def monodromy_period(state, N, work, H, P):
    """One period from ``state`` at phase 0 with its monodromy, reusing ``work`` =
    ``period_workspace(N, H)``: (u, u', M00, M01, M10, M11)."""
    y0 = start_vector(state[0], state[1], NV_MONODROMY)
    tab, R, have = work
    y, reg, umax, umin, pc, hist, nev = _integrate(0.0, 1, N, y0, NV_MONODROMY, 1, False,
                                                   tab, H, P, R, have)
    return y[0], y[1], y[2], y[3], y[4], y[5]


def integrate(model, P, state, periods, N, nv, phase=0.0, record_from=0, history=False):
    """One evaluation of the period map in Python: the raw kernel result
    (y_end[8], region, u_max, u_min, poincare, history, events) for the augmented start of
    ``state`` with ``nv`` components.  ``P``: a ``KernelParams``."""
    R, have = _workspace(int(N), int(periods) >= PROPAGATE_FROM_PERIODS)
    return _integrate(float(phase), int(periods), int(N), augmented_start(state, nv), nv,
                      int(record_from), bool(history), phase_table(model, N, phase),
                      model.harmonic_table(), P, R, have)


# ---------------------------------------------------------------------------------------
# Public evaluation: one state, many states
# ---------------------------------------------------------------------------------------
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


class PeriodMap(NamedTuple):
    """One evaluation of the period map φ: end state φ(s), monodromy M = ∂φ/∂s,
    sensitivity ∂φ/∂λ (λ = Ω at fixed phase, or F), the located (u_max, u_min) over
    the periods and the state after each period (``poincare[k]``, k = 0 … periods)."""

    state: np.ndarray
    monodromy: np.ndarray
    sensitivity: np.ndarray
    u_max: float
    u_min: float
    poincare: np.ndarray


@numba.njit(cache=True)
def _period_map(theta0, nper, N, u, v, tab, H, P):
    """Compiled entry of ``period_map``, packed in one array (one object to return to
    Python costs a third of four): (state 2, M 4 row-major, S 2, u_max, u_min, the state
    after each period 2·(nper + 1))."""
    y0 = start_vector(u, v, NV_SENSITIVITY)
    R, have = _workspace(N, False)
    y, reg, umax, umin, pc, hist, nev = _integrate(theta0, nper, N, y0, NV_SENSITIVITY, 0,
                                                   False, tab, H, P, R, have)
    out = np.empty(10 + 2 * (nper + 1))
    out[:8] = y
    out[8] = umax
    out[9] = umin
    out[10:] = pc.ravel()
    return out


@numba.njit(cache=True)
def _steps(omega, harmonics, h_max):
    """``default_steps`` inside compiled code (the same formula)."""
    n = max(STEPS_PER_HARMONIC * harmonics, 2.0 * math.pi / (omega * h_max))
    return int(8 * math.ceil(n / 8))


@numba.njit(cache=True)
def shooting_correct(z, z_pred, t, tol, max_iter, nper, phase, N_fixed, harmonics, N0,
                      tab0, H, P0, in_load):
    """The bordered Newton corrector of pseudo-arclength continuation for shooting a
    2-state period map, compiled: solves [φ(s; λ) − s; t·(z − z_pred)] = 0 for z = (s, λ),
    λ = Ω (``in_load`` False, N steps by the step policy unless ``N_fixed`` > 0) or F.
    The same iteration as ``continuation.bordered_newton``, the 3×3 system by Cramer's rule,
    in one call instead of one Python round trip per iteration.

    Returns (status, iterations, z, packed period map of the last evaluation): status 1
    converged, 0 not converged, −1 a non-finite residual or singular system."""
    x0, x1, lam = z[0], z[1], z[2]
    p0, p1, p2 = z_pred[0], z_pred[1], z_pred[2]
    t_0, t_1, t_2 = t[0], t[1], t[2]
    out = np.empty(10 + 2 * (nper + 1))
    for it in range(max_iter + 1):
        ok = (lam >= 0.0 if in_load else lam > 0.0) and math.isfinite(x0) \
            and math.isfinite(x1)
        if not ok:
            return -1, it, np.array((x0, x1, lam)), out
        if in_load:
            P = at_load(P0, lam)
            N = N_fixed
        else:
            P = at_omega(P0, lam)
            N = N_fixed if N_fixed > 0 else _steps(lam, harmonics, H_MAX)
        tab = tab0 if N == N0 else _phase_table(phase, N, H)
        out = _period_map(phase, nper, N, x0, x1, tab, H, P)
        g0, g1 = out[0] - x0, out[1] - x1
        g2 = g0 * g0 + g1 * g1
        if not math.isfinite(g2):
            return -1, it, np.array((x0, x1, lam)), out
        scale = tol * max(1.0, math.sqrt(x0 * x0 + x1 * x1 + lam * lam))
        c = t_0 * (x0 - p0) + t_1 * (x1 - p1) + t_2 * (lam - p2)
        if g2 <= scale * scale and abs(c) <= scale:
            return 1, it, np.array((x0, x1, lam)), out
        if it == max_iter:
            break
        a, b, d, e = out[2] - 1.0, out[3], out[4], out[5] - 1.0
        cl, fl = out[6], out[7]
        co0, co1, co2 = e * t_2 - fl * t_1, fl * t_0 - d * t_2, d * t_1 - e * t_0
        det = a * co0 + b * co1 + cl * co2
        if det == 0.0 or not math.isfinite(det):
            return -1, it, np.array((x0, x1, lam)), out
        r0, r1, r2 = -g0, -g1, -c
        x0 += (r0 * co0 + b * (fl * r2 - r1 * t_2) + cl * (r1 * t_1 - e * r2)) / det
        x1 += (a * (r1 * t_2 - fl * r2) + r0 * co1 + cl * (d * r2 - r1 * t_0)) / det
        lam += (a * (e * r2 - r1 * t_1) + b * (r1 * t_0 - d * r2) + r0 * co2) / det
    return 0, max_iter, np.array((x0, x1, lam)), out


def unpack_period_map(out) -> PeriodMap:
    """The PeriodMap of a packed ``_period_map`` result."""
    return PeriodMap(out[0:2], out[2:6].reshape(2, 2), out[6:8], float(out[8]),
                     float(out[9]), out[10:].reshape(-1, 2))


def period_map(model, P, state, periods, N, phase=0.0) -> PeriodMap:
    """φ(s) with M, ∂φ/∂λ and the extremes after ``periods`` periods of N steps from
    ``phase`` (no argument checks: the inner loop of shooting and continuation)."""
    out = _period_map(phase, periods, N, state[0], state[1], phase_table(model, N, phase),
                      model.harmonic_table(), P)
    return unpack_period_map(out)


_NO_TABLE = np.empty((1, 5, 3))


class MeshMap:
    """The period map of the mesh equation as the shooting problem evaluates it: at
    (s, λ), λ = Ω (``in_load`` False; the steps by ``steps_per_period`` or the step policy
    at each Ω) or the mean load F at the fixed frequency ``omega``.  ``n_states`` = 2.

    ``map(s, λ, load=None)`` is the ``PeriodMap`` (None where λ or s is not admissible),
    ``map.correct(...)`` the compiled bordered Newton corrector (``shooting_correct``).
    A system other than the mesh ``Model`` brings its own map (``shooting_map``)."""

    n_states = 2

    def __init__(self, model, period, in_load, omega, steps_per_period, phase):
        self.model, self.period, self.in_load = model, int(period), bool(in_load)
        self.phase, self.steps_per_period = float(phase), steps_per_period
        self.base = (kernel_params(model, omega, "load") if in_load
                     else kernel_params(model))
        self.N = steps_for(model, omega, steps_per_period) if in_load else None

    def __call__(self, s, lam, load=None):
        if not ((lam >= 0 if self.in_load else lam > 0) and math.isfinite(s[0])
                and math.isfinite(s[1])):
            return None
        if self.in_load:
            return period_map(self.model, self.base._replace(load=lam), s, self.period,
                              self.N, self.phase)
        P = self.base._replace(omega=float(lam)) if load is None else \
            self.base._replace(omega=float(lam), load=float(load))
        return period_map(self.model, P, s, self.period,
                          steps_for(self.model, lam, self.steps_per_period), self.phase)

    def correct(self, z, z_pred, t0, tol, max_iter):
        """(z, PeriodMap, iterations) of the compiled corrector, or (None, None, its)."""
        lam = float(z[2])
        if self.in_load:
            fixed = self.N
        else:
            fixed = 0 if self.steps_per_period is None else int(self.steps_per_period)
        N0 = fixed if fixed else (default_steps(lam, self.model.harmonics) if lam > 0 else -1)
        tab0 = phase_table(self.model, N0, self.phase) if N0 > 0 else _NO_TABLE
        status, its, zz, out = shooting_correct(
            z, z_pred, t0, tol, max_iter, self.period, self.phase, fixed,
            self.model.harmonics, N0, tab0, self.model.harmonic_table(), self.base,
            self.in_load)
        if status != 1:
            return None, None, its
        return zz, unpack_period_map(out), its


def shooting_map(model, period=1, in_load=False, omega=None, steps_per_period=None,
                 phase=0.0):
    """The period map of ``model`` for the shooting problem: a ``MeshMap`` for the mesh
    equation, or the system's own (a system of several states, e.g.
    ``UncoupledMeshes``, has a ``shooting_map`` method with these arguments)."""
    own = getattr(model, "shooting_map", None)
    if own is not None:
        return own(period, in_load, omega, steps_per_period, phase)
    return MeshMap(model, period, in_load, omega, steps_per_period, phase)


class FlowBatch(NamedTuple):
    """Result of ``flow_many``: end states (n, 2), located (u_max, u_min) over the recorded
    periods (n, 2), stroboscopic samples (n, periods + 1, 2)."""

    states: np.ndarray
    extremes: np.ndarray
    poincare: np.ndarray


def flow(model, omega, state, periods=1, phase=0.0, variational=False, sensitivity=False,
         steps_per_period=None, record_from=0, history=False, sensitivity_to="omega",
         locate_events=True) -> Flow:
    """Integrate ``periods`` excitation periods of ``model`` at frequency ratio ``omega``.

    ``state`` = (u, u') at mesh phase ``phase`` [rad].  ``variational`` adds the monodromy
    (Φ after ``periods`` periods), ``sensitivity`` adds ∂y/∂Ω at fixed phase (or ∂y/∂F
    with ``sensitivity_to="load"``).  u_max/u_min are located (u' = 0) over the periods
    from ``record_from`` (0 … periods − 1) to the end.  ``locate_events=False`` switches f per stage value
    without locating the kinks (only for the accuracy study of notebook 02: it loses the
    method's order).
    """
    check.model(model, systems=True)
    own = getattr(model, "flow", None)
    if own is not None:  # a system of several states integrates itself
        return own(omega, state, periods=periods, phase=phase, variational=variational,
                   sensitivity=sensitivity, steps_per_period=steps_per_period,
                   record_from=record_from, history=history, sensitivity_to=sensitivity_to,
                   locate_events=locate_events)
    omega = check.omega(omega)
    periods = check.count("periods", periods, 1, check.MAX_PERIODS)
    s0 = check.state("state", state)
    phase = check.real("phase", phase, what="mesh phase [rad]")
    record_from = check.count("record_from", record_from, 0, periods - 1,
                              what="the first recorded period; periods − 1 at most")
    steps_per_period = check.steps(steps_per_period, omega, model.harmonics)
    for name, v in (("variational", variational), ("sensitivity", sensitivity),
                    ("history", history), ("locate_events", locate_events)):
        check.flag(name, v)
    if history and periods * steps_for(model, omega, steps_per_period) > MAX_HISTORY:
        raise ValueError(f"history of {periods} periods would keep more than {MAX_HISTORY} "
                         "samples: record fewer periods")
    N = steps_for(model, omega, steps_per_period)
    nv = NV_SENSITIVITY if sensitivity else (NV_MONODROMY if variational else NV_STATE)
    P = kernel_params(model, omega, sensitivity_to, locate_events)
    y, _, umax, umin, poinc, hist, nev = integrate(model, P, s0, periods, N, nv, phase,
                                                   record_from, history)
    return Flow(state=y[STATE].copy(),
                monodromy=y[MONODROMY].reshape(2, 2).copy() if nv > 2 else None,
                sensitivity=y[SENSITIVITY].copy() if nv > 6 else None,
                u_max=float(umax), u_min=float(umin), poincare=poinc,
                history=hist if history else None, events=int(nev), steps_per_period=N)


@numba.njit(cache=True, parallel=True)
def _many(omegas, states, nper, Ns, rec_from, H, P0):
    n = omegas.shape[0]
    ends = np.empty((n, 2))
    ext = np.empty((n, 2))
    poinc = np.empty((n, nper + 1, 2))
    for i in prange(n):
        y, umax, umin, pc = advance(states[i], nper, Ns[i], NV_STATE, rec_from, H,
                                    at_omega(P0, omegas[i]))
        ends[i, 0] = y[0]
        ends[i, 1] = y[1]
        ext[i, 0] = umax
        ext[i, 1] = umin
        poinc[i] = pc
    return ends, ext, poinc


def _batch(model, omega, states, steps_per_period):
    """Checked (states (n, 2), Ω per item, grid steps per item) of a batch call; ``omega``
    is a scalar or one value per state."""
    check.model(model)
    states = check.states("states", states)
    n = states.shape[0]
    if np.ndim(omega) == 0:
        om = np.full(n, check.omega(omega))
    else:
        om = check.grid("omega", omega, check.OMEGA_MIN, check.OMEGA_MAX)
        if om.size != n:
            raise ValueError(f"omega must be a scalar or one value per state ({n}), got "
                             f"{om.size} values")
    for w in np.unique(om):
        check.steps(steps_per_period, w, model.harmonics)
    Ns = np.array([steps_for(model, w, steps_per_period) for w in om], dtype=np.int64)
    return states, om, Ns


def run_setup(model, omega, state, transient, periods, steps_per_period):
    """Checked (Ω, transient, periods, N, start state) of a run at one frequency (time
    responses, Lyapunov exponents); the start defaults to ``default_start``."""
    check.model(model)
    omega = check.omega(omega)
    transient = check.count("transient", transient, 0, check.MAX_PERIODS, what="periods")
    periods = check.count("periods", periods, 1, check.MAX_PERIODS)
    N = steps_for(model, omega, check.steps(steps_per_period, omega, model.harmonics))
    s0 = default_start(model) if state is None else check.state("state", state)
    return omega, transient, periods, N, s0


def flow_many(model, omega, states, periods=100, record_from=None,
              steps_per_period=None, escapes="raise") -> FlowBatch:
    """Integrate many independent trajectories in parallel (numba ``prange``).

    ``omega``: scalar or one value per trajectory; ``states``: (n, 2) initial states at
    phase 0.  Returns a ``FlowBatch`` (end states, located extremes over the recorded
    periods — by default the last one — and stroboscopic samples).  ``escapes``:
    "raise" (a trajectory that overflowed is a FloatingPointError naming its Ω) or
    "keep" (its results are returned as they are, inf or NaN, for the caller to sort out).
    """
    check.model(model)
    states, om, Ns = _batch(model, omega, states, steps_per_period)
    periods = check.count("periods", periods, 1, check.MAX_PERIODS)
    rec = periods - 1 if record_from is None else check.count(
        "record_from", record_from, 0, periods - 1,
        what="the first recorded period; periods − 1 at most")
    escapes = check.choice("escapes", escapes, ("raise", "keep"))
    out = FlowBatch(*parallel(_many, om, states, int(periods), Ns, rec, model.harmonic_table(),
                            kernel_params(model)))
    if escapes == "raise":
        check.finite_result("flow_many: the end state", out.states, om)
    return out


class PeriodMapBatch(NamedTuple):
    """``period_map_many``: for each item, φ(s) (n, 2), M (n, 2, 2), ∂φ/∂λ (n, 2) and the
    located (u_max, u_min) (n, 2)."""

    states: np.ndarray
    monodromy: np.ndarray
    sensitivity: np.ndarray
    extremes: np.ndarray


@numba.njit(cache=True, parallel=True)
def period_maps_kernel(omegas, loads, states, nper, Ns, H, P0):
    n = omegas.shape[0]
    end = np.empty((n, 2))
    mono = np.empty((n, 2, 2))
    sens = np.empty((n, 2))
    ext = np.empty((n, 2))
    for i in prange(n):
        P = at_load(at_omega(P0, omegas[i]), loads[i])
        tab = _phase_table(0.0, Ns[i], H)
        out = _period_map(0.0, nper, Ns[i], states[i, 0], states[i, 1], tab, H, P)
        end[i, 0] = out[0]
        end[i, 1] = out[1]
        mono[i, 0, 0] = out[2]
        mono[i, 0, 1] = out[3]
        mono[i, 1, 0] = out[4]
        mono[i, 1, 1] = out[5]
        sens[i, 0] = out[6]
        sens[i, 1] = out[7]
        ext[i, 0] = out[8]
        ext[i, 1] = out[9]
    return end, mono, sens, ext


@numba.njit(cache=True, parallel=True)
def orbit_forces_kernel(omegas, states, nper, Ns, H, P0):
    """(max, min) of the dynamic mesh force over ``nper`` periods from each state (rows)
    at phase 0 and its Ω, sampled on the integration grid (``mesh_force_value``)."""
    n = omegas.shape[0]
    out = np.empty((n, 2))
    for i in prange(n):
        P = at_omega(P0, omegas[i])
        R, have = _workspace(Ns[i], nper >= PROPAGATE_FROM_PERIODS)
        hist = _integrate(0.0, nper, Ns[i], start_vector(states[i, 0], states[i, 1],
                                                          NV_STATE), NV_STATE, 0, True,
                          _phase_table(0.0, Ns[i], H), H, P, R, have)[5]
        wmax, wmin = -np.inf, np.inf
        for q in range(hist.shape[0]):
            k = excitation(omegas[i] * hist[q, 0], omegas[i], H)[0]
            w = mesh_force_value(k, hist[q, 1], hist[q, 2], P.zeta, P.coast_ratio)
            wmax = max(wmax, w)
            wmin = min(wmin, w)
        out[i, 0] = wmax
        out[i, 1] = wmin
    return out


def orbit_forces(model, omega, states, periods=1) -> np.ndarray:
    """(n, 2): (max, min) of the dynamic mesh force w = k(τ) f(u) + 2ζu' (units of
    k_mean b) over the period-``periods`` orbit through each of ``states`` (rows, at phase
    0) at its Ω (``omega``: scalar or one per state), sampled on the integration grid of
    the default step policy, in parallel (numba ``prange``).  Equal to the one-orbit
    ``analysis.branch.orbit_mesh_force`` (the same integration and samples)."""
    states, om, Ns = _batch(model, omega, states, None)
    periods = check.count("periods", periods, 1, check.MAX_PERIODS)
    return orbit_forces_unchecked(model, om, states, periods, Ns)


def orbit_forces_unchecked(model, omega, states, periods, Ns) -> np.ndarray:
    """``orbit_forces`` of checked arrays (Ω, states, grid steps per item): the inner
    call of the analyses."""
    return parallel(orbit_forces_kernel, omega, states, int(periods), Ns,
                    model.harmonic_table(), kernel_params(model))


def period_map_many(model, omega, states, periods=1, load=None, sensitivity_to="omega",
                    steps_per_period=None) -> PeriodMapBatch:
    """The period map with its derivatives for many items in parallel (numba ``prange``):
    item i is the state ``states[i]`` at phase 0, frequency ``omega[i]`` and mean load
    ``load[i]`` (scalars broadcast; default the model's load); ``periods`` excitation periods
    each.  ∂φ/∂λ is the Ω- or (``sensitivity_to="load"``) F-sensitivity."""
    check.model(model)
    states, om, Ns = _batch(model, omega, states, steps_per_period)
    n = len(om)
    ld = (np.full(n, model.load if load is None else check.real("load", load, 0.0))
          if np.ndim(load) == 0 else check.grid("load", load, 0.0))
    if ld.size != n:
        raise ValueError(f"load must be a scalar or one value per state ({n}), got {ld.size} "
                         "values")
    periods = check.count("periods", periods, 1, check.MAX_PERIODS)
    out = PeriodMapBatch(*parallel(period_maps_kernel, om, ld, states, periods, Ns,
                                   model.harmonic_table(),
                                   kernel_params(model, 1.0, sensitivity_to)))
    check.finite_result("period_map_many: the end state", out.states, om)
    return out
