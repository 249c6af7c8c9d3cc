"""The complete response over a frequency range: every branch and every attractor found.

``response_diagram`` assembles (notebooks 05 and 07):

1. the period-1 branch (pseudo-arclength continuation of shooting solutions);
2. at every period-doubling point of every branch, the period-2n branch, recursively up to
   ``max_period``;
3. an attractor search: up and down sweeps on a fine grid and a multi-start probe (a few
   initial states at each frequency of a coarse grid).  Every periodic attractor of period
   ≤ ``max_period`` that lies on no known branch is refined by shooting and continued both
   ways into a branch of its own (isolated branches and closed loops included), whose
   period doublings are followed in turn;
4. the attractors that are not periodic (no period ≤ ``record // 2`` in the stroboscopic
   samples): their two Lyapunov exponents with an error estimate and a verdict — chaotic
   where λ₁ exceeds its error on two runs (the second twice as long, from the end of the
   first), otherwise long-period or not yet settled.  In this single-degree-of-freedom
   model a periodic orbit's multipliers satisfy μ₁μ₂ = e^{−2ζnT}, so no Neimark–Sacker
   bifurcation (and no quasi-periodic attractor born from one) exists.

Settling.  By the same identity a perturbation of a periodic orbit decays no faster than
e^{−ζτ} (|μ| = e^{−ζT} for a complex pair), so the time to settle scales with 1/ζ, not with
a number of periods: by default every integration runs long enough in τ
(``settling_periods``), and the Lyapunov averages too.

``Diagram.envelope()`` is what a run-up on a rig shows: per Ω the largest response over
the stable attractors found (stable branch parts and non-periodic attractors).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.axes import model_fields
from .branch import engineering_columns, orbit_mesh_force, write_rows_csv
from .readings import diverging as diverging_stretches
from ..solvers.continuation import ContinuationError, settings_per_level
from ..model import validation as check
from ..engine.integrator import default_start, flow, flow_many, steps_for
from .attractors import same_state, stable_attractors
from .plotting import hatch_unbounded
from .intervals import merged, runs
from .lyapunov import lyapunov_runs
from .motion import classify_motion
from ..model.mesh import GearPair, Model
from .response import (continue_orbit, frequency_response,
                       period_doubling_branch)
from ..model.mesh import regime_of
from ..solvers.shooting import ShootingError, periodic_orbit
from .sweep import detect_period, sweep
from .timeresponse import time_response
from .unbounded import UNBOUNDED_LABEL, escape_threshold, runs_escape, unbounded_band

__all__ = ["Diagram", "Envelope", "NonPeriodic", "response_diagram"]

SETTLED_RTOL = 1e-6  # stroboscopic samples repeat to this: a settled periodic attractor
PROBE_KICK = 1e-2  # a system's probe starts this far (relative) from the unstable orbit
SETTLE_DECAY = 25.0  # settle for ζτ ≥ this: a transient e^{−ζτ} is down by e^{−25} ≈ 1e-11
LYAPUNOV_DECAY = 50.0  # average the exponents over ζτ ≥ this (their error ~ 1/τ ≪ ζ)
MAX_RUN_PERIODS = 20_000  # at most this many periods per settling or Lyapunov run (work)
VERDICTS = ("chaotic", "quasi-periodic", "not chaotic", "not settled")


@dataclass
class Escape:
    """A run at ``omega`` (from ``source``) that grows without bound: it ``exceeded``
    ``escape_threshold`` within the record, or ``grew`` past it when continued (a motion
    inside the unbounded band, never an attractor)."""

    omega: float
    source: str
    how: str


@dataclass
class NonPeriodic:
    """A bounded attractor without a period ≤ ``record // 2``, found at ``omega``.

    ``lyapunov`` = (λ₁, λ₂) per unit τ over the run, ``error`` the estimated error of λ₁
    (|λ₁(n) − λ₁(n/2)|, the change over the second half of the run).  ``verdict``:
    "chaotic" when λ₁ > 2·error and λ₁ > 0 on this run and on a second one of 2n periods
    from its end (``confirmation`` = (λ₁, error) of that run); "not settled" when the
    first run said chaotic but the second did not (and ``record`` periods after it show no
    period ≤ max_period either: a slow transient); else "not chaotic" (λ₁ ≤ 0 or within
    its error: a long period or a transient)."""

    omega: float
    u_max: float
    u_min: float
    lyapunov: tuple
    error: float
    verdict: str
    source: str
    state: np.ndarray
    force_max: float = float("nan")
    confirmation: tuple | None = None
    rotation: float = float("nan")  # quasi-periodic: the second frequency over the forcing's
    period: int = 0                 # a period longer than max_period, when one was found

    @property
    def chaotic(self) -> bool:
        return self.verdict == "chaotic"

    @property
    def regime(self) -> str:
        return regime_of(self.u_min, self.u_max)


@dataclass
class Envelope:
    """Per Ω the largest response over the bounded stable attractors found: peak-to-peak
    DTE ``dte_pp`` = max(u_max − u_min) [-], ``u_max``, largest dynamic mesh force
    ``force_max`` [k_mean b], and which attractor gave it (``source``; NaN and "" where
    none is known).  With a gear pair: ``rpm``, ``dte_pp_um`` [µm], ``force_max_n`` [N].

    Where the response is unbounded (``unbounded``) no envelope value bounds it:
    ``escape`` marks Ω inside the unbounded band (a run started large enough grows
    without bound: ``hl.unbounded_band``), ``diverging`` the stretch between the cut of a
    stable branch that grows without bound and its asymptote Ω* (its orbits exceed any
    amplitude there); ``asymptotes`` lists those Ω*.  The values kept there are those of
    the bounded attractors that coexist."""

    omega: np.ndarray
    dte_pp: np.ndarray
    u_max: np.ndarray
    force_max: np.ndarray
    source: list
    rpm: np.ndarray | None = None
    dte_pp_um: np.ndarray | None = None
    force_max_n: np.ndarray | None = None
    escape: np.ndarray | None = None
    diverging: np.ndarray | None = None
    asymptotes: tuple = ()
    band: object = None
    gear_pair: object = None

    @property
    def unbounded(self) -> np.ndarray:
        """Per Ω: the response can grow without bound (``escape`` or ``diverging``)."""
        return self.escape | self.diverging

    def unbounded_intervals(self) -> list:
        """(lo, hi) Ω intervals where ``unbounded`` holds (ends on the band's edges, the
        asymptotes and the cuts of diverging branches, all points of the grid)."""
        return runs(self.omega, self.unbounded)

    def rows(self, gear_pair=None):
        """One dict per Ω: the envelope values with the ``unbounded``, ``escape`` and
        ``diverging`` flags (and rpm, µm, N with a gear pair or when computed with one)."""
        out = []
        for i, w in enumerate(self.omega):
            r = dict(omega=float(w), dte_pp=float(self.dte_pp[i]), u_max=float(self.u_max[i]),
                     force_max=float(self.force_max[i]), source=self.source[i],
                     unbounded=bool(self.unbounded[i]), escape=bool(self.escape[i]),
                     diverging=bool(self.diverging[i]))
            if self.rpm is not None:
                r.update(pinion_rpm=float(self.rpm[i]), dte_pp_um=float(self.dte_pp_um[i]),
                         force_max_n=float(self.force_max_n[i]))
            out.append(r)
        return out

    def to_csv(self, path) -> Path:
        return write_rows_csv(path, self.rows())

    def to_json(self, path) -> Path:
        path = Path(path)
        doc = dict(unbounded_intervals=[list(iv) for iv in self.unbounded_intervals()],
                   asymptotes=list(self.asymptotes),
                   band=[list(iv) for iv in (self.band.intervals if self.band else ())],
                   label=UNBOUNDED_LABEL, points=self.rows())
        path.write_text(json.dumps(doc, indent=1))
        return path

    def plot(self, ax=None, quantity="dte_pp", x="omega", label="envelope (stable)", **kw):
        """Draw ``quantity`` ("dte_pp", "dte_pp_um", "force_max", "force_max_n") against
        ``x`` ("omega" or "rpm")."""
        import matplotlib.pyplot as plt
        check.choice("quantity", quantity, ("dte_pp", "dte_pp_um", "force_max",
                                            "force_max_n", "u_max"))
        check.choice("x", x, ("omega", "rpm"))
        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4))
        X = self.rpm if x == "rpm" else self.omega
        Y = getattr(self, quantity)
        if X is None or Y is None:
            raise ValueError(f"x={x!r} and quantity={quantity!r} need a gear_pair: "
                             "call envelope(gear_pair)")
        kw.setdefault("color", "k")
        kw.setdefault("lw", 2.2)
        kw.setdefault("alpha", 0.35)
        # no line into a stretch where a stable branch grows without bound
        Y = np.where(self.diverging, np.nan, Y)
        ax.plot(X, Y, label=label, **kw)
        hatch_unbounded(ax, self.unbounded_intervals(), self.asymptotes, x, self.gear_pair)
        ax.set_xlabel({"omega": "frequency ratio Ω = ω_mesh/ω_n [-]",
                       "rpm": "pinion speed [rpm]"}[x])
        ax.set_ylabel({"dte_pp": "peak-to-peak DTE (u_max − u_min) [-]",
                       "dte_pp_um": "peak-to-peak DTE [µm]",
                       "force_max": "max dynamic mesh force / (k_mean b) [-]",
                       "force_max_n": "max dynamic mesh force [N]"}.get(quantity, quantity))
        return ax

@dataclass
class Diagram:
    """Every branch and attractor of a frequency range (see ``response_diagram``).

    ``branches``: list of Branch (``.period``, ``.origin``, ``.end_reason``); the branch
    number is its index.  ``nonperiodic``: list of NonPeriodic; ``sweeps``: (up, down)
    Sweep or (); ``notes``: what could not be done and why (failed branch switching,
    refinements that did not converge, escaping trajectories)."""

    model: Model
    omega_range: tuple
    max_period: int
    branches: list
    nonperiodic: list = field(default_factory=list)
    sweeps: tuple = ()
    tested_omega: np.ndarray = field(default_factory=lambda: np.empty(0))
    notes: list = field(default_factory=list)
    escapes: list = field(default_factory=list)

    @property
    def special_points(self) -> list:
        """Special points of all branches (each knows its branch number, ``.branch``, set
        when its branch joined the diagram)."""
        return [p for b in self.branches for p in b.special_points]

    def children(self, k) -> list:
        """Numbers of the branches born on branch ``k`` (at its period doublings): the
        diagram is a tree, each branch's ``parent`` = (branch number, special-point index)
        or None for a root (period 1, or an attractor found by the search)."""
        return [i for i, b in enumerate(self.branches) if b.parent and b.parent[0] == k]

    @property
    def chaotic(self) -> list:
        """(omega_lo, omega_hi) intervals of tested frequencies at which a chaotic
        attractor was found (bounds are tested frequencies: resolution = the grid)."""
        return _intervals(self.tested_omega, [p.omega for p in self.nonperiodic if p.chaotic])

    @property
    def exponents(self) -> np.ndarray:
        """(n, 4) rows Ω, λ₁, λ₂, error of λ₁ for the non-periodic attractors."""
        if not self.nonperiodic:
            return np.empty((0, 4))
        return np.array([(p.omega, *p.lyapunov, p.error) for p in self.nonperiodic])

    def __repr__(self):
        per = sorted({b.period for b in self.branches})
        return (f"Diagram(Ω in {self.omega_range}, {len(self.branches)} branches of periods "
                f"{per}, {len(self.nonperiodic)} non-periodic attractors, chaotic "
                f"{[(round(a, 4), round(b, 4)) for a, b in self.chaotic]})")

    # -- unbounded response --------------------------------------------------------------
    @property
    def band(self):
        """The unbounded band over the diagram's Ω range (``hl.unbounded_band``)."""
        return unbounded_band(self.model, self.omega_range)

    def unbounded_intervals(self) -> list:
        """Ω intervals where the response is unbounded, merged: the band (a run can escape)
        and, for each stable branch end that grows without bound, the stretch from its cut
        to its asymptote Ω*."""
        ivs = list(self.band.intervals)
        for b in self.branches:
            for dv in b.divergences:
                if b.stable[b.divergence_point(dv)]:
                    ivs.append(tuple(sorted((dv.omega_cut, dv.omega_star))))
        return merged(ivs)

    @property
    def asymptotes(self) -> list:
        """Ω* of every branch end that grows without bound, sorted."""
        return sorted({dv.omega_star for b in self.branches for dv in b.divergences})

    # -- envelope ------------------------------------------------------------------------
    def mesh_force_extremes(self) -> list:
        """Compute (once) and keep the mesh-force extremes of every branch point and
        special point (``Branch.mesh_force_extremes``): one integration per point."""
        return [b.mesh_force_extremes() for b in self.branches]

    def envelope(self, gear_pair=None, n=801, force=True) -> Envelope:
        """Largest peak-to-peak DTE and dynamic mesh force over the stable attractors at
        each Ω of a grid of ``n`` points plus the located peaks, the tested frequencies,
        every stable branch point (so that the ends of attractors, at folds, are sharp),
        the edges of the unbounded band and the asymptotes of diverging branches, with the
        flags ``escape``/``diverging`` where the response is unbounded (see ``Envelope``).
        Computes the branches' mesh-force extremes (``mesh_force_extremes``) if not done;
        ``force=False`` skips them and leaves ``force_max`` NaN (the rest is the same).

        Stable branch parts are interpolated linearly between branch points; a
        non-periodic attractor counts at the tested frequency where it was found and,
        between two neighbouring tested frequencies that both have one, by interpolation.
        """
        check.gear_pair(gear_pair, self.model)
        n = check.count("n", n, 2, MAX_ENVELOPE_POINTS, what="points of the Ω grid")
        check.flag("force", force)
        lo, hi = self.omega_range
        peaks = [p.omega for p in self.special_points if p.kind == "peak"]
        stable_pts = [b.omega[b.stable] for b in self.branches]
        stable_pts.append([p.omega for p in self.special_points
                           if p.kind in ("fold", "period-doubling")])
        band = unbounded_band(self.model, (lo, hi))
        asymptotes = [dv.omega_star for b in self.branches for dv in b.divergences]
        grid = np.unique(np.concatenate([np.linspace(lo, hi, int(n)), peaks,
                                         self.tested_omega, *stable_pts, band.edges,
                                         asymptotes]))
        grid = grid[(grid >= lo) & (grid <= hi)]
        acc = _Largest(len(grid))
        for k, b in enumerate(self.branches):
            _offer_branch(acc, grid, k, b, force)
        _offer_nonperiodic(acc, grid, self.nonperiodic, self.tested_omega)
        escape = band.contains(grid) | np.isin(grid, band.edges)
        diverging = diverging_stretches(self.branches, grid)
        best, umax, fmax, src = acc.best, acc.umax, acc.fmax, acc.src
        found = np.isfinite(best) | escape | diverging
        best = np.where(np.isfinite(best), best, np.nan)
        if not force:
            fmax[:] = np.nan
        env = Envelope(omega=grid[found], dte_pp=best[found], u_max=umax[found],
                       force_max=fmax[found], source=[s for s, f in zip(src, found) if f],
                       escape=escape[found], diverging=diverging[found],
                       asymptotes=tuple(sorted(set(asymptotes))), band=band)
        if gear_pair is not None:
            env.gear_pair = gear_pair
            env.rpm = gear_pair.pinion_rpm(env.omega)
            env.dte_pp_um = gear_pair.dte_um(env.dte_pp)
            env.force_max_n = gear_pair.force_scale * env.force_max
        return env

    # -- jumps ---------------------------------------------------------------------------
    def attractors(self) -> list:
        """The stable periodic attractors (``hypoidlib.attractors.Attractor``): an orbit up
        to a shift by whole forcing periods, followed along the stable stretches of every
        branch it lies on, with where and why it ends below and above (fold, period
        doubling, loss of stability, escape, end of the branch or of the range).
        Computed once (a few shootings where two stretches share an Ω), then kept."""
        cached = self.__dict__.get("_attractors")
        if cached is None:
            cached = self.__dict__["_attractors"] = stable_attractors(self)
        return cached

    def attractor_of(self, omega, period, u_max, u_min):
        """Which stable attractor a settled sample lies on: an ``Attractor`` of
        ``attractors()``, "non-periodic" (period 0 or above ``max_period``), or None when
        no stable attractor of that period matches (u_max and u_min within 2 % of one of
        its stretches, interpolated linearly in Ω, the closest wins)."""
        omega = check.real("omega", omega)
        period = check.count("period", period, 0)
        u_max, u_min = check.real("u_max", u_max), check.real("u_min", u_min)
        if not 1 <= period <= self.max_period:
            return "non-periodic"
        best, label = 0.02 * (1.0 + abs(u_max)), None
        for att in self.attractors():
            if att.period != period:
                continue
            for tr in att.tracks:
                om, top, bot = tr.T
                if len(om) == 1:
                    hit = np.flatnonzero(om == omega)
                    if hit.size:
                        err = abs(top[0] - u_max) + abs(bot[0] - u_min)
                        if err < best:
                            best, label = err, att
                    continue
                for i in np.flatnonzero((om[:-1] - omega) * (om[1:] - omega) <= 0):
                    t = 0.0 if om[i + 1] == om[i] else (omega - om[i]) / (om[i + 1] - om[i])
                    err = (abs(top[i] + t * (top[i + 1] - top[i]) - u_max)
                           + abs(bot[i] + t * (bot[i + 1] - bot[i]) - u_min))
                    if err < best:
                        best, label = err, att
        return label

    def jumps(self):
        """Jumps seen by the sweeps: consecutive settled samples on distinct attractors
        (``attractors()``: an orbit and its shifts by whole forcing periods are one).

        Returns dicts with ``direction``, ``omega_from``, ``omega_to``, ``u_max_from``,
        ``u_max_to``, ``from``/``to`` (``Attractor.name``, or "chaotic"),
        ``from_branches``/``to_branches`` (branch numbers; () for chaos), and why the
        attractor left ends: ``reason`` ("fold", "period-doubling", "loss of stability",
        "escape", "branch end", "chaos ends"; "left before its end" when it still exists
        more than one sweep step beyond ``omega_to``: the sweep's transient crossed into
        another basin), ``at`` (the Ω of that end), ``note``, ``why`` (one sentence) and
        ``continuous`` (True at a supercritical period doubling or its reverse: the
        attractor reached grows out of the one left, same orbit at the same Ω, so the
        amplitude does not jump).  Unsettled samples (aperiodic outside the chaotic
        intervals) are skipped."""
        out, chaotic = [], self.chaotic
        for sw in self.sweeps:
            prev = None
            step = float(np.median(np.abs(np.diff(sw.omega)))) if len(sw.omega) > 1 else 0.0
            for i, w in enumerate(sw.omega):
                if np.isfinite(sw.u_max[i]) and np.isfinite(sw.u_min[i]):
                    lab = self.attractor_of(w, int(sw.period[i]), sw.u_max[i], sw.u_min[i])
                else:  # an escaped sample lies on no periodic attractor
                    lab = (None if 1 <= int(sw.period[i]) <= self.max_period
                           else "non-periodic")
                if lab == "non-periodic" and not any(lo <= w <= hi for lo, hi in chaotic):
                    lab = None  # not settled (slow transient near a bifurcation)
                if lab is None:
                    continue
                if prev is not None and lab != prev[1]:
                    j = prev[0]
                    why = _why(prev[1], lab, sw.direction, float(sw.omega[j]), float(w),
                               step, chaotic)
                    out.append(dict(direction=sw.direction, omega_from=float(sw.omega[j]),
                                    omega_to=float(w), u_max_from=float(sw.u_max[j]),
                                    u_max_to=float(sw.u_max[i]),
                                    **{"from": _attractor_name(prev[1]),
                                       "to": _attractor_name(lab)},
                                    from_branches=_branches_of(prev[1]),
                                    to_branches=_branches_of(lab), **why))
                prev = (i, lab)
        return out

    # -- reporting -----------------------------------------------------------------------
    def summary(self, gear_pair=None) -> str:
        """One table of the branches, one of all special points (with the branch number),
        and the non-periodic intervals with their Lyapunov exponents."""
        check.gear_pair(gear_pair, self.model)
        lines = [f"response diagram, Ω in [{self.omega_range[0]:g}, {self.omega_range[1]:g}]"
                 f", periods up to {self.max_period}: {len(self.branches)} branches"]
        if gear_pair is not None:
            lo, hi = gear_pair.pinion_rpm(np.array(self.omega_range))
            lines[0] += f" ({lo:.0f}–{hi:.0f} rpm)"
        lines.append(f"{'#':>3} {'period':>6} {'points':>7} {'Omega range':>21} "
                     f"{'stable pts':>10}  origin; end")
        for i, b in enumerate(self.branches):
            rpm = ""
            if gear_pair is not None:
                r0, r1 = gear_pair.pinion_rpm(np.array([b.omega.min(), b.omega.max()]))
                rpm = f" ({r0:.0f}–{r1:.0f} rpm)"
            lines.append(f"{i:>3} {b.period:>6} {len(b):>7} {b.omega.min():>10.5f}–"
                         f"{b.omega.max():<10.5f} {int(b.stable.sum()):>10}  {b.origin}{rpm}; "
                         f"ended: {b.end_reason}")
        head = (f"{'#':>3} {'kind':<16}{'period':>6}{'Omega':>13}{'u_max':>11}{'u_min':>11}"
                f"  {'regime':<13}")
        if gear_pair is not None:
            head += f"{'rpm':>9}{'DTE p-p um':>12}{'W max N':>10}"
        lines += ["", "special points", head, "-" * len(head)]
        for p in self.special_points:
            row = (f"{p.branch:>3} {p.kind:<16}{p.period:>6}{p.omega_text}{p.u_max:>11.6f}"
                   f"{p.u_min:>11.6f}  {p.regime:<13}")
            if gear_pair is not None:
                row += engineering_columns(gear_pair, p)
            if p.note:
                row += f"  ({p.note.split(':')[0]})"
            lines.append(row)
        lines += ["", "attractors that are not periodic (period > "
                  f"{self.max_period} or none found in the record)"]
        if not self.nonperiodic:
            lines.append("(none)")
        for lo, hi, verdict, pts in self._np_intervals():
            periods = sorted({p.period for p in pts})
            if verdict == "not chaotic" and 0 not in periods:  # periodic, period > max_period
                rng = f"Ω {lo:.4f}–{hi:.4f}"
                lines.append(f"  {rng}: periodic of period {'/'.join(map(str, periods))}, "
                             f"longer than max_period, {len(pts)} samples")
                continue
            l1 = np.array([p.lyapunov[0] for p in pts])
            err = max(p.error for p in pts)
            rng = f"Ω {lo:.4f}–{hi:.4f}"
            if gear_pair is not None:
                r0, r1 = gear_pair.pinion_rpm(np.array([lo, hi]))
                rng += f" ({r0:.0f}–{r1:.0f} rpm)"
            verdict = {"chaotic": "chaotic",
                       "quasi-periodic": "quasi-periodic (λ₁ = 0 within its error, a second "
                                         "frequency in the stroboscopic samples)",
                       "not chaotic": "not chaotic (long period or not yet settled)",
                       "not settled": "not settled (λ₁ > 0 not confirmed by a run twice as "
                                      "long, or still changing)"}[verdict]
            lines.append(f"  {rng}: {verdict}, λ₁ from {l1.min():+.4f} to {l1.max():+.4f} "
                         f"(error ≤ {err:.1e}), {len(pts)} samples")
        lines += ["", "unbounded response (parametric instability of the engaged mesh)"]
        ivs = self.unbounded_intervals()
        if not ivs:
            lines.append("(none in this range)")
        for lo, hi in ivs:
            rng = f"  Ω {lo:.6f}–{hi:.6f}"
            if gear_pair is not None:
                r0, r1 = gear_pair.pinion_rpm(np.array([lo, hi]))
                rng += f" ({r0:.0f}–{r1:.0f} rpm)"
            inside = [iv for iv in self.band.intervals if lo <= iv[0] and iv[1] <= hi]
            why = []
            if inside:
                why.append("a run started large enough grows without bound in Ω " + ", ".join(
                    f"{a:.6f}–{b:.6f}" for a, b in inside))
            stars = [w for w in self.asymptotes if lo <= w <= hi]
            if stars:
                why.append("stable orbits grow without bound towards Ω* = " + ", ".join(
                    f"{w:.6f}" for w in stars))
            lines.append(rng + ": " + "; ".join(why))
        if self.notes:
            lines += ["", "notes:"] + [f"  {n}" for n in self.notes]
        return "\n".join(lines)

    def _np_intervals(self):
        """(lo, hi, verdict, attractors) runs of tested frequencies with one verdict."""
        out = []
        for verdict in VERDICTS:
            pts = [p for p in self.nonperiodic if p.verdict == verdict]
            for lo, hi in _intervals(self.tested_omega, [p.omega for p in pts]):
                out.append((lo, hi, verdict, [p for p in pts if lo <= p.omega <= hi]))
        return sorted(out, key=lambda r: r[0])

    def rows(self, gear_pair=None):
        """Branch points of every branch with a ``branch`` column (Branch.rows layout) and
        an ``unbounded_here`` column: the point's Ω lies where the response is unbounded
        (``unbounded_intervals``)."""
        check.gear_pair(gear_pair, self.model)
        ivs = self.unbounded_intervals()
        out = []
        for i, b in enumerate(self.branches):
            for w, r in zip(b.omega, b.rows(gear_pair)):
                out.append(dict(branch=i, period=b.period, **r,
                                unbounded_here=any(lo <= w <= hi for lo, hi in ivs)))
        return out

    def to_csv(self, path, gear_pair=None) -> Path:
        rows = self.rows(gear_pair)
        if not rows:
            raise ValueError(f"to_csv: the diagram has no branch points to write ({path})")
        return write_rows_csv(path, rows)

    def to_json(self, path, gear_pair=None) -> Path:
        path = Path(path)
        doc = dict(omega_range=list(self.omega_range), max_period=self.max_period,
                   model=model_fields(self.model),
                   branches=[dict(branch=i, period=b.period, origin=b.origin,
                                  end_reason=b.end_reason,
                                  status=b.status.value if b.status else None,
                                  asymptotes=list(b.asymptotes))
                             for i, b in enumerate(self.branches)],
                   points=self.rows(gear_pair),
                   special_points=[p.as_dict(gear_pair, self.model)
                                   for p in self.special_points],
                   nonperiodic=[dict(omega=p.omega, u_max=p.u_max, u_min=p.u_min,
                                     lambda1=p.lyapunov[0], lambda2=p.lyapunov[1],
                                     error=p.error, verdict=p.verdict, source=p.source,
                                     rotation=p.rotation, period=p.period,
                                     confirmation=(None if p.confirmation is None
                                                   else list(p.confirmation)))
                                for p in self.nonperiodic],
                   chaotic=[list(c) for c in self.chaotic],
                   unbounded=dict(label=UNBOUNDED_LABEL,
                                  band=[list(iv) for iv in self.band.intervals],
                                  intervals=[list(iv) for iv in self.unbounded_intervals()],
                                  asymptotes=self.asymptotes,
                                  escapes=[dict(omega=e.omega, source=e.source, how=e.how)
                                           for e in self.escapes]),
                   notes=list(self.notes))
        path.write_text(json.dumps(doc, indent=1))
        return path

    def plot(self, ax=None, quantity="u_max", x="omega", gear_pair=None, sweeps=True,
             legend=True):
        """All branches (colour by branch, stable solid, unstable dashed, special points
        marked), non-periodic attractors (×) and, in the background, the sweeps' Poincaré
        samples of u (grey dots)."""
        import matplotlib.pyplot as plt

        from .plotting import axis_values, plot_branch, quantity_of, special_point_legend
        check.gear_pair(gear_pair, self.model)
        if self.branches:  # the quantity is checked before anything is drawn
            quantity_of(self.branches[0], quantity, gear_pair)
        if ax is None:
            _, ax = plt.subplots(figsize=(9, 5))
        if sweeps and quantity in ("u_max", "u_min"):
            for j, sw in enumerate(self.sweeps):
                X = axis_values(np.repeat(sw.omega, sw.poincare.shape[1]), x, gear_pair)
                ax.plot(X, sw.poincare[:, :, 0].ravel(), ".", ms=1.0, color="0.7", zorder=0,
                        label="sweeps: u at phase 0 (Poincaré)" if j == 0 else None)
        for i, b in enumerate(self.branches):
            plot_branch(b, ax=ax, quantity=quantity, x=x, gear_pair=gear_pair,
                        color=f"C{i % 10}", label=f"{i}: period {b.period}")
        if self.nonperiodic and quantity in ("u_max", "u_min", "half_peak_to_peak",
                                             "peak_to_peak"):
            om = np.array([p.omega for p in self.nonperiodic])
            val = np.array([quantity_of(p, quantity, None) for p in self.nonperiodic])
            ch = np.array([p.chaotic for p in self.nonperiodic])
            X = axis_values(om, x, gear_pair)
            if ch.any():
                ax.plot(X[ch], val[ch], "x", color="k", ms=5, label="chaotic")
            if (~ch).any():
                ax.plot(X[~ch], val[~ch], "+", color="0.3", ms=5, label="non-periodic, λ₁ ≤ 0")
        hatch_unbounded(ax, self.unbounded_intervals(), self.asymptotes, x, gear_pair)
        if legend:
            handles, _ = ax.get_legend_handles_labels()
            kinds = [k for k in ("fold", "period-doubling", "grazing", "peak")
                     if any(p.kind == k for p in self.special_points)]
            ax.legend(handles=handles + special_point_legend(ax, kinds), fontsize=7, ncol=3,
                      loc="best")
        return ax


def _offer_part(grid, offer, b, j, sp, force_j, k):
    """Offer the stable stretch from branch point ``j`` to the stability boundary ``sp``
    (a located fold or period doubling), linear in Ω; the force is held at point j's."""
    w0, w1 = b.omega[j], sp.omega
    a, c = min(w0, w1), max(w0, w1)
    mask = (grid >= a) & (grid <= c)
    if not mask.any():
        return
    t = np.zeros(len(grid)) if w1 == w0 else (grid - w0) / (w1 - w0)
    pp0, pp1 = b.u_max[j] - b.u_min[j], sp.u_max - sp.u_min
    offer(mask, pp0 + t * (pp1 - pp0), b.u_max[j] + t * (sp.u_max - b.u_max[j]),
          np.full(len(grid), force_j), f"branch {k} (period {b.period})")


def _attractor_name(label):
    return "chaotic" if isinstance(label, str) else label.name


def _branches_of(label):
    return () if isinstance(label, str) else label.branches


def _why(label, to, direction, w_from, w_to, step, chaotic):
    """Why a sweep in ``direction`` left the attractor ``label`` (for ``to``) between
    Ω = ``w_from`` and ``w_to``: dict of ``reason``, ``at``, ``note``, ``continuous`` and
    ``why`` (the sentence "<reason> at Ω = <at> (<note>)")."""
    cont = False
    if isinstance(label, str):  # chaotic: the interval of tested frequencies it fills
        lo, hi = next(((lo, hi) for lo, hi in chaotic if lo <= w_from <= hi), (w_from, w_from))
        reason, at, note = "chaos ends", float(hi if direction == "up" else lo), \
            "the last tested frequency with a chaotic attractor"
    else:
        end = label.end(direction)
        reason, at, note = end.reason, end.omega, end.note
        beyond = end.omega - w_to if direction == "up" else w_to - end.omega
        if beyond > step * (1.0 + 1e-9):
            reason, note = "left before its end", (
                f"it ends by {end.describe()}; the sweep's transient crossed into another "
                f"basin")
        elif not isinstance(to, str):
            cont = _continuous(end, to.end("down" if direction == "up" else "up"))
            if cont:
                note = "; ".join(filter(None, [note, "continuous: the attractor reached grows "
                                               "out of this one there, no jump in amplitude"]))
    why = f"{reason} at Ω = {at:.6f}" + (f" ({note})" if note else "")
    return dict(reason=reason, at=at, note=note, continuous=cont, why=why)


def _continuous(end, start):
    """Whether the attractor ending at ``end`` turns into the one starting at ``start``
    without a jump: both are the same orbit at the same Ω (a supercritical period doubling
    or its reverse): Ω within 1e-9, u_max and u_min within 1e-6 (relative)."""
    if end.reason != "period-doubling" or start.reason != "period-doubling":
        return False
    return (abs(end.omega - start.omega) <= 1e-9 * max(1.0, abs(end.omega))
            and all(abs(a - b) <= 1e-6 * max(1.0, abs(a))
                    for a, b in ((end.u_max, start.u_max), (end.u_min, start.u_min))))


def _intervals(tested, omegas):
    """Maximal runs of consecutive tested frequencies that are in ``omegas``."""
    tested = np.unique(np.asarray(tested, dtype=float))
    return runs(tested, np.isin(tested, np.asarray(omegas, dtype=float)))


def _minimal_period(orbit):
    """Smallest divisor q of the orbit's period with φ(qT; s) = s (to MATCH_RTOL)."""
    n = orbit.period
    for q in range(1, n):
        if n % q == 0:
            s = flow(orbit.model, orbit.omega, orbit.state0, periods=q,
                     steps_per_period=orbit.steps_per_period).state
            if same_state(orbit.state0[None, :], s):
                return q
    return n


def settling_periods(model, omega, minimum, decay, extra=0):
    """Periods to run at each Ω of ``omega``: max(minimum, ⌈decay/(ζT)⌉ + extra),
    T = 2π/Ω, at most ``MAX_RUN_PERIODS``; and a mask of the frequencies where that cap
    applies (ζτ < decay there; always for ζ = 0).  A perturbation of a periodic orbit
    decays at best as e^{−ζτ}, so ``decay`` = ζτ is the e-folding count of the transient."""
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    z = float(model.zeta)
    need = np.full(len(om), np.inf) if z == 0.0 else \
        np.ceil(decay * om / (2.0 * np.pi * z)) + extra
    capped = need > MAX_RUN_PERIODS
    n = np.maximum(minimum, np.minimum(need, MAX_RUN_PERIODS))
    return n.astype(np.int64), capped & (minimum < MAX_RUN_PERIODS)


MAX_PROBES = 100_000       # probe runs of one diagram (probe_frequencies × probe_states)
MAX_SWEEP_POINTS = 100_000  # sweep frequencies of one diagram
MAX_ENVELOPE_POINTS = 1_000_000



class _Largest:
    """Per grid point the largest peak-to-peak offered so far, with its u_max, force and
    source (the accumulator of ``Diagram.envelope``)."""

    def __init__(self, n):
        self.best = np.full(n, -np.inf)
        self.umax = np.full(n, np.nan)
        self.fmax = np.full(n, np.nan)
        self.src = [""] * n

    def offer(self, mask, pp, um, fm, name):
        for j in np.flatnonzero(mask):
            if pp[j] > self.best[j]:
                self.best[j], self.umax[j], self.fmax[j], self.src[j] = pp[j], um[j], fm[j], name


def _offer_branch(acc, grid, k, b, force):
    """Offer the stable parts of branch ``k``: interpolated linearly between stable branch
    points, and up to the located stability boundary where a segment loses stability."""
    if len(b) < 2:
        return
    b_force = b.mesh_force_extremes()[:, 0] if force else np.full(len(b), np.nan)
    st = b.stable
    bounds = {p.index: p for p in b.special_points if p.kind in ("fold", "period-doubling")}
    for i in range(len(b) - 1):
        if b.segment[i] != b.segment[i + 1] or not (st[i] or st[i + 1]):
            continue
        w0, w1 = b.omega[i], b.omega[i + 1]
        if not (st[i] and st[i + 1]):  # stable up to the located stability boundary
            sp = bounds.get(i + 1)
            if sp is None:
                continue
            j = i if st[i] else i + 1
            _offer_part(grid, acc.offer, b, j, sp, b_force[j], k)
            continue
        a, c = min(w0, w1), max(w0, w1)
        mask = (grid >= a) & (grid <= c)
        if not mask.any():
            continue
        t = np.zeros(len(grid)) if w1 == w0 else (grid - w0) / (w1 - w0)

        def lerp(y):
            return y[i] + t * (y[i + 1] - y[i])
        pp = lerp(b.u_max - b.u_min)
        acc.offer(mask, pp, lerp(b.u_max), lerp(b_force), f"branch {k} (period {b.period})")


def _offer_nonperiodic(acc, grid, nonperiodic, tested_omega):
    """Offer the non-periodic attractors: the largest at each tested frequency where one
    was found, and between two neighbouring tested frequencies that both have one, the
    linear interpolation."""
    tested = np.sort(tested_omega)
    by_omega = {}
    for p in sorted(nonperiodic, key=lambda p: p.omega):
        cur = by_omega.get(p.omega)
        if cur is None or p.u_max - p.u_min > cur.u_max - cur.u_min:
            by_omega[p.omega] = p
    for w, p in by_omega.items():
        mask = np.isclose(grid, w, rtol=0, atol=1e-12)
        one = np.array([p.u_max - p.u_min])
        acc.offer(mask, np.broadcast_to(one, grid.shape), np.full(len(grid), p.u_max),
                  np.full(len(grid), p.force_max), f"non-periodic ({p.verdict})")
        k = int(np.searchsorted(tested, w))
        if k + 1 < len(tested) and tested[k + 1] in by_omega:
            q = by_omega[tested[k + 1]]
            mask = (grid > w) & (grid < q.omega)
            t = (grid - w) / (q.omega - w)
            acc.offer(mask,
                      (p.u_max - p.u_min) + t * ((q.u_max - q.u_min) - (p.u_max - p.u_min)),
                      p.u_max + t * (q.u_max - p.u_max),
                      p.force_max + t * (q.force_max - p.force_max),
                      f"non-periodic ({p.verdict})")


def response_diagram(model, omega=(0.3, 2.5), max_period=8, search=True, progress=True,
                     sweep_step=0.01, probe_frequencies=45, probe_states=8, periods=None,
                     record=48, max_amplitude=20.0, lyapunov_periods=None,
                     settings=None, on_stage=None) -> Diagram:
    """Every branch and attractor of ``model`` over ``omega = (low, high)``.

    Branches: period 1, its period doublings (and theirs) up to ``max_period``, and with
    ``search=True`` every periodic attractor (period ≤ ``max_period``) found by the up and
    down sweeps (grid step ``sweep_step``) and by a probe of ``probe_states`` initial
    states at each of ``probe_frequencies`` frequencies that lies on no known branch,
    continued both ways.  Each integration runs ``periods`` excitation periods and keeps
    the last ``record`` (a count of periods whatever Ω: they must show a period up to
    ``record // 2``).  Branches end where (u_max − u_min)/2 > ``max_amplitude``.
    Non-periodic attractors get Lyapunov exponents over ``lyapunov_periods`` periods; a
    "chaotic" verdict is confirmed by a second run of twice that from its end (else
    "not settled", or, if periodic by then, the attractor is adopted and continued).

    Default ``periods=None``: settle for ζτ ≥ ``SETTLE_DECAY`` = 25 before the record (a
    transient e^{−ζτ} decays by e^{−25}), i.e. max(400, ⌈25/(ζT)⌉ + record) periods at
    each Ω, T = 2π/Ω; ``lyapunov_periods=None``: max(800, ⌈50/(ζT)⌉) (``LYAPUNOV_DECAY``).
    Both at most ``MAX_RUN_PERIODS`` = 20 000 per run (the bound on work; a note names the
    frequencies where it cut the settling short, e.g. for ζ = 0).  With ζ = 0.05 the
    defaults are 400 and 800 for Ω ≤ 4.4; at ζ = 1e-3 they reach 1 200–10 000 periods on
    Ω = 0.3–2.5.  A number given for ``periods`` or ``lyapunov_periods`` is used as it is
    at every Ω.  ``model`` may be a GearPair (its nondimensional model is used).
    ``settings``: the ``ContinuationSettings`` of every branch, or per level a dict
    {period: ContinuationSettings} (a period not in it keeps its driver's default:
    ``DEFAULT_SETTINGS`` for period 1, ``FINE_SETTINGS`` for switched and found branches);
    each branch keeps the settings it was traced with (``Branch.settings``).
    ``on_stage(name, diagram)``, if given, is called as the diagram grows (in place):
    "period 1" (its first branch), "period doublings" (with the branches born at period
    doublings) and "complete" (the diagram returned); the computation is the same with or
    without it.
    """
    if isinstance(model, GearPair):
        model = model.model()
    o = _SearchOptions.checked(model, omega, max_period, search, progress, sweep_step,
                               probe_frequencies, probe_states, periods, record,
                               max_amplitude, lyapunov_periods)
    level = settings_per_level(settings, o.max_period)
    if on_stage is not None and not callable(on_stage):
        raise ValueError(f"on_stage must be callable (name, diagram), got "
                         f"{type(on_stage).__name__}")
    stage = on_stage or (lambda name, diagram: None)
    bar = _progress(progress)
    d = Diagram(model=model, omega_range=(o.lo, o.hi), max_period=o.max_period, branches=[])
    opts = dict(omega=(o.lo, o.hi), max_amplitude=o.max_amplitude, level=level)

    def add(branch):
        _append(d, branch)
        bar(f"branch {len(d.branches) - 1}: period {branch.period}")
        _follow_doublings(d, len(d.branches) - 1, opts, bar)

    _append(d, frequency_response(model, omega=(o.lo, o.hi), max_amplitude=o.max_amplitude,
                                  settings=level(1)))
    bar("branch 0: period 1")
    stage("period 1", d)
    _follow_doublings(d, 0, opts, bar)
    if search:
        stage("period doublings", d)
        (_search if isinstance(model, Model) else _search_system)(d, model, o, add, bar, level)
    _note_divergences(d)
    if d.escapes:
        w = np.array([e.omega for e in d.escapes])
        d.notes.append(f"{len(d.escapes)} runs grow without bound (Ω {w.min():.5f}–"
                       f"{w.max():.5f}): classified unbounded (d.escapes), not attractors")
    bar(None)
    stage("complete", d)
    return d


@dataclass
class _SearchOptions:
    """The checked options of ``response_diagram`` (its docstring says each)."""

    lo: float
    hi: float
    max_period: int
    sweep_step: float
    probe_frequencies: int
    probe_states: int
    periods: int
    auto_periods: bool
    record: int
    max_amplitude: float
    lyapunov_periods: int
    auto_lyapunov: bool

    @classmethod
    def checked(cls, model, omega, max_period, search, progress, sweep_step,
                probe_frequencies, probe_states, periods, record, max_amplitude,
                lyapunov_periods):
        system = not isinstance(model, Model)
        if system and not (hasattr(model, "shooting_map") and hasattr(model, "flow")):
            raise ValueError(f"model must be a Model, GearPair or a system of several states "
                             f"(e.g. UncoupledMeshes), got {type(model).__name__}")
        if system and search and not hasattr(model, "engaged_monodromy"):
            raise ValueError(f"search=True (the sweeps, the multi-start probe and Lyapunov "
                             f"exponents) runs the mesh model's compiled batch kernels; for a "
                             f"{type(model).__name__} use search=False (the branches of period "
                             f"1 and of its period doublings)")
        lo, hi = check.omega_interval(omega)
        max_period = check.count("max_period", max_period, 1, 64)
        auto_periods = periods is None
        periods = 400 if auto_periods else check.count("periods", periods, 20, 100000)
        if periods <= 2 * max_period:
            raise ValueError(f"periods must exceed 2·max_period = {2 * max_period}, got "
                             f"{periods}")
        record = check.count("record", record, 2, periods - 1)
        if record < 2 * max_period:
            raise ValueError(f"max_period = {max_period} and record = {record} conflict: the "
                             f"record must show two cycles of the longest period, record ≥ "
                             f"2·max_period = {2 * max_period} (raise record or lower "
                             f"max_period)")
        record = check.count("record", record, 2 * max_period, periods - 1)
        probe_frequencies = check.count("probe_frequencies", probe_frequencies, 0, 10000)
        probe_states = check.count("probe_states", probe_states, 1, 1000)
        if probe_frequencies * probe_states > MAX_PROBES:
            raise ValueError(f"probe_frequencies × probe_states = {probe_frequencies} × "
                             f"{probe_states} = {probe_frequencies * probe_states} runs exceeds "
                             f"the bound {MAX_PROBES} (bounded work and memory)")
        auto_lyapunov = lyapunov_periods is None
        lyapunov_periods = 800 if auto_lyapunov else check.count(
            "lyapunov_periods", lyapunov_periods, 20, 10 ** 6)
        check.flag("search", search)
        if search:
            sweep_step = check.real("sweep_step", sweep_step, 0.0, hi - lo, lo_open=True,
                                    what="Ω grid step of the sweeps, at most the omega range")
            if (hi - lo) / sweep_step > MAX_SWEEP_POINTS:
                raise ValueError(f"sweep_step = {sweep_step:g} gives "
                                 f"{(hi - lo) / sweep_step:.3g} sweep frequencies over Ω {lo:g}–{hi:g}, more than "
                                 f"{MAX_SWEEP_POINTS} (bounded work)")
        max_amplitude = check.real("max_amplitude", max_amplitude, 0.0, None, lo_open=True)
        check.flag("progress", progress)
        return cls(lo, hi, max_period, sweep_step if search else 0.0, probe_frequencies,
                   probe_states, periods, auto_periods, record, max_amplitude,
                   lyapunov_periods, auto_lyapunov)


def _search(d, model, o, add, bar, level):
    """The search stage of ``response_diagram``: the up and down sweeps, the multi-start
    probe, the periodic attractors on no known branch (continued both ways, ``add``) and
    the non-periodic ones (their Lyapunov exponents), written into ``d``."""
    lo, hi, record, max_period = o.lo, o.hi, o.record, o.max_period
    grid = np.linspace(lo, hi, int(round((hi - lo) / o.sweep_step)) + 1)
    probe_grid = (np.linspace(lo, hi, o.probe_frequencies) if o.probe_frequencies
                  else np.empty(0))
    d.tested_omega = np.unique(np.concatenate([grid, probe_grid]))

    def run_lengths(om, minimum, decay, extra, auto, what, consequence):
        if not auto:
            return np.full(len(om), minimum, dtype=np.int64)
        n, capped = settling_periods(model, om, minimum, decay, extra)
        if capped.any():
            w = np.asarray(om)[capped]
            d.notes.append(
                f"{what} capped at {MAX_RUN_PERIODS} periods for Ω {w.min():.5g}–{w.max():.5g}"
                f" (ζ = {model.zeta:g}): ζτ = "
                f"{(MAX_RUN_PERIODS - extra) * 2 * np.pi * model.zeta / w.max():.3g} instead of "
                f"{decay:g} there, so {consequence}")
        return n

    def settle(om, what):
        return run_lengths(om, o.periods, SETTLE_DECAY, record, o.auto_periods, what,
                           "the attractors found may not have settled")

    def lyap(om):
        return run_lengths(om, o.lyapunov_periods, LYAPUNOV_DECAY, 0, o.auto_lyapunov,
                           "Lyapunov averages", "the error of λ₁ may exceed ζ and a verdict "
                           "(chaotic or not) may be wrong")
    bar("sweeps up and down")
    d.sweeps = sweep(model, grid, "both", periods=settle(grid, "settling of the sweeps"),
                     record=record, escapes="keep")
    cands = []
    limit = escape_threshold(model)
    for sw in d.sweeps:
        for i, w in enumerate(sw.omega):
            if not np.max(np.abs(sw.poincare[i])) < limit:
                # the run escaped: the sweep's later samples start from that unbounded motion
                d.escapes.append(Escape(float(w), f"sweep {sw.direction}", "exceeded"))
                if i + 1 < len(sw.omega):
                    d.notes.append(f"the sweep {sw.direction} escaped at Ω = {w:.5f} (|u| > "
                                   f"{limit:.4g}); its later samples start from that "
                                   f"unbounded motion and are not used")
                break
            cands.append((float(w), sw.poincare[i], float(sw.u_max[i]), float(sw.u_min[i]),
                          f"sweep {sw.direction}"))
    if o.probe_frequencies:
        bar("multi-start probe")
        cands += _probe(model, probe_grid, o.probe_states,
                        settle(probe_grid, "settling of the probe"), record)
    periodic, other = [], []
    for c in cands:
        w, samples, umax, umin, src = c
        if not (np.all(np.isfinite(samples)) and np.max(np.abs(samples)) < limit):
            d.escapes.append(Escape(w, src, "exceeded"))
            continue
        p = detect_period(samples, SETTLED_RTOL, max_period=max(max_period, record // 2))
        if 1 <= p <= max_period:
            periodic.append((w, p, samples, src))
        else:
            other.append(c)
    other = _separate_escapes(d, model, other)
    bar(f"checking {len(periodic)} periodic attractors")
    _adopt_periodic(d, model, periodic, add, o.max_amplitude, level)
    bar(f"Lyapunov exponents of {len(other)} non-periodic attractors")
    n_lyap = lyap(np.array([c[0] for c in other])) if other else np.empty(0, dtype=np.int64)
    d.nonperiodic, settled, escaped = _classify(model, other, n_lyap, record, max_period)
    d.escapes += escaped
    if settled:
        bar(f"checking {len(settled)} attractors that settled on a longer run")
        _adopt_periodic(d, model, settled, add, o.max_amplitude, level)


def _stable_at(d, w):
    """Some branch of ``d`` has a stable orbit at Ω = ``w``."""
    return any(o.stable for b in d.branches for o in b.at(w))


def _search_system(d, model, o, add, bar, level):
    """The search stage for a system of several degrees of freedom (``SystemModel``): at
    each of ``probe_frequencies`` speeds where no branch has a stable orbit, the motion
    from the period-1 orbit there, perturbed along its most unstable direction, is
    classified (``motion.classify_motion``): a periodic attractor of period ≤
    ``max_period`` is refined and continued; a quasi-periodic, chaotic, longer-period or
    unsettled one goes to ``d.nonperiodic``, an escape to ``d.escapes``."""
    grid = np.linspace(o.lo, o.hi, o.probe_frequencies) if o.probe_frequencies else \
        np.empty(0)
    d.tested_omega = grid
    periodic = []
    todo = [w for w in grid if not _stable_at(d, w)]
    bar(f"classifying the motion at {len(todo)} speeds without a stable orbit")
    for w in todo:
        try:
            orb = periodic_orbit(model, w, guess=d.branches[0].at(w)[0].state)
        except (ShootingError, IndexError) as e:
            d.notes.append(f"Ω = {w:.5f}: no period-1 orbit to start the probe from ({e})")
            continue
        if orb.stable:  # stable there (the branch points around it were not both)
            continue
        mu, vec = np.linalg.eig(orb.monodromy)
        v = np.real(vec[:, int(np.argmax(np.abs(mu)))])
        start = orb.state0 + PROBE_KICK * max(1.0, float(np.abs(orb.state0).max())) * v \
            / np.linalg.norm(v)
        m = classify_motion(model, w, start, settle=o.periods, periods=o.lyapunov_periods,
                            record=o.record)
        src = "probe from the unstable period-1 orbit"
        if m.kind == "unbounded":
            d.escapes.append(Escape(float(w), src, "exceeded"))
        elif m.kind == "periodic" and m.period <= o.max_period:
            periodic.append((float(w), m.period, m.samples, src))
        else:
            verdict = {"periodic": "not chaotic"}.get(m.kind, m.kind)
            force = orbit_mesh_force(model, w, m.state, o.record)[0]
            d.nonperiodic.append(NonPeriodic(
                omega=float(w), u_max=float(m.u_max), u_min=float(m.u_min),
                lyapunov=tuple(float(x) for x in m.lyapunov[:2]), error=float(m.error),
                verdict=verdict, source=src, state=m.state.copy(), force_max=force,
                rotation=float(m.rotation), period=int(m.period)))
    if periodic:
        _adopt_periodic(d, model, periodic, add, o.max_amplitude, level)


def _note_divergences(d):
    for k, b in enumerate(d.branches):
        for dv in b.divergences:
            d.notes.append(f"branch {k} (period {b.period}) grows without bound towards "
                           f"Ω* = {dv.omega_star:.6f} (an edge of the unbounded band); it is "
                           f"drawn up to a half peak-to-peak of {dv.amplitude_cut:.3g} b at "
                           f"Ω = {dv.omega_cut:.6f}")


def _progress(progress):
    """A callable taking a stage name (None closes): a tqdm bar over stages, or silence."""
    if not progress:
        return lambda msg: None
    from tqdm.auto import tqdm
    bar = tqdm(desc="response diagram", bar_format="{desc}: {elapsed} {postfix}",
               leave=False)

    def step(msg):
        if msg is None:
            bar.close()
        else:
            bar.set_postfix_str(msg)
    return step


def _follow_doublings(d, k, opts, bar):
    """Period-doubled branches at the period-doubling points of branch ``k``."""
    b = d.branches[k]
    if 2 * b.period > d.max_period:
        return
    for pd in b.period_doublings():
        if _covered(d, pd, 2 * b.period):
            continue
        bar(f"period doubling of branch {k} at Ω = {pd.omega:.4f}")
        try:
            nb = period_doubling_branch(
                d.model, pd, origin=f"period doubling of branch {k} at Ω = {pd.omega:.6f}",
                omega=opts["omega"], max_amplitude=opts["max_amplitude"],
                settings=opts["level"](2 * b.period))
        except (ContinuationError, ShootingError) as e:
            d.notes.append(f"branch {k}, Ω = {pd.omega:.6f}: {e}")
            continue
        _append(d, nb, parent=(k, next(j for j, p in enumerate(b.special_points) if p is pd)))
        _follow_doublings(d, len(d.branches) - 1, opts, bar)


def _append(d, branch, parent=None):
    """Add a branch (born at ``parent`` = (branch number, special-point index), or a
    root); its special points learn its number and its notes (special points not located
    or dropped) go to the diagram's notes with it."""
    k = len(d.branches)
    branch.parent = parent
    for p in branch.special_points:
        p.branch = k
    d.branches.append(branch)
    d.notes += [f"branch {k}: {n}" for n in branch.notes]


def _covered(d, pd, period):
    """Whether a known period-``period`` branch passes through the point ``pd`` (a
    period-2n branch joins the period-n branch at both its period doublings): the
    distance from (state, Ω) of ``pd`` to the branch's polyline is below 1e-3 (relative).
    In permanent contact the equation is linear and the branch crosses the period
    doubling on a vertical segment, so its ends need not be there."""
    z = np.append(pd.state, pd.omega)
    tol = 1e-3 * max(1.0, float(np.linalg.norm(z)))
    for b in d.branches:
        if b.period != period or len(b) < 2:
            continue
        Z = np.column_stack([b.state, b.omega])
        a, e = Z[:-1], np.diff(Z, axis=0)
        t = np.clip(np.einsum("ij,ij->i", z - a, e) / np.maximum(
            np.einsum("ij,ij->i", e, e), 1e-300), 0.0, 1.0)
        if np.min(np.linalg.norm(a + t[:, None] * e - z, axis=1)) < tol:
            return True
    return False


def _probe(model, omegas, n_states, periods, record):
    """Integrate ``n_states`` initial states at every frequency, ``periods[i]`` periods at
    ``omegas[i]`` (one parallel batch per distinct count)."""
    rng = np.random.default_rng(20261213)  # fixed: the probe is reproducible
    u_c = default_start(model)[0]
    base = np.array([[u_c + 3.0, 0.0], [u_c - 3.0, 0.0], [u_c, 3.0], [u_c, -3.0],
                     [-1.5, 0.0], [u_c + 6.0, 0.0], [u_c + 1.0, -1.0], [u_c - 1.5, 1.5]])
    if n_states > len(base):
        base = np.vstack([base, np.column_stack([u_c + rng.uniform(-4, 6, n_states - len(base)),
                                                 rng.uniform(-4, 4, n_states - len(base))])])
    states = np.tile(base[:n_states], (len(omegas), 1))
    om = np.repeat(omegas, n_states)
    per = np.repeat(np.asarray(periods, dtype=np.int64), n_states)
    out = [None] * len(om)
    for n in np.unique(per):
        idx = np.flatnonzero(per == n)
        n = int(n)
        ends, ext, poinc = flow_many(model, om[idx], states[idx], periods=n,
                                     record_from=n - record, escapes="keep")
        for j, i in enumerate(idx):
            out[i] = (float(om[i]), poinc[j, n - record:], float(ext[j, 0]), float(ext[j, 1]),
                      "probe")
    return out


def _adopt_periodic(d, model, periodic, add, max_amplitude, level):
    """Refine every periodic attractor that lies on no known branch and continue it."""
    seen = []  # (Ω, period, stroboscopic points) of attractors already accounted for
    for w, p, samples, src in sorted(periodic, key=lambda c: (c[1], c[0])):
        pts = samples[-p:]
        if any(abs(w - w2) < 1e-12 and p == p2 and same_state(P2, pts[-1]) for w2, p2, P2 in seen):
            continue
        if _on_branch(d, model, w, p, pts):
            seen.append((w, p, pts))
            continue
        try:
            orb = periodic_orbit(model, w, period=p, guess=pts[-1])
        except ShootingError as e:
            d.notes.append(f"Ω = {w:.5f} ({src}): period-{p} attractor not refined: {e}")
            seen.append((w, p, pts))
            continue
        strobe = orb.stroboscopic()
        seen.append((w, p, strobe))
        q = _minimal_period(orb)
        if q < p:  # a period-q orbit taken p/q times (a slow transient looked like period p)
            orb = periodic_orbit(model, w, period=q, guess=orb.state0)
            strobe, p = orb.stroboscopic(), q
            seen.append((w, p, strobe))
        if _on_branch(d, model, w, p, strobe):
            continue
        if 0.5 * (orb.u_max - orb.u_min) > max_amplitude:
            if not _on_diverging_stretch(d, w, p):
                d.notes.append(f"Ω = {w:.5f} ({src}): a period-{p} attractor beyond the "
                               f"amplitude bound {max_amplitude:g} b (half peak-to-peak "
                               f"{0.5 * (orb.u_max - orb.u_min):.4g} b) is not continued")
            continue
        try:
            br = continue_orbit(orb, omega=d.omega_range, max_amplitude=max_amplitude,
                                origin=f"attractor found at Ω = {w:.6f} ({src})",
                                settings=level(p))
        except (ContinuationError, ShootingError) as e:
            d.notes.append(f"Ω = {w:.5f} ({src}): period-{p} attractor not continued: {e}")
            continue
        add(br)


def _on_diverging_stretch(d, w, p):
    """Ω = ``w`` lies between the cut and the asymptote of a stable diverging end of a
    period-``p`` branch: an attractor there beyond the amplitude bound is that branch's
    continuation towards Ω*."""
    for b in d.branches:
        for dv in b.divergences:
            if b.period == p and b.stable[b.divergence_point(dv)] and \
                    min(dv.omega_cut, dv.omega_star) <= w <= max(dv.omega_cut, dv.omega_star):
                return True
    return False


def _on_branch(d, model, w, p, points):
    """Whether the period-``p`` orbit through ``points`` at Ω = ``w`` lies on a known
    period-``p`` branch: shooting from the branch state interpolated at ``w`` must land on
    one of ``points``."""
    for b in d.branches:
        if b.period != p or len(b) < 2:
            continue
        for o in b.at(w):
            guess = o.state
            if np.min(np.linalg.norm(points - guess, axis=1)) > 0.5 * max(1.0, np.linalg.norm(guess)):
                continue
            try:
                orb = periodic_orbit(model, w, period=p, guess=guess, max_iter=12)
            except ShootingError:
                continue
            if same_state(points, orb.state0):
                return True
    return False


def _separate_escapes(d, model, other):
    """The non-periodic candidates without the runs that grow without bound
    (``runs_escape``: continued inside the unbounded band until they pass the escape
    threshold), which become ``Escape`` s."""
    if not other:
        return other
    grows = runs_escape(model, [c[0] for c in other], [c[1][-1] for c in other])
    d.escapes += [Escape(c[0], c[4], "grew") for c, g in zip(other, grows) if g]
    return [c for c, g in zip(other, grows) if not g]


def _classify(model, other, n_periods, record, max_period):
    """Lyapunov exponents and a verdict for each non-periodic attractor (``n_periods[i]``
    periods for the i-th): (NonPeriodic list, attractors that turned out periodic, the
    ``Escape`` s of trajectories that grew without bound during the runs: no exponents).

    λ₁ > 0 and λ₁ > 2·error (error = |λ₁(n) − λ₁(n/2)|) must hold on the first run and
    on a second of 2n periods from its end.  Where the second run does not confirm it,
    ``record`` periods after it are checked for a period ≤ ``max_period``: such an
    attractor is returned as (Ω, period, samples, source) for adoption; else "not
    settled"."""
    if not other:
        return [], [], []
    om = np.array([c[0] for c in other])
    states = np.array([c[1][-1] for c in other])
    n1 = np.asarray(n_periods, dtype=np.int64)
    full, half, ends = lyapunov_runs(model, om, states, n1)
    err = np.abs(full[:, 0] - half)
    first = (full[:, 0] > 0) & (full[:, 0] > 2 * err)
    second = {}
    if first.any():  # confirm on a run twice as long from the end of the first
        k = np.flatnonzero(first)
        full2, half2, ends2 = lyapunov_runs(model, om[k], ends[k], 2 * n1[k])
        err2 = np.abs(full2[:, 0] - half2)
        ok2 = (full2[:, 0] > 0) & (full2[:, 0] > 2 * err2)
        late = flow_many(model, om[k], ends2, periods=record, record_from=0, escapes="keep")
        for j, i in enumerate(k):
            second[i] = (float(full2[j, 0]), float(err2[j]), bool(ok2[j]), late.poincare[j],
                         late.extremes[j])
    out, settled, notes = [], [], []
    for i, (w, samples, umax, umin, src) in enumerate(other):
        verdict, conf = "not chaotic", None
        if not np.all(np.isfinite(full[i])) or (
                first[i] and not np.all(np.isfinite(second[i][3]))):
            notes.append(Escape(w, src, "grew"))  # during the Lyapunov runs: no exponents
            continue
        if first[i]:
            l1b, e2, ok2, late_samples, late_ext = second[i]
            conf = (l1b, e2)
            if ok2:
                verdict = "chaotic"
            else:
                p = detect_period(late_samples, SETTLED_RTOL,
                                  max_period=max(max_period, record // 2))
                if 1 <= p <= max_period and np.max(np.abs(late_samples)) < escape_threshold(model):
                    settled.append((w, p, late_samples,
                                    f"{src}; periodic after {3 * int(n1[i])} more periods"))
                    continue
                verdict = "not settled"
        tr = time_response(model, w, state=samples[-1], transient=0, periods=record,
                           steps_per_period=steps_for(model, w))
        out.append(NonPeriodic(omega=w, u_max=umax, u_min=umin,
                               lyapunov=(float(full[i, 0]), float(full[i, 1])),
                               error=float(err[i]), verdict=verdict, source=src,
                               state=samples[-1].copy(), force_max=float(tr.mesh_force.max()),
                               confirmation=conf))
    return out, settled, notes
