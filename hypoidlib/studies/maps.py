"""Operating maps (notebook 10): where in (speed, torque) a gear pair jumps, loses contact,
hits the back flank or goes subharmonic — by continuation of the boundaries themselves.

``operating_map`` computes the period-1 frequency response at a few probe loads (or values
of another parameter, e.g. the TE amplitude), collects their folds, period doublings and
grazing points (u_min = 1: contact loss; u_min = −1: back-flank contact), and continues
each through (Ω, F) with ``fold_curve``,
``period_doubling_curve`` and ``grazing_curve``, through the grazing corners on them.  A
probe's special point that lies on a curve already traced is not traced again, so each
boundary is computed once; a curve that still ends early is continued from a special point
of another probe beyond it.  The boundaries are located to the continuation tolerance, not
to a grid spacing.

Between the two branches of a fold curve the response has two stable orbits (hysteresis:
a run-up and a run-down jump at different speeds); the cusp, where they meet, ends the jump
region.  Between the period-doubling curves lies the period-2 tongue; where its edges lose
contact they pass a corner each and join in an arc just below contact loss, which closes it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import validation as check
from ..engine.cluster import check_client, run_chunks
from ..analysis.intervals import merged
from ..solvers.continuation import Status
from ..model.axes import axis, model_axis
from ..analysis.curves import (grazing_boundary, fold_curve, grazing_curve, check_plot,
                     period_doubling_curve)
from ..model.mesh import GearPair, Model
from ..model.system import GearSystem
from ..analysis.plotting import REGIME_COLOURS
from ..analysis.unbounded import UNBOUNDED_LABEL, unbounded_band
from ..analysis.sweep import RegimeMap
from ..analysis.response import frequency_response, switch
from .units import SystemUnits

__all__ = ["OperatingMap", "operating_map", "MAP_BOUNDARIES"]

# the boundaries an operating map continues: (curve kind, grazing boundary)
MAP_BOUNDARIES = (("fold", ""), ("period-doubling", ""), ("grazing", "u_min=1"),
                  ("grazing", "u_min=-1"))
MAP_LOAD_MAX = 1e3  # largest nondimensional mean load of a map (F = load / (k_mean b))
MAP_MAX_AMPLITUDE = 10.0  # (u_max − u_min)/2 beyond which a probe branch is not followed
COVER_TOL = 5e-3  # a special point within this |ΔΩ| of a traced curve of its kind lies on it
_TRACE = {"fold": fold_curve, "period-doubling": period_doubling_curve,
          "grazing": grazing_curve}
_STYLE = {("fold", ""): dict(color="k", lw=1.6, label="fold (jump boundary)"),
          ("period-doubling", ""): dict(color="tab:blue", lw=1.4, label="period doubling"),
          ("grazing", "u_min=1"): dict(color="tab:green", lw=1.2,
                                       label="contact loss (u_min = 1)"),
          ("grazing", "u_min=-1"): dict(color="tab:red", lw=1.2,
                                        label="back-flank contact (u_min = −1)")}


def _key(point_or_curve):
    kind = point_or_curve.kind
    if kind != "grazing":
        return kind, ""
    b = getattr(point_or_curve, "boundary", None)
    return kind, b if b is not None else grazing_boundary(point_or_curve)


def curve_crossings(curve, value, stable_only=False):
    """Ω where ``curve`` crosses ``value`` of its parameter (linear
    interpolation between its points), sorted; with ``stable_only`` only where the curve's
    orbit is stable."""
    v, w = curve.values, curve.omega
    st = curve.stable
    out = []
    for i in range(len(v) - 1):
        if stable_only and not (st[i] and st[i + 1]):
            continue
        a, b = v[i] - value, v[i + 1] - value
        if a == 0.0:
            out.append(float(w[i]))
        elif a * b < 0.0:
            out.append(float(w[i] + (w[i + 1] - w[i]) * a / (a - b)))
    if len(v) and v[-1] == value and not (stable_only and not st[-1]):
        out.append(float(w[-1]))
    return sorted(out)


@dataclass
class OperatingMap:
    """Boundaries of the response over (Ω, F): ``curves`` (Curve, each a fold,
    period-doubling or grazing curve of the period-1 orbits, or a fold curve of the
    period-2 orbits), the ``probes`` (the period-1 frequency responses whose special
    points started them) and their ``subharmonic_branches`` (period 2), the axes' ``omega``
    bounds and the second ``parameter``'s ``bounds`` (default the load) and, when made from
    one, the ``gear_pair`` (plots in rpm and N·m or µm)."""

    model: Model
    omega: tuple
    bounds: tuple
    curves: list
    probes: list
    subharmonic_branches: list = field(default_factory=list)
    regimes: list = field(default_factory=list)  # (value, separated Ω intervals, back flank)
    gear_pair: GearPair | None = None
    parameter: str = "load"
    notes: list = field(default_factory=list)
    unbounded: list = field(default_factory=list)  # (value, band intervals, bare intervals)

    @property
    def load(self):
        """The load bounds (F_lo, F_hi) of a map over the load."""
        if self.parameter != "load":
            raise ValueError(f"this map is over {self.parameter}, not the load: see bounds")
        return self.bounds

    def of(self, kind, boundary="", period=1):
        """The curves of one kind ("fold", "period-doubling", "grazing" with boundary
        "u_min=1" or "u_min=-1") of period-``period`` orbits."""
        if (kind, boundary) not in MAP_BOUNDARIES:
            raise ValueError("kind and boundary must be one of " + ", ".join(
                f"({k!r}, {b!r})" for k, b in MAP_BOUNDARIES) + f", got ({kind!r}, "
                f"{boundary!r})")
        return [c for c in self.curves if _key(c) == (kind, boundary) and c.period == period]

    def _value(self, value):
        """``value`` of the map's parameter, checked to be finite and inside its bounds."""
        hint = (" (the nondimensional load F: for a torque T use "
                "gear_pair.load_from_torque(T))" if self.parameter == "load" else "")
        return check.real(f"value of {self.parameter}{hint}", value, self.bounds[0],
                          self.bounds[1])

    def cusps(self):
        """(Ω, F) of every cusp of the fold curves."""
        return sorted({(round(p.omega, 10), round(p.value, 10)) for c in self.of("fold")
                       for p in c.cusps()})

    def crossings(self, value, kind, boundary="", period=1, stable_only=False):
        """Ω at which the boundaries of one kind cross ``value`` of the parameter (the
        mean load F by default), sorted; ``stable_only``: where the orbit there is stable."""
        value = self._value(value)
        return sorted(w for c in self.of(kind, boundary, period)
                      for w in curve_crossings(c, value, stable_only))

    def jump_intervals(self, value):
        """Ω intervals with two stable period-1 orbits (between consecutive fold
        crossings) at ``value`` of the parameter."""
        w = self.crossings(value, "fold")
        return [(w[i], w[i + 1]) for i in range(0, len(w) - 1, 2)]

    def subharmonic_intervals(self, value):
        """Ω intervals between consecutive period-doubling crossings at ``value``."""
        w = self.crossings(value, "period-doubling")
        return [(w[i], w[i + 1]) for i in range(0, len(w) - 1, 2)]

    def coexistence_intervals(self, value):
        """Ω intervals, outside the period-2 tongue, in which a stable period-2 orbit
        coexists with the stable period-1 orbit at ``value`` of the parameter: from the
        lowest fold of the period-2 orbits below the tongue up to its lower edge, and from
        its upper edge up to the highest period-2 fold above it (the period-2 branches born
        at the edges bend away from the tongue and fold back, stable on the arm beyond the
        fold).  Near an edge that stable orbit may grow without bound (see ``unbounded``)."""
        folds = self.crossings(value, "fold", period=2)
        edges = self.crossings(value, "period-doubling")
        if not edges or not folds:
            return []
        out = []
        if folds[0] < edges[0]:
            out.append((folds[0], edges[0]))
        if folds[-1] > edges[-1]:
            out.append((edges[-1], folds[-1]))
        return out

    def _row_strips(self, ax, rows, x, gp, styles):
        """Strips of Ω intervals, one band of the parameter per row (value, intervals…)
        reaching halfway to the neighbouring rows; ``styles`` = [(column, PolyCollection
        keywords)], one collection per column."""
        from matplotlib.collections import PolyCollection
        from ..analysis.plotting import axis_values
        v = np.array([r[0] for r in rows])
        mids = np.sqrt(v[1:] * v[:-1]) if v.min() > 0 else 0.5 * (v[1:] + v[:-1])
        edges = np.concatenate(([self.bounds[0]], mids, [self.bounds[1]]))
        for k, style in styles:
            strips = []
            for row, y0, y1 in zip(rows, edges[:-1], edges[1:]):
                ya, yb = axis(self.parameter).to_units([y0, y1], gp)
                for a, b in row[k]:
                    xa, xb = axis_values(np.array([a, b]), x, gp)
                    strips.append([(xa, ya), (xb, ya), (xb, yb), (xa, yb)])
            if strips:
                ax.add_collection(PolyCollection(strips, **style))

    def _draw_impact_regions(self, ax, x, gp):
        """Strips, one per computed row of ``regimes``, of the Ω intervals in which a stable
        period-1 orbit loses contact (light green) or strikes the back flank (light red)."""
        self._row_strips(ax, self.regimes, x, gp, [
            (1, dict(facecolors=REGIME_COLOURS[1], edgecolors="none", zorder=0,
                     label="teeth separate (a stable orbit)")),
            (2, dict(facecolors=REGIME_COLOURS[2], edgecolors="none", zorder=0,
                     label="back-flank impacts (a stable orbit)"))])

    def unbounded_at(self, value):
        """(band, bare) at the probe value nearest ``value``: the Ω intervals of the
        unbounded band (a run started large enough grows without bound) and those in it
        where the probe response has no stable bounded orbit of period 1 or 2 (the runs
        there grow without bound: no bounded attractor was found)."""
        value = self._value(value)
        if not self.unbounded:
            return [], []
        k = int(np.argmin([abs(v - value) for v, _, _ in self.unbounded]))
        return list(self.unbounded[k][1]), list(self.unbounded[k][2])

    def _draw_unbounded(self, ax, x, gp):
        """Hatch the band (strips between the probe values) and cross-hatch where no
        bounded attractor was found."""
        common = dict(facecolors="none", edgecolors="firebrick", lw=0, zorder=3)
        self._row_strips(ax, self.unbounded, x, gp, [
            (1, dict(hatch="///", label=UNBOUNDED_LABEL, **common)),
            (2, dict(hatch="xx", label="no bounded attractor (runs grow without bound)",
                     **common))])

    def summary(self) -> str:
        lines = [f"operating map: Ω in [{self.omega[0]:g}, {self.omega[1]:g}], "
                 f"{self.parameter} in [{self.bounds[0]:.6g}, {self.bounds[1]:.6g}]; "
                 f"{len(self.curves)} curves from "
                 f"{len(self.probes)} probe responses"]
        if self.gear_pair is not None:
            label, v = _in_units(self.parameter, self.bounds, self.gear_pair)
            lines.append(f"  {label.split(' [')[0]} {v[0]:.4g}–{v[1]:.4g} "
                         f"[{label.split('[')[-1]}, Ω = 1 is "
                         f"{float(self.gear_pair.pinion_rpm(1.0)):.0f} rpm")
        for c in self.curves:
            lines.append(f"  {c.label:<28} {len(c):>4} points, Ω {c.omega.min():.5f}–"
                         f"{c.omega.max():.5f}, {self.parameter} {c.values.min():.5f}–{c.values.max():.5f}"
                         + (f", cusp at Ω = {c.cusps()[0].omega:.6f}, {self.parameter} = "
                            f"{c.cusps()[0].value:.6f}" if c.cusps() else ""))
        for value, band, bare in self.unbounded:
            if not band:
                continue
            label, v = _in_units(self.parameter, [value], self.gear_pair)
            name, _, unit = label.partition(" [")
            where = (f"{name} {v[0]:.4g} {unit.rstrip(']')}" if self.gear_pair is not None
                     else f"{self.parameter} = {value:.6g}")
            row = f"  unbounded band at {where}: " + ", ".join(
                _omega_rpm(a, b, self.gear_pair) for a, b in band)
            row += ("; no bounded attractor (period ≤ 2) in " + ", ".join(
                _omega_rpm(a, b, self.gear_pair) for a, b in bare)) if bare else \
                "; a stable bounded orbit exists throughout"
            lines.append(row)
        return "\n".join(lines + [f"  note: {n}" for n in self.notes])

    def plot(self, ax=None, x="omega", gear_pair=None, shade=True, legend=True,
             regime_map=None):
        """The boundaries in (Ω or rpm, the parameter or its engineering unit: pinion
        torque, TE in µm); with ``shade`` the jump region (grey), the period-2 tongue
        (light blue) and where a stable period-2 orbit coexists with period 1 (light
        purple); cusps ◆.  ``regime_map``: a ``RegimeMap`` on the same axes drawn
        underneath (the run-up's regime: no impact, single- or double-sided)."""
        from ..analysis.plotting import axes_or_new, axis_values
        gp = gear_pair if gear_pair is not None else self.gear_pair
        check_plot(x, gp, shade, legend)
        if regime_map is not None and not isinstance(regime_map, RegimeMap):
            raise ValueError(f"regime_map must be a RegimeMap (hl.regime_map), got "
                             f"{type(regime_map).__name__}")
        ax = axes_or_new(ax)
        if regime_map is not None:  # the brute-force run-up regimes as the background
            _draw_regimes(ax, regime_map, self.parameter, x, gp)
        elif shade and self.regimes:
            self._draw_impact_regions(ax, x, gp)
        if shade and self.unbounded:
            self._draw_unbounded(ax, x, gp)
        if shade:  # one polygon collection per region: strips of the intervals over a grid
            from matplotlib.collections import PolyCollection
            values = np.linspace(self.bounds[0], self.bounds[1], 241)
            half = 0.5 * (values[1] - values[0])
            regions = ((self.jump_intervals, "0.78", "jump (two stable orbits)"),
                       (self.subharmonic_intervals, "#cfe3f5", "period-2 tongue"),
                       (self.coexistence_intervals, "#e4d7ef",
                        "period 2 coexists with period 1"))
            for intervals, colour, label in regions:
                strips = []
                for v in values:
                    y0, y1 = axis(self.parameter).to_units([v - half, v + half], gp)
                    for a, b in intervals(v):
                        xa, xb = axis_values(np.array([a, b]), x, gp)
                        strips.append([(xa, y0), (xb, y0), (xb, y1), (xa, y1)])
                if strips:
                    ax.add_collection(PolyCollection(strips, facecolors=colour,
                                                     edgecolors="none", label=label))
        seen = set()
        for c in self.curves:
            key = _key(c) + (c.period,)
            style = dict(_STYLE.get(key[:2], dict(color="0.4")) if c.period == 1 else
                         dict(color="tab:purple", lw=1.2, ls="--",
                              label=f"fold of the period-{c.period} orbit"))
            if key in seen:
                style["label"] = "_nolegend_"
            seen.add(key)
            c.plot(ax, x=x, gear_pair=gp, **style)
        for w, F in self.cusps():
            ax.plot(axis_values(np.array([w]), x, gp)[0],
                    axis(self.parameter).to_units([F], gp)[0], "D", mfc="w", mec="k",
                    ms=7, label="cusp" if (w, F) == self.cusps()[0] else None, zorder=5)
        ax.set_xlim(*axis_values(np.array(self.omega), x, gp))
        ax.set_ylim(*axis(self.parameter).to_units(self.bounds, gp))
        if legend:
            ax.legend(fontsize=8, loc="upper right")
        return ax

    def __repr__(self):
        return (f"OperatingMap({len(self.curves)} curves, {len(self.cusps())} cusps, Ω in "
                f"{self.omega}, {self.parameter} in ({self.bounds[0]:.6g}, "
                f"{self.bounds[1]:.6g}))")




def _in_units(parameter, values, gp):
    """(label, values) of the map's parameter axis, in engineering units with a pair."""
    a = axis(parameter)
    return a.label(gp), a.to_units(values, gp)


def _omega_rpm(a, b, gp):
    """"Ω a–b" with the pinion rpm when a gear pair is known."""
    out = f"Ω {a:.6f}–{b:.6f}"
    if gp is not None:
        r0, r1 = gp.pinion_rpm(np.array([a, b]))
        out += f" ({r0:.0f}–{r1:.0f} rpm)"
    return out


def _draw_regimes(ax, rm, parameter, x, gp):
    """A RegimeMap as coloured cells (its regime codes) with × where the run-up is not
    period 1 (``plotting.plot_regime_map``), in the map's units."""
    from ..analysis.plotting import plot_regime_map
    if parameter != "load":
        raise ValueError("regime_map= needs a map over the load (a RegimeMap is over F)")
    plot_regime_map(rm, ax, x=x, gear_pair=gp, y=axis("load").to_units(rm.load, gp))

def _covered(point, value, curves):
    """Whether a probe's special point (at ``value`` of the parameter) lies on a traced
    curve of its kind."""
    key = _key(point)
    return any(_key(c) == key and c.period == point.period
               and any(abs(w - point.omega) < COVER_TOL for w in curve_crossings(c, value))
               for c in curves)


def _on_period_doubling(point, doublings):
    return any(abs(point.omega - d.omega) < COVER_TOL for d in doublings)


def _below(w, u, level):
    """Ω intervals of a monotonic run of points (w, u) where u < level (linear
    interpolation of the crossings)."""
    out, start = [], None
    for i in range(len(w)):
        inside = u[i] < level
        if i == 0:
            start = w[0] if inside else None
            continue
        if inside != (u[i - 1] < level):
            t = (level - u[i - 1]) / (u[i] - u[i - 1])
            cross = w[i - 1] + t * (w[i] - w[i - 1])
            if inside:
                start = cross
            else:
                out.append(tuple(sorted((start, cross))))
                start = None
    if start is not None:
        out.append(tuple(sorted((start, w[-1]))))
    return out


def _impact_row(value, model, parameter, omega, settings, max_amplitude):
    """(value, Ω intervals where a stable period-1 orbit loses contact, where one strikes
    the back flank) from the period-1 response at ``value`` of the parameter."""
    br = frequency_response(model_axis(model, parameter).set(model, value), omega=omega,
                            settings=settings, max_amplitude=max_amplitude)
    seg = br.segment if br.segment is not None else np.zeros(len(br), int)
    st = br.stable
    separated, back = [], []
    i = 0
    while i < len(br):  # runs of consecutive stable points of one segment (monotonic in Ω)
        j = i
        while j + 1 < len(br) and st[i] and st[j + 1] and seg[j + 1] == seg[i]:
            j += 1
        if st[i] and j > i:
            w, u = br.omega[i:j + 1], br.u_min[i:j + 1]
            separated += _below(w, u, 1.0)
            back += _below(w, u, -1.0)
        i = j + 1
    return float(value), merged(separated), merged(back)


def _probe(value, model, parameter, omega, settings, subharmonics, max_amplitude):
    """One probe: the period-1 frequency response at ``value`` of the parameter and, with
    ``subharmonics``, the period-2 branches born at its period doublings."""
    br = frequency_response(model_axis(model, parameter).set(model, value), omega=omega,
                            settings=settings, max_amplitude=max_amplitude)
    subs = ([switch(p, omega=omega, max_amplitude=max_amplitude)
             for p in br.period_doublings()] if subharmonics else [])
    return br, subs


def _unbounded_row(model, parameter, value, omega, br, subs):
    """(band, bare) at ``value``: the unbounded band's Ω intervals and the parts of them
    where none of the probe's branches (period 1, and the period-2 branches born at its
    period doublings) has a stable point: intervals between consecutive stable points of a
    branch count as covered, a branch's diverging end does not (it is unbounded)."""
    band = list(unbounded_band(model_axis(model, parameter).set(model, value), omega).intervals)
    covered = []
    for b in [br, *subs]:
        st = b.stable
        for i in np.flatnonzero(st[:-1] & st[1:] & (b.segment[:-1] == b.segment[1:])):
            covered.append(tuple(sorted((float(b.omega[i]), float(b.omega[i + 1])))))
        first = int(np.argmax(st)) if st.any() else 0
        if b is not br and first > 0 and not any(
                p.kind in ("fold", "period-doubling") and 0 < p.index <= first
                for p in b.special_points):
            # born at its period doubling with a multiplier near +1: neutral, not unstable,
            # up to its first stable point
            covered.append(tuple(sorted((float(b.omega[0]), float(b.omega[first])))))
        for p in b.special_points:  # a stable stretch up to its located boundary
            if p.kind in ("fold", "period-doubling") and 0 < p.index < len(b):
                j = p.index - 1 if st[p.index - 1] else p.index
                if st[j]:
                    covered.append(tuple(sorted((float(b.omega[j]), p.omega))))
    bare = []
    for a, c in band:
        pieces = [(a, c)]
        for x0, x1 in merged(covered):
            pieces = [q for lo_, hi_ in pieces
                      for q in ((lo_, min(hi_, x0)), (max(lo_, x1), hi_)) if q[1] > q[0]]
        bare += pieces
    return band, bare


def _trace(point, model, parameter, omega, bounds, settings):
    """The curve of a probe's special point (one task with a client)."""
    return _TRACE[point.kind](model, point, parameter, bounds=bounds, omega=omega,
                              settings=settings)


def _map_axes(model_or_gear_pair, load, torque, parameter, bounds):
    """(gear pair or None, model, parameter name, (low, high)) of a map: exactly one of
    load, torque (with a GearPair) and parameter (with bounds in its domain)."""
    if isinstance(model_or_gear_pair, GearSystem):  # in its engineering units
        model_or_gear_pair = SystemUnits(model_or_gear_pair)
    gp = model_or_gear_pair if isinstance(model_or_gear_pair, (GearPair, SystemUnits)) \
        else None
    model = gp.model() if gp is not None else model_or_gear_pair
    try:
        check.model(model, "model_or_gear_pair", systems=True)
    except TypeError:
        raise TypeError(f"model_or_gear_pair must be a hypoidlib.Model, GearPair, "
                        f"GearSystem or SystemModel, got {type(model_or_gear_pair).__name__}"
                        ) from None
    given = [n for n, v in (("load", load), ("torque", torque), ("parameter", parameter))
             if v is not None]
    if len(given) != 1:
        raise ValueError("give exactly one of load (F_lo, F_hi), nondimensional, torque "
                         "(T_lo, T_hi) [N m], which needs a GearPair, and parameter (with "
                         f"bounds); got {', '.join(given) or 'none'}")
    if torque is not None:
        if gp is None:
            raise ValueError("torque= needs a GearPair or a GearSystem (a Model or a "
                             "SystemModel has no torque scale); give load= for it")
        t_lo, t_hi = check.interval("torque", torque, 0.0,
                                    float(gp.torque_from_load(MAP_LOAD_MAX)))
        lo, hi = (float(v) for v in gp.load_from_torque([t_lo, t_hi]))
        parameter = "load"
    elif load is not None:
        lo, hi = check.interval("load", load, 0.0, MAP_LOAD_MAX)
        parameter = "load"
    else:
        parameter = model_axis(model, parameter).name  # a known parameter
        if bounds is None:
            raise ValueError(f"parameter={parameter!r} needs bounds=(low, high)")
        lo, hi = check.interval("bounds", bounds)
        d_lo, d_hi = axis(parameter).domain(model)
        if not (d_lo <= lo and hi < d_hi):
            raise ValueError(f"bounds = {bounds!r} must lie in the domain of {parameter}: "
                             f"[{d_lo:g}, {d_hi:g})")
    if bounds is not None and parameter == "load":
        raise ValueError("bounds go with parameter=; the load range is load= (or torque=)")
    if parameter == "load" and lo <= 0.0:
        raise ValueError("the load range must be above zero (at zero load the orbits "
                         f"float: see rattle_response), got lower bound {lo!r}")
    return gp, model, parameter, (lo, hi)


def _boundaries(values, probed, args, client):
    """(curves, notes): the curves through the probes' special points (folds, period
    doublings, grazings; the folds of their period-2 branches), each point traced unless a
    curve found already passes through it; ``args`` = (model, parameter, Ω range, bounds,
    settings) of ``_trace``."""
    wanted = set(MAP_BOUNDARIES)
    curves, notes = [], []
    for value, (br, subs) in zip(values, probed):
        points = [p for p in br.special_points if _key(p) in wanted]
        # a period doubling is also a fold of the doubled map (μ = −1, μ² = 1): those
        # period-2 "folds" are the period-doubling curve itself, not a new boundary
        points += [p for b2 in subs for p in b2.folds()
                   if not _on_period_doubling(p, br.period_doublings())]
        todo = [p for p in points if not _covered(p, value, curves)]
        if client is None:  # trace as we go: a point covered by a new curve is skipped
            for p in todo:
                if not _covered(p, value, curves):
                    curves.append(_trace(p, *args))
        else:  # trace the probe's points in parallel, keep those not covered (same result)
            for p, c in zip(todo, run_chunks(_trace, todo, *args, client=client)):
                if not _covered(p, value, curves):
                    curves.append(c)
        if br.status in (Status.STALLED, Status.FAILED):
            notes.append(f"probe at {args[1]} = {value:.6g}: {br.end_reason}")
    return curves, notes


def operating_map(model_or_gear_pair, omega=(0.3, 2.5), load=None, torque=None,
                  parameter=None, bounds=None, probes=5, subharmonics=True, regions=24,
                  max_amplitude=MAP_MAX_AMPLITUDE, client=None, progress=False,
                  settings=None) -> OperatingMap:
    """The operating map over ``omega`` = (Ω_lo, Ω_hi) and the mean load: ``load`` = (F_lo,
    F_hi) nondimensional, or with a GearPair ``torque`` = (T_lo, T_hi) pinion torque [N m];
    or over another scalar ``parameter`` of the model (``te[0]``, ``stiffness[0]``,
    ``zeta``, ``coast_ratio``) within ``bounds``.

    ``probes`` frequency responses at values spaced geometrically over the range supply
    the special points; their fold, period-doubling and grazing (u_min = ±1) curves are
    continued over the range; with ``subharmonics`` also the fold curves of the period-2
    branches born at the period doublings (where a subcritical period-2 orbit ends: it
    coexists with the period-1 orbit between that curve and the period-doubling curve).
    With ``regions`` > 0 the impact regimes of the stable period-1 orbits are computed
    along that many loads (period-1 responses; the fill between the traced boundaries).
    Branches end where the response amplitude passes ``max_amplitude`` (in units of the
    half backlash b: beyond it the teeth would have to survive impacts of many
    backlashes).  ``client``: a ``dask.distributed.Client`` runs the probes and the curves
    of each probe on its workers (identical result)."""
    gp, model, parameter, (lo, hi) = _map_axes(model_or_gear_pair, load, torque,
                                               parameter, bounds)
    w_lo, w_hi = check.omega_interval(omega)
    probes = check.count("probes", probes, 1, 50)
    regions = check.count("regions", regions, 0, 1000)
    check.flag("progress", progress)
    check.flag("subharmonics", subharmonics)
    max_amplitude = check.real("max_amplitude", max_amplitude, 0.0, None, lo_open=True)
    check_client(client)
    if probes == 1:
        values = np.array([0.5 * (lo + hi)])
    else:
        values = np.geomspace(lo, hi, probes) if lo > 0 else np.linspace(lo, hi, probes)
    probed = run_chunks(_probe, values, model, parameter, (w_lo, w_hi), settings,
                        subharmonics, max_amplitude, client=client, progress=progress,
                        desc="probe responses")
    curves, notes = _boundaries(values, probed, (model, parameter, (w_lo, w_hi), (lo, hi),
                                                 settings), client)
    rows = []
    if regions:
        grid = (np.geomspace(lo, hi, regions) if lo > 0 and regions > 1
                else np.linspace(lo, hi, regions))
        rows = run_chunks(_impact_row, grid, model, parameter, (w_lo, w_hi), settings,
                          max_amplitude, client=client, progress=progress,
                          desc="impact regions")
    unbounded = [(value, *_unbounded_row(model, parameter, value, (w_lo, w_hi), br, subs))
                  for value, (br, subs) in zip(values, probed)]
    if not curves:
        seen = sorted({str(r) for br, _ in probed for r in np.atleast_1d(br.regime)})
        notes.append(f"empty map: the {len(values)} probe responses over {parameter} "
                     f"{lo:.6g}–{hi:.6g} show no fold, period doubling or grazing in Ω "
                     f"{w_lo:g}–{w_hi:g}, so no boundary was traced (regimes seen: "
                     f"{', '.join(seen) or 'none'}); widen the ranges to find one")
    return OperatingMap(model=model, omega=(w_lo, w_hi), bounds=(lo, hi), curves=curves,
                        regimes=rows, unbounded=unbounded,
                        probes=[br for br, _ in probed],
                        subharmonic_branches=[b2 for _, subs in probed for b2 in subs],
                        gear_pair=gp, parameter=parameter, notes=notes)
