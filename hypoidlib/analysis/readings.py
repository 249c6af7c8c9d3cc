"""Readings of a frequency response at given speeds: what the stable attractors show, and
what a run-up shows.

From the branches of one model in Ω (period 1 and the period-2n branches of its period
doublings, or every branch of a ``Diagram``) at each Ω_j of a grid:

* **any stable attractor**: the largest peak-to-peak DTE u_max − u_min and dynamic mesh
  force w = k(τ) f(u) + 2ζu' over the stable orbits there, and the lowest u_min (contact
  loss where < 1, back-flank contact where < −1); ``attractors`` counts the stable
  attractors (2 or more: a jump is possible), an orbit once whatever its phase: a period-n
  orbit met on two stretches of a branch, shifted by whole forcing periods (a period-2
  branch that runs through both stroboscopic points of its orbits), is one attractor
  (``attractors.same_state``);
* **run-up**: the attractor that a slow up-sweep follows.  It starts on the stable orbit
  at the lowest Ω (when several coexist there, the one that the motion from the static
  equilibrium settles on), stays on its stable run while the run lasts, and where the run
  ends (a fold or a period doubling: the orbit loses stability) moves to the stable run
  that covers the next Ω — when several do, the one that the motion started from the lost
  orbit settles on (an integration of ζτ ≥ 25 periods, compared by its extremes).  Where
  no stable orbit is known the run-up is not known either (NaN) until one is.

A stable run is interpolated linearly in Ω between its branch points and extended to its
located stability boundaries (the fold or period doubling where it ends).  Where no
located point ends it (a period-2n branch losing stability where it passes through the
period doubling of its parent, or turning there), the grid speeds up to the next branch
point are probed: Newton from the run's end state, kept when the orbit is stable and not
of half the period.  So the readings do not depend on the continuation step.  Notebook 10
uses the readings for the tolerance study.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .attractors import same_state
from .branch import orbit_mesh_forces
from ..engine.integrator import default_start, flow
from ..solvers.continuation import newton_at
from ..solvers.shooting import ShootingProblem, is_stable, multipliers_of

__all__ = ["Readings", "speed_readings", "peaks"]

REFINE_TOL, REFINE_ITER = 1e-10, 8  # Newton at a grid speed from the interpolated state
PROBE_RTOL = 0.2  # a probed orbit beyond a run's end lies this close to the end state
HALF_PERIOD_RTOL = 1e-7  # ‖φ(nT/2; s) − s‖ below this (relative): an orbit of period n/2
SETTLE_DECAY = 25.0  # ζτ of the settling runs that resolve a jump (the transient decays e^-25)
MIN_SETTLE, MAX_SETTLE = 200, 20_000  # periods


@dataclass
class Readings:
    """Per Ω of ``omega``: the largest peak-to-peak DTE ``dte_pp``, u_max ``u_max``, the
    lowest u_min ``u_min`` and the largest dynamic mesh force ``force_max`` over the stable
    attractors (units of b and k_mean b; NaN where none is known), the number of stable
    attractors ``attractors`` (an orbit once, whatever its phase), and the same for the
    run-up (``runup_*``; NaN where not known).  ``diverging``: Ω between the amplitude cut of a stable branch that grows
    without bound and its asymptote Ω* (its orbits exceed any amplitude there; the
    bounded attractors that coexist are still read); ``runup_diverging``: the run-up is on
    such a stretch (its readings NaN there: unbounded, not a value).  ``refined``: every
    reading at that Ω is a corrected orbit (False where Newton did not converge and the
    run's linear interpolation stands in, good to about 1 % at a sharp peak)."""

    omega: np.ndarray
    dte_pp: np.ndarray
    u_max: np.ndarray
    u_min: np.ndarray
    force_max: np.ndarray
    attractors: np.ndarray
    runup_dte_pp: np.ndarray
    runup_u_min: np.ndarray
    runup_force_max: np.ndarray
    diverging: np.ndarray
    runup_diverging: np.ndarray
    refined: np.ndarray


@dataclass(eq=False)  # runs are compared by identity
class _Run:
    """One stable run of a branch, as functions of Ω (ascending): extremes and states."""

    omega: np.ndarray
    u_max: np.ndarray
    u_min: np.ndarray
    state: np.ndarray
    model: object
    period: int
    diverges_to: float = math.nan  # Ω* beyond ``hi`` if the run ends at a divergence cut
    # how far below lo / above hi the grid speeds are probed (``probe_at``): up to the next
    # branch point where the run ends at no located point, to the apex of a turn of Ω
    # between branch points (a period-2n branch passing through its parent's doubling)
    reach_lo: float = math.inf
    reach_hi: float = -math.inf

    @property
    def lo(self):
        return self.omega[0]

    @property
    def hi(self):
        return self.omega[-1]

    def at(self, w):
        """(dte_pp, u_max, u_min) at Ω = w (lo ≤ w ≤ hi), linear in Ω."""
        um = float(np.interp(w, self.omega, self.u_max))
        un = float(np.interp(w, self.omega, self.u_min))
        return um - un, um, un

    def orbit_at(self, w, problem):
        """(dte_pp, u_max, u_min, refined, points) at Ω = w: the orbit corrected by Newton
        at this Ω from the state interpolated linearly in Ω (its extremes located), or —
        where Newton does not converge — the run's linear interpolation and its
        interpolated state (``refined`` False); ``points`` its stroboscopic points (the
        states at phase 0, one per period; the first is the orbit's state)."""
        s = np.array([np.interp(w, self.omega, self.state[:, i])
                      for i in range(self.state.shape[1])])
        x, ev, _ = newton_at(problem, s, w, REFINE_TOL, REFINE_ITER)
        refined = x is not None
        pp, um, un = (ev.data.u_max - ev.data.u_min, ev.data.u_max, ev.data.u_min) \
            if refined else self.at(w)
        points = np.asarray(ev.data.poincare)[:self.period] if refined else s[None, :]
        return pp, um, un, refined, points

    def probe_at(self, w, problem):
        """``orbit_at`` at Ω = w just beyond the run's end, or None: the orbit Newton finds
        from the end state must be stable, near that state and, for period n > 1, not an
        orbit of period n/2 (the parent the branch meets there)."""
        s = self.state[-1] if w > self.hi else self.state[0]
        x, ev, _ = newton_at(problem, s, w, REFINE_TOL, REFINE_ITER)
        if x is None or np.linalg.norm(x - s) > PROBE_RTOL * max(1.0, np.linalg.norm(s)):
            return None
        if not is_stable(multipliers_of(ev.data.monodromy)):
            return None
        pts = np.asarray(ev.data.poincare)
        if self.period % 2 == 0 and np.linalg.norm(pts[self.period // 2] - x) <= \
                HALF_PERIOD_RTOL * max(1.0, float(np.linalg.norm(x))):
            return None
        return ev.data.u_max - ev.data.u_min, ev.data.u_max, ev.data.u_min, True, \
            pts[:self.period]


def _runs_of(b):
    """The stable runs of branch ``b``, each extended to the located fold or period
    doubling at its ends, split where Ω turns (each run single-valued in Ω)."""
    bounds = {p.index: p for p in b.special_points if p.kind in ("fold", "period-doubling")}
    out = []
    for first, last in b.stable_runs():
        idx = list(range(first, last + 1))
        w = [float(b.omega[i]) for i in idx]
        located = [False] * len(w)
        um = [float(b.u_max[i]) for i in idx]
        un = [float(b.u_min[i]) for i in idx]
        st = [b.state[i] for i in idx]
        for sp, at_end in ((bounds.get(first), False), (bounds.get(last + 1), True)):
            if sp is None or (not at_end and first == 0):
                continue
            pos = len(w) if at_end else 0
            w.insert(pos, sp.omega)
            um.insert(pos, sp.u_max)
            un.insert(pos, sp.u_min)
            st.insert(pos, sp.state)
            located.insert(pos, True)
        pieces = _monotone_pieces(b, np.array(w), np.array(um), np.array(un),
                                  np.array(st), located)
        # an end that no located point bounds: the stability is lost between it and the
        # next (unstable) branch point, and the grid speeds between are probed
        for end, beyond, known in ((w[-1], last + 1, located[-1]),
                                   (w[0], first - 1, located[0])):
            if not known and 0 <= beyond < len(b):
                _reach(pieces, end, float(b.omega[beyond]))
        for dv in b.divergences:  # a run ending where its branch was cut, growing on
            if first <= b.divergence_point(dv) <= last and dv.omega_star > dv.omega_cut:
                for r in pieces:
                    if r.hi == dv.omega_cut:
                        r.diverges_to = dv.omega_star
        out += pieces
    return out


def _monotone_pieces(b, w, um, un, st, located):
    """The run split where Ω turns, each piece in ascending Ω; a piece next to a turn that
    is not a located point reaches beyond its end (``_Run.reach_lo``/``reach_hi``) by the
    Ω spread of the three points around the turn (the turn's apex lies within it)."""
    if len(w) < 2:
        return [_Run(w, um, un, st, b.model, b.period)] if len(w) else []
    turns = np.flatnonzero(np.sign(np.diff(w[1:])) * np.sign(np.diff(w[:-1])) < 0) + 1
    pieces = []
    for sel in np.split(np.arange(len(w)), turns):
        if len(sel) == 1 and pieces:  # a turning point shared by two pieces
            continue
        if len(sel) > 1 and w[sel[-1]] < w[sel[0]]:
            sel = sel[::-1]
        pieces.append(_Run(w[sel], um[sel], un[sel], st[sel], b.model, b.period))
    for t in turns:
        if not located[t]:
            apex = w[t] + np.sign(w[t] - w[t - 1]) * np.ptp(w[t - 1:t + 2])
            _reach(pieces, w[t - 1], apex)
            _reach(pieces, w[t], apex)
    return pieces


def _reach(pieces, end, to):
    """The piece ending at Ω = ``end`` reaches on to ``to`` (probed beyond its end)."""
    for r in pieces:
        if r.hi == end and to > end:
            r.reach_hi = max(to, r.reach_hi)
        elif r.lo == end and to < end:
            r.reach_lo = min(to, r.reach_lo)


def _settled_extremes(model, omega, state):
    """(u_max, u_min) over the last periods of the motion from ``state`` at Ω after
    ζτ ≥ SETTLE_DECAY (at least MIN_SETTLE, at most MAX_SETTLE periods)."""
    z = float(getattr(model, "zeta", 0.0))
    n = MAX_SETTLE if z == 0.0 else int(np.clip(math.ceil(SETTLE_DECAY * omega /
                                                          (2 * math.pi * z)),
                                                MIN_SETTLE, MAX_SETTLE))
    fl = flow(model, omega, state, periods=n, record_from=n - 8)
    return fl.u_max, fl.u_min


def _nearest(runs, j, orbit, extremes):
    """The run whose orbit at the grid speed j (``orbit[id(run), j]``: its reading) has
    the extremes nearest to ``extremes``."""
    return min(runs, key=lambda r: abs(orbit[id(r), j][1] - extremes[0])
               + abs(orbit[id(r), j][2] - extremes[1]))


def _runup(runs, omega, model, orbit):
    """Index per Ω of the run the run-up follows (−1: not known, −2: on a diverging
    stretch, unbounded); ``orbit[id(run), j]``: the run's reading at grid speed j."""
    out = np.full(len(omega), -1)
    current, last_state, diverging_to = None, None, -math.inf
    for j, w in enumerate(omega):
        here = [r for r in runs if (id(r), j) in orbit]
        if current is not None and any(r is current for r in here):
            out[j] = runs.index(current)
            continue
        if current is not None:  # its run ended: where the motion from its last orbit goes
            last_state, diverging_to = current.state[-1], current.diverges_to
        if w <= diverging_to:  # the orbit it followed grows without bound up to Ω*
            out[j], current = -2, None
            continue
        if not here:
            current = None
            continue
        if len(here) == 1:
            current = here[0]
        else:
            start = default_start(model) if last_state is None else last_state
            current = _nearest(here, j, orbit, _settled_extremes(model, w, start))
        out[j] = runs.index(current)
    return out


def peaks(branches, readings) -> tuple[float, float]:
    """(DTE, force): the largest peak-to-peak DTE u_max − u_min and dynamic mesh force over
    the stable orbits of ``branches`` (units of b and k_mean b): the largest over the grid
    ``readings`` on any stable attractor (``speed_readings``), the stable branch points
    and the located points that end or crown a stable run (the folds and period doublings
    where it ends, its peaks of u_max); the force integrated over each of these orbits."""
    dte = float(np.nanmax(readings.dte_pp, initial=-math.inf))
    force = float(np.nanmax(readings.force_max, initial=-math.inf))
    for b in branches:
        if b.parameter != "omega" or not b.stable.any():
            continue
        ends = [p for p in b.special_points if _crowns_a_stable_run(b, p)]
        st = np.flatnonzero(b.stable)
        omega = np.concatenate([b.omega[st], [p.omega for p in ends]])
        states = np.concatenate([b.state[st], [p.state for p in ends]]) if ends else \
            b.state[st]
        dte = max([dte, float(np.max((b.u_max - b.u_min)[b.stable]))]
                  + [p.u_max - p.u_min for p in ends])
        force = max(force, float(orbit_mesh_forces(b.model, omega, states, b.period)[:, 0]
                                 .max()))
    return (dte, force) if math.isfinite(dte) else (math.nan, math.nan)


def _crowns_a_stable_run(b, p):
    """A fold or period doubling at the end of a stable run of ``b``, or a stable peak."""
    if p.kind == "peak":
        return is_stable(p.multipliers)
    return p.kind in ("fold", "period-doubling") and any(
        bool(b.stable[i]) for i in (p.index - 1, p.index) if 0 <= i < len(b))


def speed_readings(branches, omega, force=True) -> Readings:
    """The ``Readings`` of ``branches`` (of one model, in Ω) at the frequencies ``omega``
    (ascending): at each Ω every stable run there gives its orbit, corrected by Newton
    from the run's interpolated state (``_Run.orbit_at``: the readings are those of the
    periodic orbits at the grid speeds, to the shooting tolerance).  ``force=False``
    leaves the mesh forces NaN (no integration of the orbits)."""
    omega = np.asarray(omega, dtype=float)
    runs = []
    for b in branches:
        if b.parameter != "omega" or not b.stable.any():
            continue
        runs += _runs_of(b)
    n = len(omega)
    dte, umax, umin, fmax = (np.full(n, np.nan) for _ in range(4))
    count = np.zeros(n, dtype=int)
    refined = np.ones(n, dtype=bool)
    orbit = {}  # (run, j) -> its reading
    problems = {}
    counted = [[] for _ in range(n)]  # per Ω: (period, stroboscopic points) of each attractor
    for r in runs:
        key = (id(r.model), r.period)
        if key not in problems:
            problems[key] = ShootingProblem(r.model, r.period)
        lo, hi = min(r.lo, r.reach_lo), max(r.hi, r.reach_hi)
        read = []
        for j in np.flatnonzero((omega >= lo) & (omega <= hi)):
            inside = r.lo <= omega[j] <= r.hi
            got = (r.orbit_at if inside else r.probe_at)(omega[j], problems[key])
            if got is None:
                continue
            pp, um, un, ok, pts = got
            orbit[id(r), j] = [pp, um, un, math.nan]
            read.append((j, pts[0]))
            refined[j] &= ok
            if not any(n_ == r.period and same_state(p_, pts[0]) for n_, p_ in counted[j]):
                counted[j].append((r.period, pts))  # else: the same orbit, shifted in phase
                count[j] += 1
            if not pp <= dte[j]:  # NaN (none yet) or larger
                dte[j], umax[j] = pp, um
            umin[j] = un if not un >= umin[j] else umin[j]
        if force and read:  # the forces of the run's orbits in one parallel call
            js = [j for j, _ in read]
            f = orbit_mesh_forces(r.model, omega[js], np.array([s for _, s in read]),
                                  r.period)[:, 0]
            for j, fo in zip(js, f):
                orbit[id(r), j][3] = fo
                fmax[j] = fo if not fo <= fmax[j] else fmax[j]
    up = _runup(runs, omega, branches[0].model, orbit) if runs else np.full(n, -1)
    r_dte, r_umin, r_force = (np.full(n, np.nan) for _ in range(3))
    for j in np.flatnonzero(up >= 0):
        pp, _, un, fo = orbit[id(runs[up[j]]), j]
        r_dte[j], r_umin[j], r_force[j] = pp, un, fo
    return Readings(omega, dte, umax, umin, fmax, count, r_dte, r_umin, r_force,
                    diverging(branches, omega), up == -2, refined)


def diverging(branches, omega) -> np.ndarray:
    """True at the Ω of ``omega`` between the amplitude cut of a stable branch that grows
    without bound and its asymptote Ω* (its orbits exceed any amplitude there)."""
    out = np.zeros(len(omega), dtype=bool)
    for b in branches:
        for dv in b.divergences:
            if b.stable[b.divergence_point(dv)]:
                a, c = sorted((dv.omega_cut, dv.omega_star))
                out |= (omega >= a) & (omega <= c)
    return out
