"""Frequency (and load) responses: continuation of periodic orbits found by shooting.

The shooting residual G(s, λ) = φ(nT; s, λ) − s, with G_s = M − I (monodromy) and
G_λ = ∂φ/∂λ (the Ω- or F-sensitivity integrated with the orbit), is handed to the generic
pseudo-arclength continuation; special points use the test functions det(M − I) (fold)
and det(M + I) (period doubling).  Notebook 04 walks through it.
"""
from __future__ import annotations

import numpy as np

from .branch import Branch, Divergence, PointKind, SpecialPoint
from ..solvers.continuation import (FINE_SETTINGS, START_RESIDUAL_FACTOR, ContinuationError,
                           ContinuationPoint, ContinuationResult, ContinuationSettings,
                           LocatedPoint, Status, correct, joined, point_at,
                           pseudo_arclength, tangent)
from ..model import validation as check
from ..model.mesh import Model
from ..solvers.shooting import (MAX_PERIOD, Orbit, ShootingError, ShootingProblem, multipliers_of,
                       periodic_orbit)
from ..solvers.shooting import ZERO_LOAD as _ZERO_LOAD
from .sweep import sweep
from .unbounded import unbounded_band

__all__ = ["frequency_response", "load_response", "period_doubling_branch",
           "switch", "continue_orbit", "rattle_response"]


def det_shift(M, s):
    """det(M + s I) (for 2x2 in closed form)."""
    if M.shape != (2, 2):
        return float(np.linalg.det(M + s * np.eye(M.shape[0])))
    return float((M[0, 0] + s) * (M[1, 1] + s) - M[0, 1] * M[1, 0])


_TESTS = {
    # fold: λ-component of the tangent changes sign; located where det(M − I) = 0
    "fold": (lambda p: float(p.tangent[-1]), lambda p: det_shift(p.data.monodromy, -1.0)),
    # period doubling: a multiplier passes −1
    "period-doubling": lambda p: det_shift(p.data.monodromy, 1.0),
    # grazing: a located extreme of u crosses a flank boundary u = ±1
    "grazing:u_min=1": lambda p: p.data.u_min - 1.0,
    "grazing:u_min=-1": lambda p: p.data.u_min + 1.0,
    "grazing:u_max=1": lambda p: p.data.u_max - 1.0,
    "grazing:u_max=-1": lambda p: p.data.u_max + 1.0,
}


def neimark_sacker_test(M) -> float:
    """Π_{i<j} (μ_i μ_j − 1) over the multipliers of M (real: the bialternate product's
    determinant det(M ⊙ M − I)): it changes sign where a complex pair crosses the unit
    circle (μ μ̄ = 1), and also where two real multipliers have product 1 (a neutral saddle,
    no bifurcation: ``_to_branch`` tells them apart).  For two states it is det M − 1 < 0."""
    mu = np.linalg.eigvals(M)
    prod = 1.0 + 0.0j
    for i in range(len(mu)):
        for j in range(i + 1, len(mu)):
            prod *= mu[i] * mu[j] - 1.0
    return float(prod.real)


# a system of more than two states: also a complex pair crossing the unit circle
_TESTS_N = dict(_TESTS, **{
    "neimark-sacker": lambda p: neimark_sacker_test(p.data.monodromy)})


def tests_for(model):
    """The test functions of a branch of ``model``: fold, period doubling and grazing;
    with more than two states also the Neimark–Sacker test."""
    return _TESTS_N if getattr(model, "n_states", 2) > 2 else _TESTS


NS_UNIT_TOL = 1e-6  # a located Neimark–Sacker point: a complex pair this close to |μ| = 1
# resonance peak: a local maximum of u_max along the branch
_MAXIMA = {"peak": lambda p: p.data.u_max}

GRAZING_NOTES = {
    "u_min=1": "u_min = 1: onset or end of tooth separation (contact loss)",
    "u_min=-1": "u_min = -1: onset or end of back-flank (coast-side) contact",
    "u_max=1": "u_max = 1: the orbit no longer reaches drive-flank contact",
    "u_max=-1": "u_max = -1: the orbit stays in back-flank contact throughout",
}


def _to_branch(model, period, parameter, omega_fixed, res, origin=""):
    """A Branch from a ContinuationResult of the shooting problem."""
    pts, special = res.points, res.special
    n = len(pts)
    lam = np.array([p.lam for p in pts])
    if parameter == "omega":
        om, ld = lam, np.full(n, model.load)
    else:
        om, ld = np.full(n, omega_fixed), lam
    states = np.array([p.x for p in pts])
    mus = np.array([multipliers_of(p.data.monodromy) for p in pts])
    # extremes located during the converged corrector evaluation at each point
    umax = np.array([p.data.u_max for p in pts])
    umin = np.array([p.data.u_min for p in pts])
    sps, notes = [], list(res.notes)
    for name, p, idx in special:
        kind, _, which = name.partition(":")
        note = GRAZING_NOTES.get(which, "")
        if kind == "neimark-sacker":
            note = _torus_note(p.data.monodromy, p.lam, notes)
            if note is None:
                continue
        om_p = p.lam if parameter == "omega" else omega_fixed
        load_p = model.load if parameter == "omega" else p.lam
        sps.append(SpecialPoint(kind=PointKind(kind), omega=float(om_p),
                                load=float(load_p),
                                u_max=p.data.u_max, u_min=p.data.u_min,
                                multipliers=multipliers_of(p.data.monodromy), state=p.x.copy(),
                                period=period, index=idx,
                                note=note,
                                model=model if parameter == "omega"
                                else model.replace(load=float(p.lam)),
                                monodromy=np.array(p.data.monodromy)))
    sps = _distinct(sorted(sps, key=lambda sp: sp.index))
    return Branch(model=model, period=period, parameter=parameter, omega=om, load=ld,
                  state=states, u_max=umax, u_min=umin, multipliers=mus,
                  special_points=sps,
                  newton_iterations=np.array([p.newton_iterations for p in pts]),
                  steps=np.array([p.step for p in pts]), end_reason=res.message,
                  status=res.status, origin=origin, ends=res.ends or (res.status,),
                  notes=notes, settings=res.settings)


def _torus_note(M, lam, notes):
    """The note of a located Neimark–Sacker point (the angle θ of its pair e^{±iθ}), or
    None — and why in ``notes`` — when no complex pair lies on the unit circle there (two
    real multipliers of product 1: a neutral saddle, not a bifurcation)."""
    mu = multipliers_of(M)
    pair = [m for m in mu if m.imag > 1e-8 and abs(abs(m) - 1.0) < NS_UNIT_TOL]
    if not pair:
        notes.append(f"the Neimark–Sacker test vanishes at λ = {lam:.10g} without a complex "
                     "pair on the unit circle (two real multipliers of product 1: a neutral "
                     "saddle, not a bifurcation): not reported")
        return None
    theta = float(np.angle(pair[0]))
    return (f"a complex pair e^(±iθ), θ = {theta:.6f} rad, crosses the unit circle: a "
            f"torus (quasi-periodic motion, a second frequency θ/2π = "
            f"{theta / (2 * np.pi):.6f} of the orbit's, modulo 1) is born or dies")


def _distinct(points):
    """Special points without repeats (one located on both the first and the closing step
    of a loop, or met twice by a period-2n branch that visits each orbit once per
    stroboscopic point)."""
    out = []
    for p in points:
        if not any(q.kind == p.kind and abs(q.omega - p.omega) <= 1e-9 * max(1.0, p.omega)
                   and abs(q.u_max - p.u_max) <= 1e-9 * max(1.0, abs(p.u_max))
                   and abs(q.u_min - p.u_min) <= 1e-9 * max(1.0, abs(p.u_min))
                   for q in out):
            out.append(p)
    return out


def frequency_response(model, omega=(0.3, 2.5), period=1, start="low", guess=None,
                       steps_per_period=None, max_amplitude=None, settings=None,
                       **options) -> Branch:
    """Period-``period`` branch over ``omega = (low, high)`` by pseudo-arclength
    continuation from a shooting solution at one end (``start`` = "low" or "high"),
    with stability and located folds and period-doubling points.

    Follows the branch through folds; stops when Ω leaves the range (or after
    ``max_points``).  ``settings``/``options``: the ``ContinuationSettings`` (ds, ds_max,
    tol, max_angle, …; default ``DEFAULT_SETTINGS``).  ``max_amplitude``: end the branch
    where (u_max − u_min)/2 exceeds it (inside a parametric instability tongue at low damping
    the in-contact response grows without bound).  If the branch folds back and leaves
    through the starting end, or is ended by ``max_amplitude``, the branch through the other
    end is traced as well and joined as a second ``segment``.  Without mean load (load = 0,
    period 1, no guess) the motions that touch neither flank form a continuum; the impacting
    (rattle) orbits are traced instead (``rattle_response``).
    Raises ``ShootingError``/``ContinuationError`` saying where it failed.
    """
    check.model(model, systems=True)
    lo, hi = check.omega_interval(omega)
    period = check.count("period", period, 1, MAX_PERIOD, what="excitation periods")
    start = check.choice("start", start, ("low", "high"))
    guess = None if guess is None else check.state("guess", guess, n=model.n_states)
    for w in (lo, hi):
        check.steps(steps_per_period, w, model.harmonics)
    cfg = ContinuationSettings.resolve(settings, **options)
    if model.load == 0.0 and period == 1 and guess is None:
        if not isinstance(model, Model):
            raise ValueError(f"load = 0 (no mean load): the motions of a "
                             f"{type(model).__name__} that touch neither flank form a "
                             f"continuum, and the search for its rattle orbits runs the mesh "
                             f"model's sweeps; give a load > 0, or a guess of an impacting "
                             f"orbit (periodic_orbit(..., guess=...))")
        return rattle_response(model, (lo, hi), steps_per_period=steps_per_period,
                               settings=cfg)
    problem = ShootingProblem(model, period, "omega", steps_per_period=steps_per_period)
    too_large = _AmplitudeStop(max_amplitude, model)

    def trace(end, guess):
        orb = periodic_orbit(model, end, period=period, guess=guess, tol=cfg.tol,
                             steps_per_period=steps_per_period)
        return pseudo_arclength(problem, orb.state0, end, (lo, hi), cfg,
                                direction=1.0 if end == lo else -1.0,
                                tests=tests_for(model),
                                maxima=_MAXIMA, stop=too_large, parameter="Ω")

    first, other = (lo, hi) if start == "low" else (hi, lo)
    try:
        res = trace(first, guess)
        origin = f"period-{period}" if period == 1 else f"period-{period} from Ω = {first:.6g}"
        br = _to_branch(model, period, "omega", None, res, origin)
        back = abs(res.points[-1].lam - first) < 1e-12 * max(1.0, first) and len(res.points) > 1
        if back or res.status in (Status.AMPLITUDE_BOUND, Status.UNBOUNDED):
            # the branch folded back and left through the starting end (the orbit settled on
            # there was not on the branch that reaches the other end), or it grew past the
            # amplitude bound, or diverges: trace the branch through the other end too
            br = _join(br, _to_branch(model, period, "omega", None, trace(other, None),
                                      origin))
        too_large.mark(br)
    except (ShootingError, ContinuationError) as e:
        if model.load == 0.0 and ZERO_LOAD not in str(e):
            raise type(e)(f"{e}.  {ZERO_LOAD}") from e
        raise
    if model.load == 0.0:
        floating = (br.u_min > -1.0) & (br.u_max < 1.0)
        if np.any(floating):
            w = br.omega[floating]
            raise ShootingError(f"the branch contains motions that touch neither flank "
                                f"(Ω {w.min():.4g}–{w.max():.4g}).  {ZERO_LOAD}")
    return br


def rattle_response(model, omega, probes=25, steps_per_period=None, settings=None) -> Branch:
    """Period-1 branches of a pair without mean load (load = 0, gear rattle at idle).

    Without mean load the motions that touch neither flank form a continuum (any offset in
    the backlash; a multiplier is exactly +1), so there is no branch to continue from the
    static equilibrium.  The impacting orbits (single- or double-sided rattle) are isolated:
    up and down sweeps over ``probes`` frequencies settle onto them, each one found is
    refined by shooting and continued both ways until it stops touching a flank (the
    "floating" end) or leaves the range.  The pieces are the ``segment`` s of one Branch.
    Raises ``ShootingError`` when no impacting orbit is found (the pair floats throughout).
    """
    lo, hi = omega
    grid = np.linspace(lo, hi, probes)
    pair = sweep(model, grid, "both", periods=300, record=20)
    found = []
    for sw in pair:
        for w, umax, umin, per, s in zip(sw.omega, sw.u_max, sw.u_min, sw.period,
                                         sw.end_state):
            if per == 1 and (umax > 1.0 or umin < -1.0):
                try:
                    o = periodic_orbit(model, w, guess=s, steps_per_period=steps_per_period)
                except ShootingError:
                    continue
                if np.min(np.abs(o.multipliers - 1.0)) > 1e-6 and (o.u_max > 1.0 or
                                                                    o.u_min < -1.0):
                    found.append(o)
    pieces = []
    for o in sorted(found, key=lambda o: o.omega):
        if any(_on_branch(b, o) for b in pieces):
            continue
        pieces.append(continue_orbit(o, omega=(lo, hi), settings=settings,
                                     origin=f"rattle orbit at Ω = {o.omega:.6f} (load = 0)"))
    if not pieces:
        raise ShootingError(f"no impacting period-1 orbit found over Ω = ({lo:g}, {hi:g}) "
                            f"(sweeps at {probes} frequencies settle on floating motions).  "
                            f"{ZERO_LOAD}")
    br = pieces[0]
    for b in pieces[1:]:
        br = _join(br, b)
    return br


def _on_branch(b, orbit, tol=1e-3):
    """The orbit lies on branch ``b``: within ``tol`` of the branch interpolated at its Ω."""
    return any(np.linalg.norm(o.state - orbit.state0) < tol for o in b.at(orbit.omega))


ZERO_LOAD = _ZERO_LOAD


def _join(a: Branch, b: Branch) -> Branch:
    """Two separately traced segments of a response as one Branch (``segment`` = 0, 1)."""
    n = len(a)
    sps = list(a.special_points)
    for p in b.special_points:
        p.index += n
        sps.append(p)
    cat = np.concatenate
    return Branch(model=a.model, period=a.period, parameter=a.parameter,
                  omega=cat([a.omega, b.omega]), load=cat([a.load, b.load]),
                  state=cat([a.state, b.state]), u_max=cat([a.u_max, b.u_max]),
                  u_min=cat([a.u_min, b.u_min]),
                  multipliers=cat([a.multipliers, b.multipliers]), special_points=sps,
                  newton_iterations=cat([a.newton_iterations, b.newton_iterations]),
                  steps=cat([a.steps, b.steps]),
                  segment=cat([a.segment, b.segment + a.segment.max() + 1]),
                  end_reason=f"{a.end_reason}; second segment: {b.end_reason}",
                  status=b.status, origin=a.origin, divergences=a.divergences + b.divergences,
                  amplitude_cuts=a.amplitude_cuts + b.amplitude_cuts,
                  ends=a.ends + b.ends,
                  notes=a.notes + b.notes, settings=a.settings)


def load_response(model, omega, load=(0.05, 3.0), period=1, start="high", guess=None,
                  steps_per_period=None, settings=None, **options) -> Branch:
    """Branch of period-``period`` orbits against the mean load F at fixed Ω, traced from
    ``start`` ("high": heavy load, contact kept; or "low"); ``settings``/``options`` as in
    ``frequency_response``."""
    check.model(model, systems=True)
    lo, hi = check.interval("load", load, 0.0)
    if lo == 0.0:
        raise ValueError(f"load must be a (low, high) range with low > 0, got {load!r}: "
                         f"{ZERO_LOAD}")
    omega = check.omega(omega)
    period = check.count("period", period, 1, MAX_PERIOD, what="excitation periods")
    start = check.choice("start", start, ("low", "high"))
    guess = None if guess is None else check.state("guess", guess, n=model.n_states)
    check.steps(steps_per_period, omega, model.harmonics)
    cfg = ContinuationSettings.resolve(settings, **options)
    F0 = hi if start == "high" else lo
    m0 = model.replace(load=F0)
    orb = periodic_orbit(m0, omega, period=period, guess=guess, tol=cfg.tol,
                         steps_per_period=steps_per_period)
    problem = ShootingProblem(model, period, "load", omega=omega,
                               steps_per_period=steps_per_period)
    res = pseudo_arclength(problem, orb.state0, F0, (lo, hi), cfg,
                           direction=-1.0 if start == "high" else 1.0,
                           tests=tests_for(model),
                           maxima=_MAXIMA, parameter="F")
    return _to_branch(model, period, "load", omega, res,
                      f"period-{period} against load at Ω = {omega:.6g}")


def period_doubling_branch(model, point: SpecialPoint, omega=(0.3, 2.5), **options) -> Branch:
    """The period-2n branch born at the period-doubling ``point`` of a branch of ``model``
    (the same as ``switch(point, omega, **options)``; ``model`` must be the point's)."""
    if not isinstance(point, SpecialPoint):
        raise ValueError(f"point must be a SpecialPoint of kind 'period-doubling' (from "
                         f"branch.period_doublings()), got {type(point).__name__}")
    if point.model is not None and model is not None and \
            model.replace(load=point.load) != point.model:
        raise ValueError("model differs from the model of the branch the point was found "
                         "on; use hl.switch(point, omega) (the point carries its model)")
    if point.model is None:
        point.model = check.model(model, systems=True).replace(load=point.load)
    return switch(point, omega, **options)


def switch(point: SpecialPoint, omega=(0.3, 2.5), steps_per_period=None, max_amplitude=None,
           origin=None, settings=None, **options) -> Branch:
    """Switch at a period-doubling point (``branch.period_doublings()[i]``) onto the
    period-2n branch and continue it in Ω.

    At the point, M has the multiplier −1 with eigenvector v (``point.critical_vector``);
    the doubled-period map has a pitchfork there whose new arm leaves along (v, 0).  The
    first point is corrected on the hyperplane orthogonal to that direction, then the
    branch is continued until it merges with the period-n branch again (at another period
    doubling, or at this one after a closed loop: detected as a branch point of the
    doubled-period map, where the tangent's Ω-component changes sign while det(M − I) does
    not), leaves the Ω range, or the corrector stalls (then the branch traced so far is
    returned and ``end_reason`` says where and why).  ``max_amplitude``: end the branch
    where the orbit's half peak-to-peak (u_max − u_min)/2 exceeds it (a branch growing
    without bound).  ``settings``/``options``: default ``FINE_SETTINGS``.
    """
    if not isinstance(point, SpecialPoint) or point.kind != "period-doubling":
        got = f"kind {point.kind!r}" if isinstance(point, SpecialPoint) else \
            type(point).__name__
        raise ValueError(f"point must be a period-doubling SpecialPoint (from "
                         f"branch.period_doublings()), got {got}")
    lo, hi = check.omega_interval(omega)
    if not lo <= point.omega <= hi:
        raise ValueError(f"the period-doubling point at Ω = {point.omega:.8g} lies outside "
                         f"omega = ({lo:g}, {hi:g})")
    check.steps(steps_per_period, lo, point.model.harmonics)
    cfg = ContinuationSettings.resolve(settings or FINE_SETTINGS, **options)
    model, n = point.model, point.period
    n2 = 2 * n
    v = point.critical_vector
    problem = ShootingProblem(model, n2, "omega", steps_per_period=steps_per_period)
    t0 = np.append(v, 0.0)
    z0 = np.append(point.state, point.omega)

    def closes_after_n(x, data, limit):
        """The orbit closes after n periods (gap below ``limit``): a period-n orbit."""
        return float(np.linalg.norm(data.poincare[n] - x)) <= limit

    z, ev, its, h = _first_doubled_point(problem, point, t0, z0, cfg, closes_after_n)
    # continue in the direction of increasing distance from the period-n orbit
    t = tangent(ev.jacobian, ev.parameter_derivative, previous=t0)
    too_large = _AmplitudeStop(max_amplitude, model)
    crossed = _branch_point_watch()
    back = _closure_watch(problem, z0, cfg)

    def merged(q):
        """End just past the branch point where the branch rejoins the period-n branch
        (at another period doubling, or at this one after a closed loop).  Where the
        branch point is not seen (the tangent's Ω-component has no clear sign where the
        period-n orbit is in contact, linear, at its period doubling: the period-2n
        family is a vertical segment there), the branch still ends when it comes back
        to its start (``_closure_watch``), instead of lapping its family."""
        if crossed(q):
            return Status.MERGED, (f"merged with the period-{n} branch at a period "
                                   f"doubling near Ω = {q.lam:.8g}")
        if back(q) is not None:
            return Status.MERGED, (f"merged with the period-{n} branch at the period "
                                   f"doubling where it was born, Ω = {point.omega:.8g}, "
                                   "after a closed loop through the orbits' stroboscopic "
                                   "points")
        return too_large(q)

    def fell_back(q):
        """A point that closes after n periods lies on the period-n branch (whose orbits
        also solve the doubled-period problem): the step jumped across the branch point
        onto it; refuse it so that a shorter step stays on the period-2n branch."""
        return closes_after_n(q.x, q.data, FALL_TOL * max(1.0, float(np.linalg.norm(q.x))))

    res = pseudo_arclength(problem, z[:-1].copy(), float(z[-1]), (lo, hi), cfg,
                           direction=float(np.sign(t[-1]) or 1.0),
                           tests=tests_for(model),
                           maxima=_MAXIMA, initial_tangent=t, stop=merged, reject=fell_back,
                           partial=True, parameter="Ω")
    # the branch starts at the period-doubling point itself (the period-n orbit taken
    # twice solves the doubled problem there; its multipliers are the squares, one is +1)
    res.points[0].newton_iterations, res.points[0].step = its, float(h)
    ev0 = problem(point.state, point.omega)
    first = ContinuationPoint(point.state.copy(), float(point.omega), t0, ev0.data, 0, 0.0)
    res.points.insert(0, first)
    res.special = [LocatedPoint(k, sp, i + 1) for k, sp, i in res.special]
    if origin is None:
        origin = f"period doubling of the period-{n} branch at Ω = {point.omega:.6f}"
    return too_large.mark(_to_branch(model, n2, "omega", None, res, origin))


def _first_doubled_point(problem, point, t0, z0, cfg, closes_after_n):
    """(z, Evaluation, iterations, step) of the first period-2n point off the period
    doubling: corrected from z0 + h t0 on the hyperplane t0·(z − z_pred) = 0, h from ds
    down to ds/1024, the first that does not close after n periods (else it fell back
    onto the period-n branch, which also solves the doubled-period problem)."""
    n = point.period
    for h in cfg.ds * 0.25 ** np.arange(6):
        z, ev, its = correct(problem, z0 + h * t0, t0, cfg.tol, 12)
        if z is not None and not closes_after_n(z[:-1], ev.data, 0.1 * h):
            return z, ev, its, h
    raise ContinuationError(
        f"branch switching failed at the period-doubling point Ω = {point.omega:.8g}: no "
        f"period-{2 * n} orbit found off the period-{n} branch (the corrector did not "
        f"converge, or fell back onto the period-{n} orbit, for steps {cfg.ds:g} down to "
        f"{cfg.ds / 1024:g})", point.omega)


FALL_TOL = 1e-7  # ‖φ(nT; s) − s‖ below this (relative): a period-n orbit, not period 2n


def _branch_point_watch():
    """check(point) -> True when the tangent's λ-component changed sign since the previous
    point while det(M − I) did not: the branch passed through a branch point along the
    arm of a pitchfork (on the arm det(M − I) touches 0 without crossing; at a fold it
    crosses).  On a period-2n branch that is where it meets the period-n branch, at a
    period doubling of the period-n orbits."""
    prev = {}

    def check(q):
        dm, tl = det_shift(q.data.monodromy, -1.0), float(q.tangent[-1])
        hit = bool(prev) and np.sign(tl) != np.sign(prev["tl"]) and \
            np.sign(dm) == np.sign(prev["det"]) and min(abs(dm), abs(prev["det"])) > 1e-12
        prev.update(det=dm, tl=tl)
        return hit
    return check


DIVERGENCE_CHECK = 20.0  # (u_max − u_min)/2 from which a growing branch is tested for divergence
ASYMPTOTE_RTOL = 0.15    # extrapolated Ω(1/A → 0) within this fraction of the edge distance


class _AmplitudeStop:
    """stop(point) for a branch whose half peak-to-peak A = (u_max − u_min)/2 grows large.

    From A > ``max_amplitude`` (default ``DIVERGENCE_CHECK`` when None) a branch of
    ``model`` in Ω is tested for divergence: near an edge Ω* of the unbounded band the
    large orbits follow Ω ≈ Ω* + c/A (the limit system has a neutral direction there), so
    the straight line through the points with A > threshold/2 in (1/A, Ω) must meet
    1/A = 0 within ``ASYMPTOTE_RTOL`` of the distance to Ω*.  Then the branch ends with
    status UNBOUNDED and a ``Divergence`` is kept in ``divergences``; otherwise it ends at
    ``max_amplitude`` (status AMPLITUDE_BOUND, its Ω kept in ``cuts``) or, without one,
    goes on."""

    def __init__(self, max_amplitude, model=None):
        self.bound = None if max_amplitude is None else check.real(
            "max_amplitude", max_amplitude, 0.0, None, lo_open=True,
            what="half peak-to-peak bound")
        self.threshold = DIVERGENCE_CHECK if self.bound is None else self.bound
        # the mesh whose deflection u is watched (a system of several states names it)
        self.model = getattr(model, "response_mesh", model)
        self.seen, self.divergences, self.cuts = [], [], []

    def __call__(self, q):
        half = 0.5 * (q.data.u_max - q.data.u_min)
        if half <= 0.5 * self.threshold:
            self.seen.clear()
            return None
        self.seen.append((q.lam, half))
        if half <= self.threshold:
            return None
        star = _asymptote(self.model, self.seen) if self.model is not None else None
        if star is not None:
            self.divergences.append(Divergence(star, float(q.lam), float(half)))
            return Status.UNBOUNDED, (
                f"the response grows without bound towards the edge Ω* = {star:.8g} of the "
                f"unbounded band (parametric instability of the engaged mesh); cut where it "
                f"exceeds the amplitude bound {self.threshold:g} b at Ω = {q.lam:.8g}")
        if self.bound is None:
            return None
        self.cuts.append(float(q.lam))
        return Status.AMPLITUDE_BOUND, (
            f"the response exceeds the amplitude bound {self.bound:g} b (max_amplitude, "
            f"half peak-to-peak) at Ω = {q.lam:.8g}")

    def mark(self, branch):
        """``branch`` with the divergences and cuts seen by this stop, returned."""
        branch.divergences, branch.amplitude_cuts = tuple(self.divergences), tuple(self.cuts)
        return branch


def _asymptote(model, seen):
    """The band edge Ω* that the points ``seen`` = [(Ω, A), …] approach as A → ∞, or None."""
    if len(seen) < 3:
        return None
    band = unbounded_band(model)
    w, A = np.array(seen).T
    if band.edges.size == 0 or np.ptp(1.0 / A) == 0.0:
        return None
    slope, at_infinity = np.polyfit(1.0 / A, w, 1)
    star = band.nearest_edge(float(at_infinity))
    gap = abs(w[-1] - star)
    return star if abs(at_infinity - star) <= ASYMPTOTE_RTOL * gap + 1e-9 else None


CLOSURE_FACTOR = 10.0  # closure: the point on the start's hyperplane within this ×
#                         START_RESIDUAL_FACTOR × tol (relative) of the start state


def _closure_watch(problem, z_start, cfg):
    """check(q) -> (σ, message) when the step p → q (p: the previous point) passes through
    the start z₀ = (s₀, Ω₀) again, else None.

    Criterion: the branch has left the ball about z₀ whose radius is twice the longest
    step taken so far, and a later step p → q brackets z₀ along p's tangent,
    0 ≤ σ = t_p·(z₀ − z_p) ≤ t_p·(z_q − z_p), with z₀ within one chord ‖z_q − z_p‖ of the
    chord; then the branch point between p and q on the hyperplane t_p·(z − z_p) = σ
    (corrected from z_p + σ t_p) must equal z₀ in every component to
    CLOSURE_FACTOR × START_RESIDUAL_FACTOR × tol × max(1, ‖z₀‖).  A neighbouring arm of the
    branch, or another stroboscopic point of a period-n orbit (a different state), is not
    the start."""
    scale = max(1.0, float(np.linalg.norm(z_start)))
    same = CLOSURE_FACTOR * START_RESIDUAL_FACTOR * cfg.tol * scale
    seen = dict(prev=None, longest=0.0, left=False)

    def check(q):
        p = seen["prev"]
        seen["prev"] = q
        zq = joined(q)
        chord = float(np.linalg.norm(zq - joined(p))) if p is not None else q.step
        seen["longest"] = max(seen["longest"], chord)
        if not seen["left"]:
            seen["left"] = float(np.linalg.norm(zq - z_start)) > 2.0 * seen["longest"]
            return None
        zp = joined(p)
        sigma = float(p.tangent @ (z_start - zp))
        if not 0.0 <= sigma <= float(p.tangent @ (zq - zp)):
            return None
        e = (zq - zp) / chord
        w = z_start - zp
        if float(np.linalg.norm(w - (w @ e) * e)) > chord:
            return None
        on = point_at(problem, p, sigma, cfg.tol, cfg.max_iter)
        if on is None:
            return None
        gap = float(np.linalg.norm(joined(on) - z_start))
        if gap > same:
            return None
        return sigma, (f"closed loop: back at its start Ω = {z_start[-1]:.8g} (state within "
                       f"{gap:.1e})")
    return check


def continue_orbit(orbit, omega=(0.3, 2.5), max_amplitude=None, origin=None, settings=None,
                   **options) -> Branch:
    """Continue the branch through a periodic ``Orbit`` both ways in Ω, joined into one
    Branch ordered along the arclength.

    Ends at the Ω bounds, where the amplitude exceeds ``max_amplitude``, after
    ``max_points`` per direction, where the branch closes on itself (an isolated branch:
    a closed loop, traced once and ended exactly on its start point), or, for period > 1,
    at a branch point (where it meets the branch of half its period at a period doubling).
    Closed means back at the start z₀ = (s₀, Ω₀) itself, all components, after leaving it
    (``_closure_watch``: a step brackets z₀ and the branch point there equals z₀ to
    ~1e-6); passing close to z₀ on another arm, or through another stroboscopic point of a
    period-n orbit, is not closing.  A stalled corrector ends that direction with its
    ``end_reason`` (the part traced is kept).
    ``settings``/``options``: default ``FINE_SETTINGS``.
    """
    if not isinstance(orbit, Orbit):
        raise ValueError(f"orbit must be an Orbit (from periodic_orbit), got "
                         f"{type(orbit).__name__}")
    lo, hi = check.omega_interval(omega)
    if not lo <= orbit.omega <= hi:
        raise ValueError(f"the orbit's Ω = {orbit.omega:.8g} lies outside omega = {omega!r}")
    cfg = ContinuationSettings.resolve(settings or FINE_SETTINGS, **options)
    model, n = orbit.model, orbit.period
    problem = ShootingProblem(model, n, "omega", phase=orbit.phase)
    too_large = _AmplitudeStop(max_amplitude, model)
    z_start = np.append(orbit.state0, orbit.omega)
    closed_at = []  # σ of the start along the closing step of a closed loop

    def floats(q):
        return model.load == 0.0 and q.data.u_max < 1.0 and q.data.u_min > -1.0

    def trace(direction):
        crossed = _branch_point_watch() if n > 1 else (lambda q: False)
        back = _closure_watch(problem, z_start, cfg)

        def stop(q):
            if crossed(q):
                return Status.MERGED, (f"branch point near Ω = {q.lam:.8g} (a period "
                                       f"doubling of period-{n // 2 if n % 2 == 0 else n} "
                                       "orbits)")
            if floats(q):
                return Status.FLOATING, (
                    f"floating at Ω = {q.lam:.8g}: the orbit no longer touches a flank "
                    "(no mean load: from here the motions form a continuum)")
            closed = back(q)
            if closed is not None:
                closed_at.append(closed[0])
                return Status.CLOSED_LOOP, closed[1]
            return too_large(q)

        return pseudo_arclength(problem, orbit.state0, orbit.omega, (lo, hi), cfg,
                                direction=direction, tests=tests_for(model), maxima=_MAXIMA,
                                stop=stop, partial=True, parameter="Ω")

    origin = origin or f"period-{n} orbit at Ω = {orbit.omega:.6f}"

    fwd = trace(1.0)
    if closed_at:
        return too_large.mark(_to_branch(model, n, "omega", None,
                                         _closed_loop(fwd, closed_at[0]), origin))
    bwd = trace(-1.0)
    if closed_at:  # (only if the way up did not close: a whole loop, traced downwards)
        return too_large.mark(_to_branch(model, n, "omega", None,
                                         _closed_loop(bwd, closed_at[0]), origin))
    return too_large.mark(_to_branch(model, n, "omega", None, _both_ways(bwd, fwd), origin))


def _closed_loop(res, sigma):
    """The last step p → q of ``res`` passed through the start at σ along p's tangent: end
    the loop exactly on the start point (no stretch listed twice) and drop what was
    located on that step beyond it (the first steps located it already)."""
    last = len(res.points) - 1
    p = res.points[last - 1]
    zp = joined(p)
    res.special = [s for s in res.special if s.index != last
                   or float(p.tangent @ (joined(s.point) - zp)) <= sigma]
    res.points[last] = res.points[0]
    return res


def _both_ways(bwd, fwd):
    """The traces down and up from one start as one result, ordered along the arclength."""
    nb = len(bwd.points)
    return ContinuationResult(
        bwd.points[::-1] + fwd.points[1:],
        [LocatedPoint(k, p, nb - i) for k, p, i in bwd.special]
        + [LocatedPoint(k, p, i + nb - 1) for k, p, i in fwd.special],
        fwd.status if not fwd.ok else bwd.status,
        f"decreasing Ω: {bwd.message}; increasing Ω: {fwd.message}",
        ends=(bwd.status, fwd.status), notes=bwd.notes + fwd.notes, settings=fwd.settings)
