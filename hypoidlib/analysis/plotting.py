"""Matplotlib figures: branches (stable solid, unstable dashed, folds ○, period doublings □,
grazing points △ and resonance peaks ☆ marked), sweeps, excitations and multipliers."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_branch", "plot_sweep", "plot_multipliers", "plot_excitation",
           "plot_regime_map", "axis_values", "special_point_legend", "SPECIAL_MARKERS",
           "REGIME_COLOURS"]

XLABEL = {"omega": "frequency ratio Ω = ω_mesh/ω_n [-]", "load": "mean load F [-]",
           "rpm": "pinion speed [rpm]", "hz": "mesh frequency [Hz]"}
_YLABEL = {"u_max": "max u [-]", "u_min": "min u [-]",
           "half_peak_to_peak": "half peak-to-peak DTE (u_max − u_min)/2 [-]",
           "peak_to_peak": "peak-to-peak DTE (u_max − u_min) [-]",
           "dte_pp_um": "peak-to-peak DTE [µm]", "force_max_n": "max dynamic mesh force [N]",
           "mesh_force_max": "max dynamic mesh force / (k_mean b) [-]"}


SPECIAL_MARKERS = {"fold": "o", "period-doubling": "s", "grazing": "^", "peak": "*",
                   "neimark-sacker": "D"}
SPECIAL_SIZES = {"fold": 7, "period-doubling": 7, "grazing": 6, "peak": 9,
                 "neimark-sacker": 7}


def special_point_legend(ax, kinds=None, **kw):
    """Legend entries (proxy artists) for the special-point markers and line styles."""
    from matplotlib.lines import Line2D
    kinds = kinds or list(SPECIAL_MARKERS)
    handles = [Line2D([], [], color="0.3", ls="-", label="stable"),
               Line2D([], [], color="0.3", ls="--", label="unstable")]
    handles += [Line2D([], [], ls="none", marker=SPECIAL_MARKERS[k], mfc="none", mec="k",
                       ms=SPECIAL_SIZES[k], label=k) for k in kinds]
    return handles


def axis_values(values_omega, x, gear_pair=None, values_load=None):
    """Convert Ω (or F) values to the requested axis quantity."""
    if x == "omega":
        return np.asarray(values_omega)
    if x == "load":
        return np.asarray(values_load)
    if gear_pair is None:
        raise ValueError(f"x = {x!r} needs a gear_pair for the unit conversion")
    if x == "rpm":
        return gear_pair.pinion_rpm(values_omega)
    if x == "hz":
        return gear_pair.mesh_hz(values_omega)
    raise ValueError(f"x must be 'omega', 'load', 'rpm' or 'hz', got {x!r}")


def bounded_top(diagram, values):
    """The largest ``values(branch)`` over the stable points of the branches of ``diagram``
    that stay bounded, or None: an axis top above which only the branches that grow
    without bound run (towards their asymptotes)."""
    tops = [np.asarray(values(b))[b.stable].max() for b in diagram.branches
            if b.stable.any() and not b.unbounded]
    return max(tops) if tops else None


def bounded_envelope_top(envelope, diagram, quantity):
    """The largest envelope ``quantity`` where the response is bounded and no branch of
    ``diagram`` that grows without bound gives it (0.0 if there is none)."""
    running_off = {f"branch {k} (period {b.period})" for k, b in enumerate(diagram.branches)
                   if b.unbounded}
    kept = np.array([src not in running_off for src in envelope.source], dtype=bool)
    values = getattr(envelope, quantity)[kept & ~envelope.unbounded]
    return np.nanmax(values) if np.isfinite(values).any() else 0.0


def quantity_of(obj, quantity, gear_pair):
    """``quantity`` of a branch or sweep (per point) or of one orbit (a special point, a
    non-periodic attractor): the (half) peak-to-peak DTE from the u extremes, in µm or the
    mesh force in N with a gear pair, or an array attribute."""
    if quantity == "peak_to_peak":
        return np.asarray(obj.u_max) - np.asarray(obj.u_min)
    if quantity == "half_peak_to_peak":
        return 0.5 * (np.asarray(obj.u_max) - np.asarray(obj.u_min))
    if quantity == "dte_pp_um":
        if gear_pair is None:
            raise ValueError("quantity 'dte_pp_um' needs a gear_pair")
        return gear_pair.dte_um(np.asarray(obj.u_max) - np.asarray(obj.u_min))
    if quantity in ("mesh_force_max", "force_max_n"):
        if quantity == "force_max_n" and gear_pair is None:
            raise ValueError("quantity 'force_max_n' needs a gear_pair")
        if not hasattr(obj, "mesh_force_extremes"):
            raise ValueError(f"quantity {quantity!r} is available for branches only")
        if obj.mesh_force is None:  # plotting only draws: the caller asks for the compute
            raise ValueError(f"quantity {quantity!r}: call branch.mesh_force_extremes() "
                             "first (it integrates every orbit of the branch once)")
        w = obj.mesh_force[:, 0]
        return w if quantity == "mesh_force_max" else gear_pair.force_scale * w
    v = getattr(obj, quantity, None) if isinstance(quantity, str) else None
    if v is None or callable(v) or isinstance(v, str):
        raise ValueError("quantity must be 'u_max', 'u_min', 'half_peak_to_peak', "
                         "'peak_to_peak', 'dte_pp_um', 'mesh_force_max', 'force_max_n' or "
                         f"another per-point array of the {type(obj).__name__}, got "
                         f"{quantity!r}")
    return np.asarray(v)


def _next_colour(ax):
    """The next colour of the property cycle for a curve of this library on ``ax`` (one per
    branch or sweep, however many line pieces and markers each draws)."""
    n = getattr(ax, "_hypoidlib_curves", 0)
    ax._hypoidlib_curves = n + 1
    return f"C{n % 10}"


def axes_or_new(ax):
    if ax is None:
        import matplotlib.pyplot as plt
        _, ax = plt.subplots(figsize=(7, 4))
    return ax


def plot_branch(branch, ax=None, quantity="u_max", x="omega", gear_pair=None, label=None,
                color=None, mark_special=True):
    ax = axes_or_new(ax)
    X = axis_values(branch.omega, x, gear_pair, branch.load)
    Y = quantity_of(branch, quantity, gear_pair)
    st = branch.stable
    color = color or _next_colour(ax)
    # split into runs of equal stability (each run overlaps its neighbour by one point)
    # and into separately traced segments (no line between them)
    seg = np.asarray(branch.segment)
    edges = np.flatnonzero(np.diff(st.astype(int)) != 0) + 1
    cuts = set(np.flatnonzero(np.diff(seg) != 0) + 1)
    bounds = sorted(set([0, *edges, *cuts, len(st)]))
    first = True
    for a, b in zip(bounds[:-1], bounds[1:]):
        sl = slice(a if (a in cuts or a == 0) else a - 1, b)
        ax.plot(X[sl], Y[sl], "-" if st[a] else "--", color=color, lw=1.6 if st[a] else 1.1,
                label=(label if first else None))
        first = False
    if mark_special:
        for p in branch.special_points:
            if quantity in ("force_max_n", "mesh_force_max"):
                continue
            px = axis_values(np.array([p.omega]), x, gear_pair, np.array([p.load]))[0]
            py = quantity_of(p, quantity, gear_pair)
            ax.plot(px, py, SPECIAL_MARKERS.get(p.kind, "d"), mfc="none", mec="k",
                    ms=SPECIAL_SIZES.get(p.kind, 7), zorder=5)
    ax.set_xlabel(XLABEL.get(x, x))
    ax.set_ylabel(_YLABEL.get(quantity, quantity))
    return ax


def plot_sweep(sw, ax=None, quantity="u_max", x="omega", gear_pair=None, label=None,
               **kw):
    """Swept time integration: markers, ▲ for an up-sweep, ▼ for a down-sweep."""
    ax = axes_or_new(ax)
    X = axis_values(sw.omega, x, gear_pair)
    Y = quantity_of(sw, quantity, gear_pair)
    marker = "^" if sw.direction == "up" else "v"
    ax.plot(X, Y, marker, ms=3.5, ls="none", label=label or f"sweep {sw.direction}", **kw)
    ax.set_xlabel(XLABEL.get(x, x))
    ax.set_ylabel(_YLABEL.get(quantity, quantity))
    return ax


REGIME_COLOURS = ("#ffffff", "#e0f2d8", "#f6d3cf", "#e6e6e6", "#8c2d2d")
# RegimeMap codes 0–4: no impact, single-sided, double-sided, floating, unbounded


def plot_regime_map(rm, ax=None, x="omega", gear_pair=None, y=None, not_period_1=True,
                    legend=True, zorder=0):
    """A ``RegimeMap`` as coloured cells (``REGIME_COLOURS`` by code) over Ω (or rpm with
    a gear pair) and the load (or ``y``: the load in other units, e.g. N·m), with × where
    the run-up is bounded but not period 1 and legend entries for the codes present."""
    from matplotlib.colors import ListedColormap
    ax = axes_or_new(ax)
    X = axis_values(rm.omega, x, gear_pair)
    Y = rm.load if y is None else np.asarray(y)
    ax.pcolormesh(X, Y, rm.code, cmap=ListedColormap(REGIME_COLOURS), vmin=-0.5, vmax=4.5,
                  shading="nearest", zorder=zorder)
    if not_period_1:
        YY, XX = np.meshgrid(Y, X, indexing="ij")
        sub = (rm.period != 1) & (rm.code != 4)
        ax.plot(XX[sub], YY[sub], "x", color="k", ms=2.5, zorder=zorder + 1,
                label="run-up bounded, not period 1")
    if legend:
        names = {0: "no impact", 1: "single-sided (teeth separate)",
                 2: "double-sided (back-flank impacts)", 3: "floating",
                 4: "unbounded (the run-up grows without bound)"}
        for code in sorted(set(np.unique(rm.code)) - {0}):
            ax.fill([], [], facecolor=REGIME_COLOURS[code], edgecolor="0.5",
                    label=names[int(code)])
    ax.set_xlabel(XLABEL.get(x, x))
    return ax


def plot_multipliers(multipliers, ax=None, radius=None, marker="x", **kw):
    """Floquet multipliers in the complex plane (``marker``) with the unit circle, drawn
    once per axes (and, if given, the circle of radius exp(−ζ nT) on which complex pairs
    must lie)."""
    ax = axes_or_new(ax)
    th = np.linspace(0, 2 * np.pi, 400)
    if not getattr(ax, "_hypoidlib_unit_circle", False):
        ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8, label="unit circle")
        ax._hypoidlib_unit_circle = True
    if radius is not None:
        ax.plot(radius * np.cos(th), radius * np.sin(th), "k:", lw=0.8,
                label="|μ| = exp(−ζnT)")
    mu = np.asarray(multipliers).reshape(-1)
    ax.plot(mu.real, mu.imag, marker, ms=8, ls="none", **kw)
    ax.set_aspect("equal")
    ax.set_xlabel("Re μ")
    ax.set_ylabel("Im μ")
    return ax


def plot_excitation(model, omega=1.0, periods=2, axes=None, gear_pair=None):
    """k(τ), e(τ) and −e''(τ) over ``periods`` mesh periods at Ω = ``omega``.  With the
    ``gear_pair`` of ``model``, in its units: mesh stiffness [N/µm], static TE [µm] and
    the TE force −m_eq ë [N] (it grows as the speed squared) against mesh cycles, with the
    time [ms] on top and the pinion speed in the title."""
    import matplotlib.pyplot as plt

    from ..model import validation as check
    check.model(model)
    check.gear_pair(gear_pair, model)
    omega = check.omega(omega)
    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    tau = np.linspace(0, periods * 2 * np.pi / omega, 400)
    th = omega * tau / (2 * np.pi)
    curves = (model.stiffness_at(tau, omega), model.te_at(tau, omega),
              model.te_force_at(tau, omega))
    if gear_pair is None:
        scales = (1.0, 1.0, 1.0)
        labels = ("k(τ)/k_mean [-]", "e(τ)/b [-]", "−e''(τ) [-]")
    else:
        gp = gear_pair
        scales = (gp.mesh_stiffness * 1e-6, gp.half_backlash * 1e6, gp.force_scale)
        labels = ("mesh stiffness k(t) [N/µm]", "static TE e(t) [µm]",
                  "TE force −m_eq ë(t) [N]")
        hz = float(gp.mesh_hz(omega))
        axes[0].set_title(f"excitation at {float(gp.pinion_rpm(omega)):.0f} rpm pinion "
                          f"speed (Ω = {omega:g}, mesh frequency {hz:.0f} Hz)", fontsize=9)
        if not getattr(axes[0], "_hypoidlib_time_axis", False):
            ms = axes[0].secondary_xaxis("top", functions=(lambda c: c / hz * 1e3,
                                                           lambda t: t * hz * 1e-3))
            ms.set_xlabel("time [ms]")
            axes[0]._hypoidlib_time_axis = True
    for ax, y, scale, label in zip(axes, curves, scales, labels):
        ax.plot(th, scale * y)
        ax.set_ylabel(label)
    axes[2].set_xlabel("mesh cycles Ωτ/2π [-]")
    return axes


def hatch_unbounded(ax, intervals, asymptotes, x="omega", gear_pair=None):
    """Hatch the Ω ``intervals`` where the response is unbounded (labelled once) and draw
    the ``asymptotes`` Ω* of diverging branches (dotted verticals)."""
    from .unbounded import UNBOUNDED_LABEL
    for k, (lo, hi) in enumerate(intervals):
        a, b = axis_values(np.array([lo, hi]), x, gear_pair)
        ax.axvspan(a, b, facecolor="none", edgecolor="firebrick", hatch="///", lw=0,
                   alpha=0.6, label=UNBOUNDED_LABEL if k == 0 else None, zorder=0)
    for k, w in enumerate(asymptotes):
        ax.axvline(float(axis_values(np.array([w]), x, gear_pair)[0]), color="firebrick",
                   ls=":", lw=1.2, label="asymptote Ω* of a diverging branch" if k == 0
                   else None)
    return ax
