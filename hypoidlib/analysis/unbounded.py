"""Unbounded response: the parametric instability of the engaged mesh (notebook 05 §7).

For |u| ≫ 1 the dead zone (half-width 1) is negligible and the model tends to its
homogeneous limit, the mesh engaged on one flank or the other with no excitation but the
stiffness variation:

    u'' + 2ζu' + k(τ) g(u) = 0,    g(u) = u (u > 0),  κ_c u (u < 0),
    k(τ) = 1 + Σ_r α_r cos(rΩτ + φ_r).

Its period map Φ is positively homogeneous, Φ(c x) = c Φ(x) for c > 0, so it acts on
directions: a direction x̂ with Φ^q(x̂) = λ x̂, λ > 0, grows by the factor λ^(1/q) per
excitation period.  The growth factor ρ(Ω) is the largest such factor (q = 1, 2: for a
single degree of freedom the locked directions of the principal and higher tongues turn
by a multiple of half a turn per period); without a locked direction it is e^(−ζT), the
mean growth that the area contraction det DΦ = e^(−2ζT) leaves to a turning direction.  Where ρ > 1 the limit is unstable and a response large
enough grows without bound: the *unbounded band*.  For κ_c = 1 the limit is Hill's
equation, Φ its monodromy and ρ its largest |μ|: the band is the set of Hill tongues (for
the seed pair 1.883144 < Ω < 2.106392).  Branches of periodic orbits whose amplitude grows
without bound tend to an edge of the band (their asymptote Ω*: there the limit has a
neutral periodic direction).  docs/validation.md §6.12 gives the checks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..engine._runtime import parallel
from ..model import validation as check
from ..engine.integrator import period_maps_kernel, kernel_params, period_map, steps_for
from ..model.mesh import GearPair, Model

__all__ = ["UnboundedBand", "LimitGrowth", "unbounded_band", "limit_growth",
           "limit_model", "escape_threshold", "runs_escape", "UNBOUNDED_LABEL"]

UNBOUNDED_LABEL = "unbounded: parametric instability of the engaged mesh"
SCALE = 1e12        # |state| at which the dead zone of half-width 1 is negligible (1e-12)
DIRECTIONS = 48     # directions sampled to find the locked ones (κ_c ≠ 1)
SCAN_DIRECTIONS = 16  # … in the scan of a tongue window (the edges and peaks use DIRECTIONS)
TONGUES = 8         # tongues searched per stiffness harmonic: Ω ≈ 2ω_b/(j r), j ≤ 8
WINDOW_POINTS = 121  # growth factors sampled in the principal tongue's window (j = 1; 121/j)
EDGE_XTOL = 1e-12   # brentq tolerance on an edge Ω
ESCAPE = 1e3        # a run beyond ESCAPE·(1 + F) (|u| or |u'|) has escaped: it grows without bound


def escape_threshold(model) -> float:
    """|u| (or |u'|) beyond which a run of ``model`` is taken to grow without bound:
    ``ESCAPE`` static deflections 1 + F (inside the unbounded band such a run keeps
    growing at the band's rate; outside it no bounded attractor is that large unless the
    excitation is)."""
    return ESCAPE * (1.0 + model.load)


def limit_model(model) -> Model:
    """The homogeneous limit of ``model``: the same damping, stiffness variation and
    coast ratio, without mean load, TE and external force (they vanish against a large
    response)."""
    if isinstance(model, GearPair):
        model = model.model()
    check.model(model)
    return Model(zeta=model.zeta, load=0.0, stiffness=model.stiffness,
                 stiffness_phase=model.stiffness_phase, coast_ratio=model.coast_ratio)


ESCAPE_PERIODS = 5000  # most periods a run inside the band is continued to see it escape
ESCAPE_CHUNK = 200     # periods per batch of that continuation


def runs_escape(model, omegas, states):
    """Which runs of ``model`` from ``states`` (n, 2) at phase 0 at Ω = ``omegas`` grow
    without bound: outside the unbounded band none; inside it each run is continued (in
    parallel batches of ``ESCAPE_CHUNK`` periods) for the periods it needs to grow from
    its size to 10 ``escape_threshold`` at the band's rate ρ (at most ``ESCAPE_PERIODS``)
    and escapes when it passes the threshold."""
    from ..engine.integrator import flow_many
    om = np.asarray(omegas, dtype=float)
    states = np.asarray(states, dtype=float).reshape(len(om), 2)
    out = np.zeros(len(om), dtype=bool)
    if len(om) == 0:
        return out
    band = unbounded_band(model)
    inside = band.contains(om)
    limit = escape_threshold(model)
    out |= inside & (np.abs(states).max(axis=1) > limit)
    todo = np.flatnonzero(inside & ~out)
    if todo.size == 0:
        return out
    rho = np.array([band.growth(w) for w in om[todo]])
    size = np.maximum(1.0 + model.load, np.abs(states[todo]).max(axis=1))
    n = int(min(ESCAPE_PERIODS, np.max(np.ceil(np.log(10 * limit / size) /
                                               np.log(np.maximum(rho, 1.0 + 1e-6))))))
    s = states.copy()
    done = 0
    while done < n and todo.size:
        k = min(ESCAPE_CHUNK, n - done)
        ends, _, poinc = flow_many(model, om[todo], s[todo], periods=k)
        big = np.abs(poinc).max(axis=(1, 2)) > limit
        out[todo[big]] = True
        s[todo] = ends
        todo = todo[~big]
        done += k
    return out


@dataclass(frozen=True)
class LimitGrowth:
    """The growth of the homogeneous limit at one Ω: ``factor`` ρ per excitation period,
    ``locked`` q (1: a direction fixed by Φ; 2: fixed by Φ² and reversed by Φ, the
    period-2 growth of the principal tongue; 0: no locked direction, ρ is the mean growth),
    ``direction`` the unit (u, u') that grows fastest."""

    omega: float
    factor: float
    locked: int
    direction: tuple

    @property
    def rate(self) -> float:
        """ln ρ per unit τ (ρ per period T = 2π/Ω)."""
        return math.log(self.factor) * self.omega / (2 * math.pi)


def _period_maps(lm, omegas, directions, periods):
    """(Φ^periods(x̂), its Jacobian M) of each unit direction x̂ (rows) at its Ω
    (``omegas``, one per row), integrated at |x| = SCALE in one parallel kernel call."""
    n = len(directions)
    end, mono, _, _ = parallel(period_maps_kernel, np.asarray(omegas, dtype=float),
                               np.zeros(n), np.ascontiguousarray(SCALE * directions),
                               int(periods),
                               np.array([steps_for(lm, w) for w in omegas], dtype=np.int64),
                               lm.harmonic_table(), kernel_params(lm, 1.0))
    return end / SCALE, mono


def _maps(lm, omega, directions, periods):
    """Φ^periods(x̂) of each unit direction x̂ (rows) at Ω = ``omega``."""
    return _period_maps(lm, np.full(len(directions), float(omega)), directions, periods)[0]


def _one(lm, omega, x, periods):
    """(Φ^periods(x̂), its Jacobian M) of one unit direction x̂."""
    pm = period_map(lm, kernel_params(lm, omega), SCALE * np.asarray(x, float), periods,
                    steps_for(lm, omega))
    return pm.state / SCALE, pm.monodromy


def _unit(theta):
    return np.array([math.cos(theta), math.sin(theta)])


def _cross(a, b):
    return float(a[0] * b[1] - a[1] * b[0])


def _hill_growth(omega, M) -> LimitGrowth:
    """The growth of a linear limit (κ_c = 1) from its monodromy M at Ω: ρ = max |μ|."""
    mu, vec = np.linalg.eig(M)
    i = int(np.argmax(np.abs(mu)))
    real = abs(mu[i].imag) <= 1e-12 * max(1.0, abs(mu[i]))
    locked = (1 if mu[i].real > 0 else 2) if real else 0
    v = np.real(vec[:, i]) if real else np.array([1.0, 0.0])
    return LimitGrowth(float(omega), float(abs(mu[i])), locked, tuple(v / np.linalg.norm(v)))


def _scan_growth(lm, grid) -> np.ndarray:
    """ln ρ at each Ω of ``grid`` (``_log_growth`` with SCAN_DIRECTIONS); for a linear
    limit the monodromies of the whole grid in one parallel kernel call (the same kernel
    and numbers as one at a time)."""
    if lm.coast_ratio != 1.0:
        return np.array([_log_growth(lm, w, SCAN_DIRECTIONS) for w in grid])
    _, mono = _period_maps(lm, grid, np.tile([1.0, 0.0], (len(grid), 1)), 1)
    return np.array([math.log(_hill_growth(w, M).factor) for w, M in zip(grid, mono)])


@lru_cache(maxsize=4096)
def _growth_cached(lm, omega, directions=DIRECTIONS) -> LimitGrowth:
    if lm.coast_ratio == 1.0:
        # linear: Φ is the monodromy of Hill's equation, ρ its largest |μ|
        return _hill_growth(omega, _one(lm, omega, (1.0, 0.0), 1)[1])
    thetas = 2 * math.pi * np.arange(directions) / directions
    X = np.column_stack([np.cos(thetas), np.sin(thetas)])
    best = None
    Y = X
    for q in (1, 2):
        Y = _maps(lm, omega, Y / np.linalg.norm(Y, axis=1)[:, None], 1) * \
            np.linalg.norm(Y, axis=1)[:, None]  # Φ^q(x̂) = Φ(Φ^(q−1)(x̂)), Φ homogeneous
        c = X[:, 0] * Y[:, 1] - X[:, 1] * Y[:, 0]
        d = np.einsum("ij,ij->i", X, Y)
        for j in range(directions):
            k = (j + 1) % directions
            if not (c[j] == 0 or c[j] * c[k] < 0) or d[j] <= 0 or d[k] <= 0:
                continue
            step = 2 * math.pi / directions
            t = thetas[j] + step * c[j] / (c[j] - c[k])
            x, lam = _fixed_direction(lm, omega, q, t, thetas[j], thetas[j] + step, c[j])
            if lam > 0:
                g = lam ** (1.0 / q)
                if best is None or g > best.factor:
                    best = LimitGrowth(float(omega), g, q, tuple(x))
    if best is not None:
        return best
    # No locked direction (q ≤ 2): the direction map turns without a fixed point.  Its
    # Jacobian in polar form is det DΦ = R(θ)² Θ'(θ) = e^(−2ζT) (tr J = −2ζ) and ⟨ln Θ'⟩ = 0
    # along a direction that is not locked, so the mean growth is exactly e^(−ζT).
    return LimitGrowth(float(omega), math.exp(-lm.zeta * 2 * math.pi / omega), 0,
                       (1.0, 0.0))


def _fixed_direction(lm, omega, q, t, a, b, ca):
    """(x̂, λ) with Φ^q(x̂) = λ x̂, x̂ = (cos θ, sin θ), θ in the bracket (a, b) that holds a
    sign change of c(θ) = x̂ × Φ^q(x̂) (``ca`` = c(a)): Newton on c with c' = x̂' × y + x̂ × M x̂' (M the
    monodromy at x̂), kept in the bracket (bisection where a step leaves it)."""
    for _ in range(60):
        x = _unit(t)
        y, M = _one(lm, omega, x, q)
        c = _cross(x, y)
        xp = np.array([-x[1], x[0]])
        dc = _cross(xp, y) + _cross(x, M @ xp)
        if c == 0.0:
            break
        if (c > 0) == (ca > 0):
            a, ca = t, c
        else:
            b = t
        tn = t - c / dc if dc != 0.0 else 0.5 * (a + b)
        if not a < tn < b:
            tn = 0.5 * (a + b)
        if abs(tn - t) <= 1e-15 * max(1.0, abs(t)):
            t = tn
            break
        t = tn
    x = _unit(t)
    return x, float(np.dot(x, _one(lm, omega, x, q)[0]))


def limit_growth(model, omega) -> LimitGrowth:
    """Growth factor ρ per period of the homogeneous limit of ``model`` at ``omega``
    (see the module docstring): ρ > 1 inside the unbounded band."""
    return _growth_cached(limit_model(model), check.omega(omega))


@dataclass(frozen=True)
class UnboundedBand:
    """Ω intervals where the homogeneous limit is unstable (ρ > 1): there a response
    large enough grows without bound.  ``intervals``: tuple of (lo, hi), edges located to
    1e-12 in Ω (their accuracy is that of the period map, about 1e-10); ``peak_growth``:
    the largest ρ per period in each interval and ``peak_omega`` where; ``locked``: 1 or 2
    (the growing direction is fixed by Φ, or by Φ² with a half turn per period: period-2
    growth).  Empty when the stiffness does not vary (no parametric excitation)."""

    model: Model
    intervals: tuple
    peak_growth: tuple
    peak_omega: tuple
    locked: tuple
    omega_range: tuple

    def __len__(self):
        return len(self.intervals)

    def __iter__(self):
        return iter(self.intervals)

    def __bool__(self):
        return bool(self.intervals)

    @property
    def edges(self) -> np.ndarray:
        """Every interval end, sorted."""
        return np.array(sorted(w for iv in self.intervals for w in iv))

    def contains(self, omega):
        """True where Ω lies inside the band (edges excluded: ρ = 1 there)."""
        w = np.asarray(omega, dtype=float)
        out = np.zeros(w.shape, dtype=bool)
        for lo, hi in self.intervals:
            out |= (w > lo) & (w < hi)
        return out

    def nearest_edge(self, omega) -> float | None:
        """The band edge nearest to ``omega`` (None for an empty band)."""
        e = self.edges
        return None if e.size == 0 else float(e[np.argmin(np.abs(e - omega))])

    def growth(self, omega) -> float:
        """ρ at ``omega`` (computed): of the homogeneous limit, or for a system the largest
        |μ| of its engaged monodromy."""
        if hasattr(self.model, "engaged_monodromy"):
            return float(np.max(np.abs(np.linalg.eigvals(
                self.model.engaged_monodromy(check.omega(omega))))))
        return limit_growth(self.model, omega).factor

    def in_rpm(self, gear_pair) -> list:
        """The intervals in pinion rpm."""
        return [tuple(float(r) for r in gear_pair.pinion_rpm(np.array(iv)))
                for iv in self.intervals]

    def summary(self, gear_pair=None) -> str:
        if not self.intervals:
            return (f"unbounded band: none in Ω {self.omega_range[0]:g}–"
                    f"{self.omega_range[1]:g} (the engaged mesh is stable there)")
        lines = [f"unbounded band ({UNBOUNDED_LABEL}):"]
        for k, (lo, hi) in enumerate(self.intervals):
            row = (f"  Ω {lo:.6f}–{hi:.6f}, growth up to ×{self.peak_growth[k]:.4f} per "
                   f"period at Ω {self.peak_omega[k]:.4f} "
                   f"({_GROWTH_KIND[self.locked[k]]})")
            if gear_pair is not None:
                r0, r1 = self.in_rpm(gear_pair)[k]
                row += f"; {r0:.0f}–{r1:.0f} rpm"
            lines.append(row)
        return "\n".join(lines)

    def __repr__(self):
        kc = getattr(self.model, "coast_ratio", None)
        kc = self.model.response_mesh.coast_ratio if kc is None else kc
        return (f"UnboundedBand({[(round(a, 6), round(b, 6)) for a, b in self.intervals]}, "
                f"κ_c = {kc:g})")


# what grows in a tongue, by ``locked``: a fixed direction, a reversed one, or a turning one
_GROWTH_KIND = {1: "period-1 growth", 2: "period-2 growth",
                0: "a complex pair: growth that turns (quasi-periodic)"}


def _bilinear_frequency(kc):
    """Natural frequency of the unforced bilinear oscillator (drive stiffness 1, coast κ_c):
    half a period on each flank, ω_b = 2√κ_c/(1 + √κ_c)."""
    s = math.sqrt(kc)
    return 2 * s / (1 + s)


def _log_growth(lm, omega, directions=DIRECTIONS):
    return math.log(_growth_cached(lm, float(omega), directions).factor)


def _windows(lm, lo, hi):
    """(a, b, j): Ω windows around the tongue centres 2ω_b/(j r) (harmonic r of the
    stiffness), overlapping ones merged (j the lowest tongue order in the window)."""
    wb = _bilinear_frequency(lm.coast_ratio)
    amp = sum(abs(a) for a in lm.stiffness)
    out = []
    for r, a in enumerate(lm.stiffness, start=1):
        if a == 0:
            continue
        for j in range(1, TONGUES + 1):
            c = 2 * wb / (j * r)
            w = max(0.05, 0.6 * amp) / j
            a0, b0 = max(lo, c * (1 - w)), min(hi, c * (1 + w))
            if a0 < b0:
                out.append((a0, b0, j))
    merged = []
    for a, b, j in sorted(out):
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(b, merged[-1][1]), min(j, merged[-1][2]))
        else:
            merged.append((a, b, j))
    return merged


@lru_cache(maxsize=256)
def _band(lm, lo, hi) -> UnboundedBand:
    intervals, peaks, where, locks = [], [], [], []
    for a, b, j in _windows(lm, lo, hi):
        grid = np.linspace(a, b, max(41, WINDOW_POINTS // j))
        g = _scan_growth(lm, grid)
        if not np.any(g > 0):
            # a thin tongue between two samples: refine the largest growth
            i = int(np.argmax(g))
            if g[i] < -0.05:
                continue
            res = minimize_scalar(lambda w: -_log_growth(lm, w),
                                  bounds=(grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]),
                                  method="bounded", options=dict(xatol=1e-10))
            if -res.fun <= 0:
                continue
            grid = np.sort(np.append(grid, res.x))
            g = _scan_growth(lm, grid)
        inside = g > 0
        i = 0
        while i < len(grid):
            if not inside[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(grid) and inside[j + 1]:
                j += 1
            left = grid[i] if i == 0 else brentq(lambda w: _log_growth(lm, w), grid[i - 1],
                                                  grid[i], xtol=EDGE_XTOL)
            right = grid[j] if j == len(grid) - 1 else brentq(
                lambda w: _log_growth(lm, w), grid[j], grid[j + 1], xtol=EDGE_XTOL)
            k = i + int(np.argmax(g[i:j + 1]))
            best = _growth_cached(lm, float(grid[k]))
            intervals.append((float(left), float(right)))
            peaks.append(best.factor)
            where.append(float(grid[k]))
            locks.append(best.locked)
            i = j + 1
    return UnboundedBand(model=lm, intervals=tuple(intervals), peak_growth=tuple(peaks),
                         peak_omega=tuple(where), locked=tuple(locks), omega_range=(lo, hi))


def unbounded_band(model, omega=(check.OMEGA_MIN, check.OMEGA_MAX)) -> UnboundedBand:
    """The Ω intervals inside ``omega`` where the homogeneous limit of ``model`` (or of a
    GearPair's model) is unstable: there a response large enough grows without bound
    (parametric instability of the engaged mesh; see the module docstring).  The tongues
    are searched around Ω = 2ω_b/(j r), ω_b = 2√κ_c/(1 + √κ_c), j ≤ 8, for each stiffness
    harmonic r; edges are located by root finding on ln ρ.  Computed once per limit model
    over the whole Ω domain and clipped to ``omega`` (so the edges do not depend on the
    range asked for).  A system of several meshes (``model.meshes``, e.g.
    ``UncoupledMeshes``) grows without bound where any of them does: its band is the union
    of theirs."""
    meshes = getattr(model, "meshes", None)
    if meshes is not None:
        return _union([unbounded_band(m, omega) for m in meshes])
    if hasattr(model, "engaged_monodromy"):
        return _system_band(model, omega)
    lm = limit_model(model)
    lo, hi = check.omega_interval(omega)
    full = _band(lm, check.OMEGA_MIN, check.OMEGA_MAX)
    keep = [k for k, (a, b) in enumerate(full.intervals) if b > lo and a < hi]
    return UnboundedBand(model=lm,
                         intervals=tuple((max(full.intervals[k][0], lo),
                                          min(full.intervals[k][1], hi)) for k in keep),
                         peak_growth=tuple(full.peak_growth[k] for k in keep),
                         peak_omega=tuple(full.peak_omega[k] for k in keep),
                         locked=tuple(full.locked[k] for k in keep),
                         omega_range=(float(lo), float(hi)))


def _union(bands) -> UnboundedBand:
    """The union of ``bands`` (of one Ω range): overlapping intervals joined, each with
    the largest growth of the intervals it joins (and its Ω and locking); ``model`` the
    first band's."""
    parts = sorted((iv, g, w, k) for b in bands
                   for iv, g, w, k in zip(b.intervals, b.peak_growth, b.peak_omega, b.locked))
    joined = []
    for (lo, hi), g, w, k in parts:
        if joined and lo <= joined[-1][0][1]:
            (a, b_), g0, w0, k0 = joined[-1]
            joined[-1] = ((a, max(b_, hi)),) + ((g, w, k) if g > g0 else (g0, w0, k0))
        else:
            joined.append(((lo, hi), g, w, k))
    return UnboundedBand(model=bands[0].model, intervals=tuple(j[0] for j in joined),
                         peak_growth=tuple(j[1] for j in joined),
                         peak_omega=tuple(j[2] for j in joined),
                         locked=tuple(j[3] for j in joined),
                         omega_range=bands[0].omega_range)


SYSTEM_GRID = 0.002  # Ω lattice of the scan for a system's tongues (a multiple of it: fixed)


def _system_band(model, omega) -> UnboundedBand:
    """The band of a system of several degrees of freedom (``SystemModel``) with κ_c = 1:
    where its engaged homogeneous system (``engaged_monodromy``: its limit for responses
    large against the backlash) has a multiplier outside the unit circle.  ln ρ(Ω) is
    scanned on the lattice of ``SYSTEM_GRID`` (parametric and combination tongues alike);
    each sign change, and each local maximum of the scan within 0.05 of 0 (a tongue
    narrower than the lattice), is resolved: the maximum by bounded Brent, the edges by
    Brent's root finder to 1e-12 in Ω.  ``locked`` is 1 or 2 for a real multiplier
    (+ or −) and 0 for a complex pair (the growth turns: a torus-like escape)."""
    law = model.system.meshes[0].contact
    if law.kind != "linear":
        raise ValueError(f"contact law {law.kind}: the unbounded band of a system is computed "
                         "for the linear contact law only (its large-response limit is the "
                         "engaged linear system); with a hardening law the limit depends on "
                         "the amplitude: follow the branches instead")
    if model.response_mesh.coast_ratio != 1.0:
        raise ValueError(f"coast_ratio = {model.response_mesh.coast_ratio:g}: the unbounded "
                         "band of a system is computed for κ_c = 1 only (then the limit of "
                         "a large response is the engaged linear system; with κ_c ≠ 1 it is "
                         "bilinear, not yet built)")
    lo, hi = check.omega_interval(omega)
    return _system_tongues(model, lo, hi)


@lru_cache(maxsize=64)
def _system_tongues(model, lo, hi) -> UnboundedBand:
    """``_system_band`` over [lo, hi], once per model and range (a diagram's summary, rows
    and export each ask for the band)."""

    def growth(w):
        return float(np.log(np.max(np.abs(np.linalg.eigvals(model.engaged_monodromy(w))))))

    grid = np.arange(math.floor(lo / SYSTEM_GRID), math.ceil(hi / SYSTEM_GRID) + 1) \
        * SYSTEM_GRID
    grid = grid[(grid >= check.OMEGA_MIN)]
    g = np.array([growth(w) for w in grid])
    tongues = []
    for i in range(1, len(grid) - 1):  # local maxima: the tongues' crowns
        if g[i] >= g[i - 1] and g[i] >= g[i + 1] and g[i] > -0.05:
            res = minimize_scalar(lambda w: -growth(w), bounds=(grid[i - 1], grid[i + 1]),
                                  method="bounded", options=dict(xatol=1e-10))
            if -res.fun > 0:
                tongues.append((float(res.x), float(-res.fun)))
    intervals, peaks, where, locked = [], [], [], []
    for w_top, g_top in tongues:
        edges = []
        for step in (-SYSTEM_GRID, SYSTEM_GRID):
            a = w_top
            b = a + step
            while growth(b) > 0 and check.OMEGA_MIN < b < check.OMEGA_MAX:
                a, b = b, b + step
            edges.append(brentq(growth, min(a, b), max(a, b), xtol=1e-12))
        a, b = sorted(edges)
        if intervals and a <= intervals[-1][1]:
            continue  # the same tongue reached from another crown
        mu = np.linalg.eigvals(model.engaged_monodromy(w_top))
        top = mu[np.argmax(np.abs(mu))]
        intervals.append((a, b))
        peaks.append(float(np.exp(g_top)))
        where.append(w_top)
        locked.append(0 if abs(top.imag) > 1e-9 else (1 if top.real > 0 else 2))
    keep = [k for k, (a, b) in enumerate(intervals) if b > lo and a < hi]
    return UnboundedBand(model=model, intervals=tuple((max(intervals[k][0], lo),
                                                       min(intervals[k][1], hi))
                                                      for k in keep),
                         peak_growth=tuple(peaks[k] for k in keep),
                         peak_omega=tuple(where[k] for k in keep),
                         locked=tuple(locked[k] for k in keep),
                         omega_range=(float(lo), float(hi)))
