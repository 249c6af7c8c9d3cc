"""Grazing corners of two-parameter curves, and how a curve is continued through them
(``curves.py``; docs/validation.md §6.11).

A corner is where a local extremum of the curve's orbit, u_e = u(τ_e) with u'(τ_e) = 0,
reaches a flank boundary u = c (c = ±1).  Its gap

    γ = c − u_e (a maximum),        γ = u_e − c (a minimum)

is positive on the *free* side, where the extremum stays in its contact region; on the
other side the orbit makes an excursion across the boundary, of duration ∝ √b at depth
b = −γ.  γ is computed with the dynamics of the free side's region from the last grid
point before the extremum (the excursion comes after it), so it is smooth across the
corner.  The excursion adds O(b^{3/2}) to φ and O(√b) to the monodromy M (f is continuous,
f' jumps), so a fold or period-doubling test function g = det(M ∓ I) has a square-root
kink there:

    g = g_free(z) + c_g √b + O(b)   (b > 0),      z = (s, Ω, p).

Hence

* the corner solves φ(s) − s = 0, g = 0, γ = 0 (four equations in z); Newton from the free
  side, with one-sided differences pointing into it, returns it at γ = FREE_SIDE;
* beyond the corner the curve g_free + c_g √b = 0 leaves it tangent to the grazing curve
  Γ = {φ − s = 0, γ = 0} of the orbit, at depth b ≈ (g_free / c_g)²: it is traced as an
  offset of Γ (Γ by continuation; at each point of Γ, on the cut normal to Γ, the root
  ρ = √b of g by Brent's method) while b ≤ GRAZE_BAND, and by ordinary continuation
  beyond (the differences of g are then far from the kink);
* it comes back to the free side where g_free on Γ changes sign: the next corner.

A grazing curve's own test function (an extreme of u) changes only by O(b^{3/2}) across
another extremum's corner: it is restarted on the far side along its own direction.  A
period-n curve (n ≥ 2) ends at a corner beyond which its orbit would stay in one flank's
contact: the equation is linear there, with period-n orbits only at Hill's transition
frequencies.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from ..engine._extrema import free_extremum as _free_extremum
from ..engine.coupled_kernel import coupled_free_extremum
from ..engine.integrator import NV_STATE, integrate, kernel_params, region_of, steps_for

GRAZE_BAND = 1e-2   # depth within which the far side of a curve is an offset of Γ
FREE_BAND = 1e-4    # gap at which a free branch leaves (or is stopped before) a corner
FREE_SIDE = 1e-12   # a located corner lies this far on the free side (γ = FREE_SIDE)
CORNER_FD = 1e-6    # relative step of the one-sided differences at a corner
CORNER_ITER = 20    # Newton iterations to locate a corner
CORNER_RESIDUAL = 1e-10  # a located corner: ‖φ − s‖, |g| and |γ − FREE_SIDE| below this
PROBE_STEP = 1e-3   # first step along Γ from a corner (to find the side of the offset)
CUT_ITER = 25       # Newton iterations for a point on a cut
CUT_TOL = 1e-13     # their tolerance (max norm of the residual)
FD_STEP = 1e-6      # relative step of the central differences (of the curves, too)


class Setup:
    """The defining system of one curve: ``pm(s, Ω, p)`` (the period map, None outside the
    parameter's domain), its test function ``g`` (of a PeriodMap) and how to integrate the
    orbit's history at (Ω, p)."""

    def __init__(self, model, parameter, model_at, period, steps_per_period, pm, g,
                 kind, boundary=""):
        self.model, self.parameter, self.model_at = model, parameter, model_at
        self.period, self.steps_per_period = period, steps_per_period
        self.pm, self.g, self.kind, self.boundary = pm, g, kind, boundary
        # the mesh whose deflection u grazes, and its states (u, u') within the state: a
        # system of several states names them (its response mesh is uncoupled from the
        # rest, so the mesh kernel alone gives u's history); the mesh model is its own;
        # None: u is coupled to the other states (a SystemModel: its own kernel)
        self.mesh_states = getattr(model, "response_states", slice(None))

    def evaluate(self, z):
        """The PeriodMap at z = (s0, s1, Ω, p), or None."""
        if not (z[-2] > 0 and np.all(np.isfinite(z))):
            return None
        return self.pm(z[:-2], float(z[-2]), float(z[-1]))

    def history(self, z):
        """(model at p, kernel record, grid steps, history (τ, u, u', …) over the period)
        or None outside the parameter's domain; a coupled system (``response_states``
        None: u is coupled to the other states) integrates its whole state with its own
        kernel, so the history holds every state."""
        om, p = float(z[-2]), float(z[-1])
        if not (om > 0 and np.all(np.isfinite(z))):
            return None
        if self.mesh_states is None:
            if self.parameter != "load":
                raise TypeError(f"{type(self.model).__name__}: its curves move only the load")
            (_, _, _, _, hist, _), N = self.model.integrate(
                om, z[:-2], self.period, self.model.n_states, history=True,
                steps_per_period=self.steps_per_period, load=p)
            return self.model, self.model.params(om, load=p), N, hist
        if self.parameter == "load":
            m = getattr(self.model, "response_mesh", self.model)
            P = kernel_params(m, om, load=p)
        else:
            try:
                m = self.model_at(p)
            except ValueError:
                return None
            m = getattr(m, "response_mesh", m)
            P = kernel_params(m, om)
        N = steps_for(m, om, self.steps_per_period)
        hist = integrate(m, P, z[:-2][self.mesh_states], self.period, N, NV_STATE,
                         history=True)[5]
        return m, P, N, hist

    def free_extremum(self, hist, j, reg, h, nmax, H, P):
        """(τ_e, u_e): the first extremum of u on the dynamics of region ``reg`` from the
        history's grid point j (``engine._extrema.free_extremum``, or the coupled kernel's
        from the whole state)."""
        if self.mesh_states is None:
            return coupled_free_extremum(hist[j, 0], np.ascontiguousarray(hist[j, 1:]), reg,
                                         h, nmax, H, P)
        return _free_extremum(hist[j, 0], hist[j, 1], hist[j, 2], reg, h, nmax, H, P)


def orbit_extrema(setup, z):
    """[(τ_e, u_e, is_maximum)] of the orbit from z over its period: every sign change of
    u' between grid points, located on the region of the grid point before it."""
    hh = setup.history(z)
    if hh is None:
        return []
    m, P, N, hist = hh
    H = m.harmonic_table()
    h = hist[1, 0] - hist[0, 0]
    v = hist[:, 2]
    out = []
    for j in np.flatnonzero((v[:-1] != 0.0) & ((v[:-1] > 0.0) != (v[1:] > 0.0))):
        te, ue = setup.free_extremum(hist, j, region_of(hist[j, 1], v[j]), h, 1, H, P)
        if math.isfinite(ue):
            out.append((te, ue, bool(v[j] > 0)))
    return out


@dataclass
class Graze:
    """A local extremum of the orbit near a flank boundary: ``flank`` c = ±1, a maximum
    or a minimum, its time ``tau`` (the reference, updated along a curve) and whether it
    is the orbit's u_max/u_min (``extreme``)."""

    flank: float
    maximum: bool
    tau: float
    extreme: bool = True

    @property
    def region(self) -> int:
        """The contact region of the extremum on the free side."""
        if self.flank > 0:
            return 0 if self.maximum else 1
        return -1 if self.maximum else 0

    @property
    def label(self) -> str:
        """"u_min=1" etc. for the orbit's extreme; e.g. "u=1 (a local maximum)" else."""
        c = f"{self.flank:g}"
        if self.extreme:
            return f"u_{'max' if self.maximum else 'min'}={c}"
        return f"u={c} (a local {'maximum' if self.maximum else 'minimum'})"

    def gap(self, setup, z):
        """(γ, τ_e): the gap of this extremum on the orbit from z (γ > 0 on the free side,
        −γ the depth beyond), nan if it is not found within a quarter period."""
        hh = setup.history(z)
        if hh is None:
            return math.nan, math.nan
        m, P, N, hist = hh
        n = len(hist) - 1
        h = (hist[-1, 0] - hist[0, 0]) / n
        T = hist[-1, 0] - hist[0, 0]
        reg, sgn = self.region, (1.0 if self.maximum else -1.0)
        j0 = int(math.floor((self.tau % T) / h)) % n
        for k in range(max(n // 4, 2)):  # the last free-region grid point approaching it
            j = (j0 - k) % n
            u, v = hist[j, 1], hist[j, 2]
            if v * sgn > 0.0 and region_of(u, v) == reg:
                break
        else:
            return math.nan, math.nan
        te, ue = setup.free_extremum(hist, j, reg, h, max(n // 2, 2), m.harmonic_table(),
                                     P)
        gam = (self.flank - ue) if self.maximum else (ue - self.flank)
        return float(gam), float(te % T)

    def follow(self, setup, z):
        """Update the reference time to the extremum's time on the orbit from z."""
        te = self.gap(setup, z)[1]
        if math.isfinite(te):
            self.tau = te


def nearest_graze(setup, z, data, limit, far_limit=None):
    """(Graze, γ) of the extremum of the orbit from z nearest a flank boundary, within
    ``limit`` of it on the free side (``far_limit`` beyond it; default the same), a
    grazing curve's own extreme excluded; or (None, nan)."""
    far_limit = limit if far_limit is None else far_limit
    best, best_gap = None, math.nan
    for te, ue, mx in orbit_extrema(setup, z):
        extreme = abs(ue - (data.u_max if mx else data.u_min)) <= 1e-9
        for c in (1.0, -1.0):
            gr = Graze(c, mx, te, extreme)
            if setup.kind == "grazing" and extreme and gr.label == setup.boundary:
                continue
            gam = (c - ue) if mx else (ue - c)
            if -far_limit <= gam <= limit and (best is None or abs(gam) < abs(best_gap)):
                best, best_gap = gr, gam
    return best, best_gap


class Outside(ArithmeticError):
    """A difference stencil left the parameter's domain (the model refuses the value)."""


def _must(setup, z):
    """The PeriodMap at z, raising Outside where there is none."""
    out = setup.evaluate(z)
    if out is None:
        raise Outside(f"{setup.parameter} = {z[-1]:.8g} lies outside its domain")
    return out


def _step(x, rel):
    return rel * max(1.0, abs(x))


def gap_gradient(setup, graze, z, rel=1e-7):
    """∂γ/∂z by central differences (γ is smooth across the corner)."""
    out = np.empty(z.size)
    for j in range(z.size):
        d = _step(z[j], rel)
        zp, zm = z.copy(), z.copy()
        zp[j] += d
        zm[j] -= d
        out[j] = (graze.gap(setup, zp)[0] - graze.gap(setup, zm)[0]) / (2 * d)
    return out


def phi_rows(setup, z, base, rel=1e-7, side=0.0):
    """The rows [M − I, ∂φ/∂Ω, ∂φ/∂p] of the Jacobian of φ − s at z (∂φ/∂p by central
    differences, or one-sided towards ``side`` = ±1)."""
    n = z.size - 2
    J = np.empty((n, n + 2))
    J[:, :n] = base.monodromy - np.eye(n)
    J[:, n] = base.sensitivity
    d = _step(z[-1], rel)
    zp = z.copy()
    if side:  # second order, both points on one side: (−3 f0 + 4 f1 − f2) / 2h
        zp[-1] += side * d
        zq = z.copy()
        zq[-1] += 2 * side * d
        J[:, -1] = (4 * _must(setup, zp).state - _must(setup, zq).state - 3 * base.state) / \
            (2 * side * d)
    else:
        zm = z.copy()
        zp[-1] += d
        zm[-1] -= d
        plus, minus = setup.evaluate(zp), setup.evaluate(zm)
        if plus is None or minus is None:  # at the edge of the domain: one-sided
            other = minus if plus is None else plus
            if other is None:
                raise Outside(f"{setup.parameter} = {z[-1]:.8g}: both differences outside "
                              f"its domain")
            J[:, -1] = (other.state - base.state) / (d if plus is not None else -d)
        else:
            J[:, -1] = (plus.state - minus.state) / (2 * d)
    return J


def null_vector(A, previous=None):
    """Unit null vector of the 3×4 matrix A, oriented along ``previous``."""
    t = np.linalg.svd(A)[2][-1]
    if previous is not None and float(t @ previous) < 0:
        t = -t
    return t / np.linalg.norm(t)


class Corner(NamedTuple):
    """A located corner: z = (s, Ω, p) on the free side, the PeriodMap there, the
    grazing extremum, the tangent of the free branch (pointing into the free side) and
    the gradient of γ."""

    z: np.ndarray
    data: object
    graze: Graze
    free_tangent: np.ndarray
    gap_gradient: np.ndarray


def locate_corner(setup, graze, z0):
    """The corner near z0: φ(s) − s = 0, g = 0, γ = FREE_SIDE (``free_point``).  Returns a
    Corner, or a string saying why it failed."""
    r = free_point(setup, graze, z0, FREE_SIDE)
    return r if isinstance(r, str) else Corner(r[0], r[1], graze, r[2], r[3])


def free_point(setup, graze, z0, target):
    """The point of the curve's free branch with gap γ = ``target`` (≥ FREE_SIDE), from
    z0: φ(s) − s = 0, g = 0, γ = target by Newton, the derivatives of g (and ∂φ/∂p)
    one-sided towards the free side and each iterate kept on it, so that only the smooth
    free-side map is ever differentiated.  Returns (z, PeriodMap, the tangent of the free
    branch pointing into the free side, ∇γ), or a string saying why it failed."""
    try:
        return _free_point(setup, graze, z0, target)
    except Outside as e:
        return str(e)


def _free_rows(setup, z, base, grad):
    """[φ − s; g] rows of the Jacobian at z, by differences of second order with both
    points on the free side (the direction in which γ grows)."""
    side = np.where(grad >= 0.0, 1.0, -1.0)
    rows = np.empty((z.size - 1, z.size))
    rows[:-1] = phi_rows(setup, z, base, CORNER_FD, side[-1])
    g0 = setup.g(base)
    for j in range(z.size):
        d = side[j] * _step(z[j], CORNER_FD)
        z1, z2 = z.copy(), z.copy()
        z1[j] += d
        z2[j] += 2 * d
        rows[-1, j] = (4 * setup.g(_must(setup, z1)) - setup.g(_must(setup, z2)) - 3 * g0) / \
            (2 * d)
    return rows


def _free_point(setup, graze, z0, target):
    z = np.asarray(z0, dtype=float).copy()
    for it in range(CORNER_ITER + 1):
        base = setup.evaluate(z)
        gam = graze.gap(setup, z)[0]
        if base is None or not math.isfinite(gam):
            return f"the orbit was lost at Ω = {z[-2]:.8g}, {setup.parameter} = {z[-1]:.8g}"
        grad = gap_gradient(setup, graze, z)
        if gam < 0.5 * target:  # back onto the free side first
            z = z + (target - gam) * grad / float(grad @ grad)
            continue
        rows = _free_rows(setup, z, base, grad)
        F = np.concatenate((base.state - z[:-2], [setup.g(base), gam - target]))
        if np.max(np.abs(F)) <= 0.1 * CORNER_RESIDUAL or \
                (it == CORNER_ITER and np.max(np.abs(F)) <= CORNER_RESIDUAL):
            t = null_vector(rows)
            return z, base, (t if t @ grad > 0 else -t), grad
        if it == CORNER_ITER:
            break
        try:
            z = z + np.linalg.solve(np.vstack([rows, grad]), -F)
        except np.linalg.LinAlgError:
            return (f"singular corner system at Ω = {z[-2]:.8g}, {setup.parameter} = "
                    f"{z[-1]:.8g}")
    return (f"Newton did not converge on the corner near Ω = {z0[-2]:.8g}, "
            f"{setup.parameter} = {z0[-1]:.8g}")


def gamma_rows(setup, graze, z, base, grad=None):
    """The Jacobian (3×4) of Γ = [φ − s; γ] at z on the free side: M − I and ∂φ/∂Ω exact,
    ∂φ/∂p one-sided towards the free side, ∂γ/∂z central (or ``grad``)."""
    grad = gap_gradient(setup, graze, z) if grad is None else grad
    return np.vstack([phi_rows(setup, z, base, side=1.0 if grad[-1] >= 0 else -1.0), grad])


def _to_free_side(setup, graze, z, grad, target):
    """z moved along ∇γ to the gap ``target`` if it lies short of it by more than half."""
    gam = graze.gap(setup, z)[0]
    if not math.isfinite(gam):
        return None, gam
    if gam < 0.5 * target:
        z = z + (target - gam) * grad / float(grad @ grad)
        gam = graze.gap(setup, z)[0]
    return z, gam


def gamma_point(setup, graze, z_pred, ell, value, grad, max_iter=10, tol=1e-11):
    """The point of Γ with ℓ·z = value: φ(s) − s = 0, γ = FREE_SIDE, by Newton with each
    iterate kept on the free side (there φ is smooth and its derivatives exact, so the
    iteration converges quadratically).  Returns (z, PeriodMap, iterations) or None."""
    try:
        return _gamma_point(setup, graze, z_pred, ell, value, grad, max_iter, tol)
    except Outside:
        return None


def _gamma_point(setup, graze, z_pred, ell, value, grad, max_iter, tol):
    z = np.asarray(z_pred, float).copy()
    A = np.empty((z.size, z.size))
    A[-2], A[-1] = ell, grad
    for it in range(max_iter + 1):
        z, gam = _to_free_side(setup, graze, z, grad, FREE_SIDE)
        if z is None:
            return None
        base = setup.evaluate(z)
        if base is None:
            return None
        R = np.concatenate((base.state - z[:-2], [float(ell @ z) - value,
                                                 gam - FREE_SIDE]))
        if np.max(np.abs(R)) <= tol * max(1.0, float(np.max(np.abs(z)))):
            return z, base, it
        if it == max_iter:
            return None
        A[:-2] = phi_rows(setup, z, base, side=1.0 if grad[-1] >= 0 else -1.0)
        try:
            z = z - np.linalg.solve(A, R)
        except np.linalg.LinAlgError:
            return None
    return None


class GammaPoint(NamedTuple):
    """A point of Γ: z, the PeriodMap, the unit tangent, the step that reached it, and
    whether it lies on a bound of the parameter."""

    z: np.ndarray
    data: object
    tangent: np.ndarray
    step: float
    on_bound: bool = False


def follow_gamma(setup, graze, z0, t0, bounds, cfg, visit, ds_max=0.02):
    """Continue Γ of ``graze`` from z0 along t0 (tangent predictor, the corrector of
    ``gamma_point`` on the hyperplane normal to the tangent, step control as in
    ``pseudo_arclength``) until ``visit(point)`` returns a reason to stop, p reaches a
    bound (the last point lies on it) or the steps shrink below ds_min.  Returns
    (points, reason): reason "bound", "stalled", "max_points" or visit's."""
    lo, hi = bounds
    base = setup.evaluate(z0)
    grad = gap_gradient(setup, graze, z0)
    try:
        t = null_vector(gamma_rows(setup, graze, z0, base, grad), t0)
    except (Outside, AttributeError):
        return [], "stalled"
    pts = [GammaPoint(np.asarray(z0, float), base, t, 0.0)]
    reason = visit(pts[0])
    if reason:
        return pts, reason
    h = min(cfg.ds, ds_max)
    while len(pts) < cfg.max_points:
        p = pts[-1]
        z_pred = p.z + h * p.tangent
        hit = gamma_point(setup, graze, z_pred, p.tangent, float(p.tangent @ z_pred), grad,
                          cfg.max_iter)
        ok = hit is not None
        if ok:
            z, data, its = hit
            grad_new = gap_gradient(setup, graze, z)
            try:
                t_new = null_vector(gamma_rows(setup, graze, z, data, grad_new), p.tangent)
            except Outside:
                t_new = None
            ok = t_new is not None and np.all(np.isfinite(t_new))
        if ok:
            angle = math.acos(min(1.0, abs(float(t_new @ p.tangent))))
            ok = angle <= cfg.max_angle and \
                float(np.linalg.norm(z - p.z)) <= 1.5 * h
        if not ok:
            h *= 0.5
            if h < cfg.ds_min:
                return pts, "stalled"
            continue
        grad = grad_new
        if not lo <= z[-1] <= hi:  # land on the bound
            bound = hi if z[-1] > hi else lo
            w = (bound - p.z[-1]) / (z[-1] - p.z[-1])
            e_p = np.zeros(z.size)  # the parameter's axis (z = (state, Ω, p))
            e_p[-1] = 1.0
            hit = gamma_point(setup, graze, p.z + w * (z - p.z), e_p, bound, grad,
                              cfg.max_iter)
            if hit is None:
                return pts, "stalled"
            z, data, its = hit
            z[-1] = bound  # (to round-off already)
            pts.append(GammaPoint(z, data, t_new, h, True))
            reason = visit(pts[-1])
            return pts, reason or "bound"
        pts.append(GammaPoint(z, data, t_new, h))
        reason = visit(pts[-1])
        if reason:
            return pts, reason
        if its >= 6:
            h = max(cfg.ds_min, 0.5 * h)
        elif its <= 3:
            grow = 1.5 if angle <= 1e-12 else min(1.5, max(0.5, 0.6 * cfg.max_angle / angle))
            h = min(ds_max, max(cfg.ds_min, grow * h))
    return pts, "max_points"


class Cut:
    """Points on the cut ℓ·(z − z_ref) = 0 through a point z_ref near Γ, at a given gap:
    φ(s) − s = 0, ℓ·(z − z_ref) = 0, γ = target, by Newton (the rows of φ − s at each
    iterate — M is continuous across Γ, with a √b term — and the gradient of γ, which is
    smooth, from z_ref)."""

    def __init__(self, setup, graze, z_ref, ell, base=None):
        self.setup, self.graze = setup, graze
        self.z_ref, self.ell = np.asarray(z_ref, float), np.asarray(ell, float)
        self.grad = gap_gradient(setup, graze, self.z_ref)
        self.last = self.z_ref

    def point(self, target, start=None):
        """(z, PeriodMap) with γ = target on the cut, or None."""
        z = (self.last if start is None else start).copy()
        A = np.empty((z.size, z.size))
        A[-2], A[-1] = self.ell, self.grad
        for it in range(CUT_ITER):
            if target > 0.0:
                z, gam = _to_free_side(self.setup, self.graze, z, self.grad, target)
                if z is None:
                    return None
            else:
                gam = self.graze.gap(self.setup, z)[0]
            base = self.setup.evaluate(z)
            if base is None or not math.isfinite(gam):
                return None
            R = np.concatenate((base.state - z[:-2], [self.ell @ (z - self.z_ref),
                                                     gam - target]))
            if np.max(np.abs(R)) <= CUT_TOL * max(1.0, float(np.max(np.abs(z)))):
                self.last = z
                return z, base
            side = (1.0 if self.grad[-1] >= 0 else -1.0) if target > 0.0 else \
                (-1.0 if self.grad[-1] >= 0 else 1.0)
            try:
                A[:-2] = phi_rows(self.setup, z, base, side=side)
            except Outside:
                return None
            try:
                z = z - np.linalg.solve(A, R)
            except np.linalg.LinAlgError:
                return None
        return None


class Offset(NamedTuple):
    """The curve's point on a cut of Γ: ``g_free`` (g at the grazing point, free side),
    and the root (z, PeriodMap, ρ = √depth) of g on the far side, if any within
    GRAZE_BAND."""

    g_free: float
    z: np.ndarray | None
    data: object
    rho: float


def offset(setup, graze, z_ref, ell, base=None, guess=None):
    """The Offset on the cut of Γ through z_ref normal to ``ell``: g on the free side at
    the grazing point, g_free, and the root ρ of g(ρ) = g at depth ρ² (g(0) = g_free,
    g ≈ g_free + c_g ρ), bracketed from ``guess`` (the last root) or from the slope c_g at
    a small ρ, then by Brent's method."""
    cut = Cut(setup, graze, z_ref, ell, base)
    free = cut.point(FREE_SIDE)
    if free is None:
        return None
    g0 = setup.g(free[1])
    none = Offset(g0, None, None, math.nan)
    cache = {}

    def f(rho):
        if rho == 0.0:
            return g0
        if rho not in cache:
            r = cut.point(-rho * rho)
            if r is None:
                raise ArithmeticError
            cache[rho] = r
        return setup.g(cache[rho][1])

    rho_max = math.sqrt(GRAZE_BAND)
    try:
        if guess is None or not guess > 0:
            r1 = 1e-4 * rho_max
            slope = (f(r1) - g0) / r1
            if slope * g0 >= 0.0 or slope == 0.0:
                return none
            guess = -g0 / slope
        a, b = 0.0, min(rho_max, 0.5 * guess)  # f(a) has the sign of g0
        while (f(b) > 0.0) == (g0 > 0.0):
            if b >= rho_max:
                return none
            a, b = b, min(rho_max, 2.0 * b)
        rho = brentq(f, a, b, xtol=1e-15, rtol=1e-13, maxiter=200)
    except (ArithmeticError, ValueError, RuntimeError):
        return none
    if rho == 0.0:
        return none
    try:
        f(rho)
    except ArithmeticError:
        return none
    z, data = cache[rho]
    return Offset(g0, z, data, rho)


def solve_curve_at_gap(setup, graze, z0, target):
    """A point of the curve itself with γ = target (|target| well beyond the reach of the
    differences): φ − s = 0, g = 0, γ = target by Newton, central differences."""
    try:
        return _solve_curve_at_gap(setup, graze, z0, target)
    except Outside:
        return None


def _solve_curve_at_gap(setup, graze, z0, target):
    z = np.asarray(z0, dtype=float).copy()
    for it in range(CUT_ITER):
        base = setup.evaluate(z)
        gam = graze.gap(setup, z)[0] if base is not None else math.nan
        if base is None or not math.isfinite(gam):
            return None
        g0 = setup.g(base)
        F = np.concatenate((base.state - z[:-2], [g0, gam - target]))
        if np.max(np.abs(F)) <= 1e-12 * max(1.0, float(np.max(np.abs(z)))):
            return z, base
        J = np.empty((z.size, z.size))
        J[:-2] = phi_rows(setup, z, base, FD_STEP)
        for j in range(z.size):
            d = _step(z[j], FD_STEP)
            zp, zm = z.copy(), z.copy()
            zp[j] += d
            zm[j] -= d
            J[-2, j] = (setup.g(_must(setup, zp)) - setup.g(_must(setup, zm))) / (2 * d)
        J[-1] = gap_gradient(setup, graze, z, FD_STEP)
        try:
            z = z + np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            return None
    return None
