"""Natural-parameter and pseudo-arclength continuation of G(x, λ) = 0, with fold and
period-doubling points detected by test functions and located by a root finder.

Generic part: ``pseudo_arclength(problem, x0, lam0, ...)`` for any ``problem(x, lam)``
returning (G, G_x, G_λ, info).  Pseudo-arclength (Keller): the extended system

    G(x, λ) = 0,    t₀ᵀ (z − z₀) − Δs = 0,    z = (x, λ)

has a non-singular Jacobian at regular folds, so the branch is traced through them.
Predictor z₀ + Δs t₀ with the unit tangent t₀ (null vector of [G_x G_λ], oriented so that
t₀·t₋₁ > 0); bordered Newton corrector; Δs grows after easy corrections and shrinks after
hard ones or a large turn of the tangent.  Notebook 04 shows each piece.

Test functions (ψ changes sign between two points ⇒ special point in between, located by
Brent's method on the arclength of the predictor, to ~1e-12 in λ): a fold is detected by
a sign change of the λ-component of the tangent and located as a root of det(G_x) (for
shooting det(M − I): a multiplier passes +1); period doubling by det(M + I) (a multiplier
passes −1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = ["ContinuationError", "ContinuationPoint", "pseudo_arclength",
           "natural_continuation", "tangent"]


class ContinuationError(RuntimeError):
    """Continuation failed; ``where`` is the last good parameter value."""

    def __init__(self, message, where=None, points=None):
        super().__init__(message)
        self.where = where
        self.points = points or []


@dataclass
class ContinuationPoint:
    x: np.ndarray
    lam: float
    tangent: np.ndarray
    info: dict = field(default_factory=dict)
    newton_iterations: int = 0
    step: float = 0.0


def tangent(Gx, Glam, previous=None, direction=1.0):
    """Unit null vector of [G_x G_λ], oriented along ``previous`` (or with sign(dλ) =
    ``direction`` at the start)."""
    Gx = np.atleast_2d(Gx)
    t = None
    if Gx.shape == (2, 2):  # the null vector of two rows is their cross product
        (a0, a1), (b0, b1) = Gx.tolist()
        a2, b2 = float(Glam[0]), float(Glam[1])
        t = np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
        if not np.any(t):
            t = None
    if t is None:
        A = np.column_stack([Gx, np.asarray(Glam).reshape(-1, 1)])
        t = np.linalg.svd(A)[2][-1]
    if previous is not None:
        if float(t @ previous) < 0:
            t = -t
    elif t[-1] * direction < 0:
        t = -t
    return t / np.linalg.norm(t)


def _solve(A, b):
    """A x = b; Cramer's rule for the 3x3 bordered systems of shooting (a plain-Python
    product is several times faster than a LAPACK call at this size), else LAPACK.
    None if singular."""
    if A.shape == (3, 3):
        (a, b_, c), (d, e, f), (g, h, i) = A.tolist()
        x, y, z = b.tolist()
        co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * co0 + b_ * co1 + c * co2
        if det == 0.0 or not math.isfinite(det):
            return None
        return np.array([
            (x * co0 + b_ * (f * z - y * i) + c * (y * h - e * z)) / det,
            (a * (y * i - f * z) + x * co1 + c * (d * z - y * g)) / det,
            (a * (e * z - y * h) + b_ * (y * g - d * z) + x * co2) / det])
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return None


def _correct(problem, z_pred, t0, tol, max_iter):
    """Bordered Newton on [G(z); t0·(z − z_pred)] = 0.

    Converged when ‖G‖ ≤ tol·max(1, ‖z‖) and the arclength condition holds to the same
    tolerance.  Returns (z, (G, G_x, G_λ, info) at z, iterations) or (None, None, its)."""
    z = z_pred.copy()
    m = z.size - 1
    for it in range(max_iter + 1):
        ev = problem(z[:m], z[m])
        G, Gx, Glam, info = ev
        g2 = float(G @ G)
        if not math.isfinite(g2):
            return None, None, it
        scale = tol * max(1.0, math.sqrt(float(z @ z)))
        c = float(t0 @ (z - z_pred))
        if g2 <= scale * scale and abs(c) <= scale:
            return z, ev, it
        if it == max_iter:
            break
        J = np.empty((m + 1, m + 1))
        J[:m, :m] = Gx
        J[:m, m] = Glam
        J[m] = t0
        rhs = np.empty(m + 1)
        rhs[:m] = -G
        rhs[m] = -c
        dz = _solve(J, rhs)
        if dz is None:
            return None, None, it
        z = z + dz
    return None, None, max_iter


def pseudo_arclength(problem, x0, lam0, lam_bounds, ds=0.02, ds_min=1e-6, ds_max=0.05,
                     direction=1.0, max_points=2000, tol=1e-11, max_iter=8,
                     max_angle=0.15, tests=None, locate_tol=1e-12,
                     initial_tangent=None, detect_guard=1e-9, stop=None, partial=False,
                     maxima=None, reject=None):
    """Trace the branch of ``problem`` through (x0, λ0) until λ leaves ``lam_bounds`` or
    ``max_points`` is reached.

    ``tests``: {name: ψ(point) -> float, or (detect, locate)}: a sign change of ``detect``
    between two points (both |detect| > ``detect_guard``) is located as a root of
    ``locate`` (the same function by default).
    ``maxima``: {name: v(point) -> float}: an interior local maximum of ``v`` along the
    branch (v rises then falls over three consecutive points) is located by bounded Brent
    minimisation of −v over the arclength between the outer two (to ``locate_tol``).
    ``stop(point) -> str | None``: ends the branch with that reason (e.g. a closed loop).
    ``reject(point) -> bool``: a corrected point to refuse (the step is halved and retried,
    as after a failed correction), e.g. one that jumped onto another branch.
    ``partial=True``: a stalled corrector ends the branch (reason recorded) instead of
    raising ``ContinuationError``.
    Returns (points, special, reason) with special a list of (name, ContinuationPoint,
    index); the last point lies exactly on the λ bound that was crossed (if any).
    """
    lo, hi = lam_bounds
    x0 = np.asarray(x0, dtype=float)
    m = x0.size
    G, Gx, Glam, info = problem(x0, float(lam0))
    if initial_tangent is not None:
        t = tangent(Gx, Glam, previous=np.asarray(initial_tangent, dtype=float))
    else:
        t = tangent(Gx, Glam, direction=direction)
    pts = [ContinuationPoint(x0.copy(), float(lam0), t, info, 0, 0.0)]
    tests = tests or {}
    psi_prev = {k: (f[0] if isinstance(f, tuple) else f)(pts[0]) for k, f in tests.items()}
    special = []
    h = float(ds)
    while len(pts) < max_points:
        p = pts[-1]
        z0 = np.append(p.x, p.lam)
        z_pred = z0 + h * p.tangent
        z, ev, its = _correct(problem, z_pred, p.tangent, tol, max_iter)
        ok = z is not None
        if ok:
            t_new = tangent(ev[1], ev[2], previous=p.tangent)
            angle = math.acos(min(1.0, abs(float(t_new @ p.tangent))))
            ok = angle <= max_angle or 0.5 * h < ds_min  # a corner (grazing): accept
            if ok and reject is not None:
                ok = not reject(ContinuationPoint(z[:m].copy(), float(z[m]), t_new, ev[3],
                                                  its, h))
        if not ok:
            h *= 0.5
            if h < ds_min:
                msg = (f"continuation stalled at λ = {p.lam:.10g} (x = {p.x}): the corrector "
                       f"does not converge for steps down to {ds_min:g}")
                if partial:
                    return pts, special, msg
                raise ContinuationError(msg, p.lam, pts)
            continue
        q = ContinuationPoint(z[:m].copy(), float(z[m]), t_new, ev[3], its, h)
        out = not (lo <= q.lam <= hi)
        if out:  # land exactly on the bound: solve G(x, bound) = 0 on the secant
            q = _land(problem, p, q, hi if q.lam > hi else lo, tol, max_iter) or q
        # special points between p and q
        for name, test in tests.items():
            detect, locate = test if isinstance(test, tuple) else (test, test)
            psi_q = detect(q)
            if np.sign(psi_q) != np.sign(psi_prev[name]) and min(
                    abs(psi_q), abs(psi_prev[name])) > detect_guard:
                sp = _locate(problem, p, q, locate, tol, max_iter, locate_tol)
                if sp is not None:
                    special.append((name, sp, len(pts)))
            psi_prev[name] = psi_q
        pts.append(q)
        for name, value in (maxima or {}).items():
            if len(pts) >= 3:
                sp = _locate_maximum(problem, pts[-3], pts[-2], pts[-1], value, tol,
                                     max_iter, locate_tol)
                if sp is not None:
                    special.append((name, sp, len(pts) - 1))
        if out:
            return pts, special, f"reached the bound λ = {q.lam:.10g}"
        reason = stop(q) if stop is not None else None
        if reason:
            return pts, special, reason
        # step control from Newton effort and the turn of the tangent: aim at a turn of
        # 0.6·max_angle per step (grow at most 1.5×), halve after a hard correction
        if its >= 6:
            h = max(ds_min, 0.5 * h)
        elif its <= 3:
            grow = 1.5 if angle <= 1e-12 else min(1.5, max(0.5, 0.6 * max_angle / angle))
            h = min(ds_max, max(ds_min, grow * h))
    return pts, special, f"max_points = {max_points} reached"


def _point_at(problem, p, sigma, tol, max_iter):
    z0 = np.append(p.x, p.lam)
    z, ev, its = _correct(problem, z0 + sigma * p.tangent, p.tangent, tol, max_iter)
    if z is None:
        return None
    m = p.x.size
    t = tangent(ev[1], ev[2], previous=p.tangent)
    return ContinuationPoint(z[:m].copy(), float(z[m]), t, ev[3], its, sigma)


def _locate(problem, p, q, f, tol, max_iter, locate_tol):
    """Root of ψ between p and q, parametrised by the arclength σ along p's tangent."""
    z0 = np.append(p.x, p.lam)
    s_q = float(p.tangent @ (np.append(q.x, q.lam) - z0))
    cache = {}

    def psi(sigma):
        pt = _point_at(problem, p, sigma, tol, max_iter)
        if pt is None:
            raise ContinuationError(f"corrector failed while locating a special point near "
                                    f"λ = {p.lam:.10g}", p.lam)
        cache[sigma] = pt
        return f(pt)

    try:
        sigma = brentq(psi, 0.0, s_q, xtol=locate_tol, rtol=4 * np.finfo(float).eps,
                       maxiter=100)
    except (ValueError, ContinuationError):
        return None
    return cache.get(sigma) or _point_at(problem, p, sigma, tol, max_iter)


def _locate_maximum(problem, a, b, c, value, tol, max_iter, locate_tol):
    """The point of largest ``value`` between a and c when v(b) exceeds both (Brent's
    bounded minimisation on the arclength σ along a's tangent), else None."""
    va, vb, vc = value(a), value(b), value(c)
    if not (vb > va and vb >= vc and vb - max(va, vc) > 1e-13 * max(1.0, abs(vb))):
        return None
    z0 = np.append(a.x, a.lam)
    s_c = float(a.tangent @ (np.append(c.x, c.lam) - z0))
    if not s_c > 0:
        return None
    cache = {}

    def neg(sigma):
        pt = _point_at(problem, a, sigma, tol, max_iter)
        if pt is None:
            return -vb  # corrector failed here: never better than the sampled maximum
        cache[sigma] = pt
        return -value(pt)

    res = minimize_scalar(neg, bounds=(0.0, s_c), method="bounded",
                          options=dict(xatol=max(locate_tol, 1e-14 * s_c)))
    best = cache.get(res.x)
    if best is None or value(best) < vb:
        return b  # the sampled point is the best found (flat top, or corrector failures)
    return best


def _land(problem, p, q, bound, tol, max_iter):
    """The point of the branch between p and q with λ exactly ``bound`` (Newton in x)."""
    w = (bound - p.lam) / (q.lam - p.lam)
    x = p.x + w * (q.x - p.x)
    for it in range(max_iter):
        G, Gx, Glam, info = problem(x, bound)
        if np.linalg.norm(G) <= tol * max(1.0, np.linalg.norm(x)):
            t = tangent(Gx, Glam, previous=q.tangent)
            return ContinuationPoint(x.copy(), float(bound), t, info, it, 0.0)
        try:
            x = x - np.linalg.solve(Gx, G)
        except np.linalg.LinAlgError:
            return None
    return None


def natural_continuation(problem, x0, lams, tol=1e-11, max_iter=15):
    """Natural-parameter continuation: Newton in x at each λ of ``lams`` in turn, starting
    from the previous solution (secant-predicted).  Stops at the first failure and reports
    it (near a fold, G_x becomes singular and the branch turns back)."""
    x = np.asarray(x0, dtype=float)
    pts = []
    failure = None
    for i, lam in enumerate(lams):
        guess = x if len(pts) < 2 else pts[-1].x + (pts[-1].x - pts[-2].x) * (
            (lam - pts[-1].lam) / (pts[-1].lam - pts[-2].lam))
        xi = guess.copy()
        conv = False
        for it in range(max_iter):
            G, Gx, Glam, info = problem(xi, float(lam))
            if np.linalg.norm(G) <= tol * max(1.0, np.linalg.norm(xi)):
                conv = True
                break
            try:
                xi = xi - np.linalg.solve(Gx, G)
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(xi)):
                break
        if not conv:
            failure = (f"natural continuation failed at λ = {lam:.8g} after λ = "
                       f"{pts[-1].lam if pts else float('nan'):.8g}: Newton did not converge "
                       "(G_x singular or the branch turned back at a fold)")
            break
        pts.append(ContinuationPoint(xi.copy(), float(lam), np.zeros(x.size + 1), info, it))
        x = xi
    return pts, failure
