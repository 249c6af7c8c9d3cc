"""Curves of codimension-one points in two parameters — folds, period doublings and grazing
(contact-loss and back-flank boundaries) of period-n orbits traced in (Ω, p) by
continuation of their defining systems, with the exact non-smooth shooting (notebook 10).

Each curve solves, for the unknowns (s, Ω) and the second parameter p (``load``, ``zeta``,
``coast_ratio``, ``te[r]``, ``stiffness[r]``),

    φ(nT; s, Ω, p) − s = 0,        g(s, Ω, p) = 0,

three equations in four unknowns, continued by the generic pseudo-arclength engine, with
the test function

    fold:              g = det(M − I)        (a multiplier at +1)
    period doubling:   g = det(M + I)        (a multiplier at −1)
    grazing:           g = u_min − 1, u_min + 1, u_max − 1 or u_max + 1
                       (contact loss; back-flank contact; …: an extreme of the orbit on a
                       flank boundary).

The derivatives of φ in s and Ω are the monodromy and the Ω-sensitivity of the period map;
those in p and all derivatives of g are central differences of the period map.  A **cusp**
— where the two folds of a hysteresis loop meet and the jump ends — is a fold of the fold
curve in p: the p-component of its tangent changes sign there; the engine locates it like
any fold.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from ..model import validation as check
from ..model.axes import MODEL_AXES, axis, model_axis, model_differs, model_fields
from .branch import TableExport, orbit_columns
from ..solvers.continuation import (DEFAULT_SETTINGS, ContinuationError, ContinuationSettings,
                           Evaluation, Status, pseudo_arclength)
from .corners import (FD_STEP, FREE_BAND, FREE_SIDE, GRAZE_BAND, PROBE_STEP, Cut, Outside,
                      Setup, follow_gamma, free_point, gamma_point, gamma_rows,
                      gap_gradient, locate_corner, nearest_graze, null_vector, offset,
                      solve_curve_at_gap)
from .response import det_shift
from ..solvers.shooting import MAX_PERIOD, ShootingProblem, multipliers_of

__all__ = ["Curve", "CurvePoint", "fold_curve", "period_doubling_curve", "grazing_curve",
           "CURVE_PARAMETERS", "GRAZING_BOUNDARIES"]

CURVE_PARAMETERS = MODEL_AXES  # the second parameter of a curve: an axis of the model
CURVE_SETTINGS = DEFAULT_SETTINGS.replace(ds=0.01, ds_max=0.05)  # the curves' defaults


# test functions g(period-map evaluation) of each kind of curve; the grazing boundaries are
# those of the one-parameter responses (response.GRAZING_NOTES says what each means)
GRAZING_BOUNDARIES = {
    "u_min=1": lambda e: e.u_min - 1.0,
    "u_min=-1": lambda e: e.u_min + 1.0,
    "u_max=1": lambda e: e.u_max - 1.0,
    "u_max=-1": lambda e: e.u_max + 1.0,
}
_TEST_FUNCTIONS = {
    "fold": lambda e: det_shift(e.monodromy, -1.0),
    "period-doubling": lambda e: det_shift(e.monodromy, 1.0),
} | {f"grazing:{k}": f for k, f in GRAZING_BOUNDARIES.items()}


class CurvePoint(NamedTuple):
    """A special point of a Curve: ``kind`` "cusp", "corner" (where its orbit grazes a
    flank boundary: the period map is not differentiable there; the curve passes it, or
    ends there with ``corners="stop"``) or "end" (it leaves the bounds or could not be
    continued); ``note`` says why.  A corner and an end are points of the curve
    (``Curve.index_of``)."""

    kind: str
    omega: float
    value: float
    note: str = ""


@dataclass
class Curve(TableExport):
    """Points of a curve of special points in (Ω, ``parameter``).

    ``kind``: "fold", "period-doubling" or "grazing" (``boundary`` says which extreme
    meets which flank, e.g. "u_min=1").  Arrays, one entry per point: ``omega``,
    ``values`` (the second parameter), ``state`` (n, 2) at phase 0, ``u_max``, ``u_min``,
    ``multipliers`` (n, 2).  ``special_points``: CurvePoint (kind "cusp", "corner", "end")."""

    model: object
    kind: str
    parameter: str
    period: int
    omega: np.ndarray
    values: np.ndarray
    state: np.ndarray
    u_max: np.ndarray
    u_min: np.ndarray
    multipliers: np.ndarray
    boundary: str = ""
    special_points: list = field(default_factory=list)
    end_reason: str = ""
    status: Status | None = None

    def __len__(self):
        return len(self.omega)

    def cusps(self):
        return [p for p in self.special_points if p.kind == "cusp"]

    def corners(self):
        """The grazing corners on the curve (passed, or where it ends), in curve order."""
        return sorted((p for p in self.special_points if p.kind == "corner"),
                      key=self.index_of)

    def index_of(self, point) -> int:
        """The index of a corner or end (a CurvePoint of this curve) in the point arrays."""
        hit = np.flatnonzero((self.omega == point.omega) & (self.values == point.value))
        if not hit.size:
            raise ValueError(f"{point.kind} at Ω = {point.omega:g}, {self.parameter} = "
                             f"{point.value:g} is not a point of this curve")
        return int(hit[0])

    @property
    def stable(self) -> np.ndarray:
        """Stability of the orbit at each point: on a fold or period-doubling curve one
        multiplier lies on the unit circle, so the orbit counts as stable when the other
        lies inside it."""
        mags = np.sort(np.abs(self.multipliers), axis=1)
        if self.kind == "grazing":
            return mags[:, 1] <= 1.0
        return mags[:, 0] < 1.0

    @property
    def label(self) -> str:
        name = {"fold": "fold", "period-doubling": "period doubling",
                "grazing": f"grazing {self.boundary}"}[self.kind]
        return name + (f" (period {self.period})" if self.period > 1 else "")

    def values_in(self, gear_pair=None):
        """(label, values) of the second parameter, in engineering units with a pair."""
        a = axis(self.parameter)
        return a.label(gear_pair), a.to_units(self.values, gear_pair)

    def rows(self, gear_pair=None):
        out = []
        _, eng = self.values_in(gear_pair)
        for i in range(len(self)):
            d = {"omega": float(self.omega[i]), self.parameter: float(self.values[i])} | \
                orbit_columns(self, i)
            if gear_pair is not None:
                d["pinion_rpm"] = float(gear_pair.pinion_rpm(self.omega[i]))
                d["mesh_hz"] = float(gear_pair.mesh_hz(self.omega[i]))
                if self.parameter == "load":
                    d["torque_pinion_nm"] = float(eng[i])
                elif self.parameter.startswith("te["):
                    d[f"{self.parameter}_um"] = float(eng[i])
            out.append(d)
        return out

    def _document(self, gear_pair=None) -> dict:
        return dict(kind=self.kind, boundary=self.boundary, period=self.period,
                    parameter=self.parameter, model=model_fields(self.model),
                    end_reason=self.end_reason, points=self.rows(gear_pair),
                    special_points=[p._asdict() for p in self.special_points])

    def plot(self, ax=None, x="omega", gear_pair=None, **kw):
        """The curve in (Ω or rpm/Hz, parameter or its engineering unit); cusps ◆."""
        from .plotting import XLABEL, axes_or_new, axis_values
        check_plot(x, gear_pair)
        ax = axes_or_new(ax)
        ylabel, Y = self.values_in(gear_pair)
        X = axis_values(self.omega, x, gear_pair)
        ax.plot(X, Y, **({"color": "k", "lw": 1.2, "label": self.label} | kw))
        for p in self.cusps():
            ax.plot(axis_values(np.array([p.omega]), x, gear_pair)[0],
                    axis(self.parameter).to_units([p.value], gear_pair)[0],
                    "D", mfc="none", mec="k")
        ax.set_xlabel(XLABEL.get(x, x))
        ax.set_ylabel(ylabel)
        return ax

    def __repr__(self):
        if not len(self):
            return f"Curve({self.kind}, no points, end_reason={self.end_reason!r})"
        return (f"Curve({self.label}, {len(self)} points, Ω in "
                f"[{self.omega.min():.6g}, {self.omega.max():.6g}], {self.parameter} in "
                f"[{self.values.min():.6g}, {self.values.max():.6g}], "
                f"{len(self.cusps())} cusps, end_reason={self.end_reason!r})")


def check_plot(x, gear_pair, shade=True, legend=True):
    """The x axis of a map or curve plot: Ω, or with a GearPair rpm or mesh Hz."""
    if x not in ("omega", "rpm", "hz"):
        raise ValueError(f"x must be 'omega', 'rpm' or 'hz' (the second parameter is the "
                         f"y axis), got {x!r}")
    try:  # a GearPair, or the same units of a system (studies.units.SystemUnits)
        check.gear_pair(gear_pair)
    except TypeError:
        raise ValueError(f"gear_pair must be a GearPair, got {type(gear_pair).__name__}") \
            from None
    if x != "omega" and gear_pair is None:
        raise ValueError(f"x = {x!r} needs a gear_pair for the unit conversion")
    check.flag("shade", shade)
    check.flag("legend", legend)


def _evaluator(model, parameter, model_at, period, steps_per_period):
    """pm(s, Ω, p): the ``ShootingProblem``'s period map with the parameter at p (None
    where the model refuses p: a continuation step past the edge of the parameter's
    domain).  The load enters only the kernel record, so no model is built for it."""
    if parameter == "load":
        problem = ShootingProblem(model, period, steps_per_period=steps_per_period)

        def pm(s, om, p):
            return problem.period_map(s, om, load=p)
        return pm

    def pm(s, om, p):
        try:
            m = model_at(p)
        except ValueError:  # outside the parameter's domain (e.g. ζ < 0)
            return None
        return ShootingProblem(m, period, steps_per_period=steps_per_period).period_map(s, om)
    return pm


class CurveProblem:
    """The shooting problem bordered by the curve's condition: in x = (s0, s1, Ω) at the
    second parameter p, [φ(nT; s, Ω, p) − s; g(orbit)] = 0 (g: det(M − I) on a fold
    curve, det(M + I) on a period-doubling curve, u_min ∓ 1 on a grazing curve).  G_x and
    G_p: the monodromy and ∂φ/∂Ω of the period map, the rest by central differences
    (``FD_STEP``).  ``pm(s, Ω, p)``: the period map (``_evaluator``).  Notebook 10."""

    def __init__(self, pm, g, n_states=2):
        self.pm, self.g, self.n = pm, g, int(n_states)
        m = self.n + 1
        self._nan = Evaluation(np.full(m, np.nan), np.eye(m), np.zeros(m), None)
        self._eye = np.eye(self.n)

    def __call__(self, x, p) -> Evaluation:
        pm, g, n = self.pm, self.g, self.n
        s, om = x[:n], float(x[n])
        if not om > 0:
            return self._nan
        base = pm(s, om, p)
        h = FD_STEP * max(1.0, abs(p))
        plus, minus = pm(s, om, p + h), pm(s, om, p - h)
        if base is None or plus is None or minus is None:
            return self._nan  # the corrector fails here and the step is shortened
        grad = np.empty(n + 1)  # ∂g/∂(s, Ω)
        for j in range(n + 1):
            d = FD_STEP * max(1.0, abs(x[j]))
            xp, xm = x.copy(), x.copy()
            xp[j] += d
            xm[j] -= d
            grad[j] = (g(pm(xp[:n], float(xp[n]), p)) - g(pm(xm[:n], float(xm[n]), p))) \
                / (2 * d)
        G = np.append(base.state - s, g(base))
        Gx = np.zeros((n + 1, n + 1))
        Gx[:n, :n] = base.monodromy - self._eye
        Gx[:n, n] = base.sensitivity
        Gx[n] = grad
        Glam = np.append((plus.state - minus.state) / (2 * h), (g(plus) - g(minus)) / (2 * h))
        return Evaluation(G, Gx, Glam, base)


def grazing_boundary(point):
    """Which extreme of a grazing point lies on which flank: the boundary whose test
    function is smallest there."""
    return min(GRAZING_BOUNDARIES, key=lambda k: abs(GRAZING_BOUNDARIES[k](point)))


def _start_value(model, point, parameter, p0):
    """The parameter's value at ``point``: its own model's (a point of a load branch
    carries its load), else its load for the load axis, else ``p0``; a ValueError if the
    point's model differs from ``model`` in another field."""
    own = getattr(point, "model", None)
    if own is None:
        return point.load if parameter == "load" else p0
    differs = model_differs(model, own, parameter)
    if differs:
        value = (lambda m: type(m).__name__) if differs == "type" else \
            operator.attrgetter(differs)
        raise ValueError(f"the point belongs to another model: its {differs} is "
                         f"{value(own)!r}, model's is {value(model)!r}")
    return model_axis(own, parameter).get(own)


def _trace(model, point, kind, parameter, bounds, omega, steps_per_period, settings,
           options, corners="continue") -> Curve:
    check.model(model, systems=True)
    if getattr(point, "kind", None) != kind:
        raise ValueError(f"point must be a {kind} point (a SpecialPoint of kind {kind!r}), "
                         f"got {getattr(point, 'kind', type(point).__name__)!r}")
    period = check.count("point.period", getattr(point, "period", None), 1, MAX_PERIOD,
                         what="excitation periods")
    state = check.state("point.state", getattr(point, "state", None),
                        n=model.n_states)
    lo, hi = check.interval("bounds", bounds)
    w_lo, w_hi = check.omega_interval(omega)
    for w in (w_lo, w_hi):
        check.steps(steps_per_period, w, model.harmonics)
    corners = check.choice("corners", corners, CORNER_MODES)
    param = model_axis(model, parameter)
    parameter = param.name
    p0 = param.get(model)

    def model_at(p):
        return param.set(model, p)
    d_lo, d_hi = param.domain(model)
    if not (d_lo <= lo and hi < d_hi):
        raise ValueError(f"bounds = {bounds!r} must lie in the domain of {parameter}: "
                         f"[{d_lo:g}, {d_hi:g})")
    p0 = _start_value(model, point, parameter, p0)
    if not lo <= p0 <= hi:
        raise ValueError(f"the point's {parameter} = {p0:g} lies outside bounds = {bounds!r}")
    if not w_lo <= point.omega <= w_hi:
        raise ValueError(f"the point's Ω = {point.omega:g} lies outside omega = {omega!r}")
    boundary = grazing_boundary(point) if kind == "grazing" else ""
    g = _TEST_FUNCTIONS[f"grazing:{boundary}" if boundary else kind]
    # the caller's settings as given; the curves' own step lengths only by default
    cfg = ContinuationSettings.resolve(CURVE_SETTINGS if settings is None else settings,
                                       **options)
    pm = _evaluator(model, parameter, model_at, period, steps_per_period)
    setup = Setup(model, parameter, model_at, period, steps_per_period, pm, g, kind,
                  boundary)
    tracer = _Tracer(setup, CurveProblem(pm, g, model.n_states), (lo, hi), (w_lo, w_hi),
                     cfg, corners)
    z0 = np.append(np.append(state, point.omega), p0)
    chains = []
    for d in (-1.0, 1.0):
        try:
            chains.append(tracer.run(z0, d))
        except ContinuationError as e:
            raise ValueError(f"the point is not a {kind} orbit of model at Ω = "
                             f"{point.omega:g}, {parameter} = {p0:g}: {e}") from None
    pts = _inside(chains[0].points[::-1] + chains[1].points[1:], w_lo, w_hi)
    index = {id(p): i for i, p in enumerate(pts)}
    special = [CurvePoint("cusp", float(sp.x[-1]), float(sp.lam),
                          "two folds meet: hysteresis on one side only")
               for ch in chains for sp in ch.cusps]
    for ch in chains:  # the corners passed, along the curve
        for pt, note in (ch.passed[::-1] if ch is chains[0] else ch.passed):
            if id(pt) in index:
                special.append(CurvePoint("corner", float(pt.x[-1]), float(pt.lam), note))
    for ch, end in zip(chains, (pts[0], pts[-1])):
        special.append(CurvePoint(ch.end_kind, float(end.x[-1]), float(end.lam), ch.end))
    reasons = [ch.summary() for ch in chains]
    return Curve(model=model, kind=kind, parameter=parameter, period=period,
                 omega=np.array([p.x[-1] for p in pts]), values=np.array([p.lam for p in pts]),
                 state=np.array([p.x[:-1] for p in pts]),
                 u_max=np.array([p.data.u_max for p in pts]),
                 u_min=np.array([p.data.u_min for p in pts]),
                 multipliers=np.array([multipliers_of(p.data.monodromy) for p in pts]),
                 boundary=boundary, special_points=special,
                 end_reason=f"started towards lower {parameter}: {reasons[0]}; started "
                            f"towards higher {parameter}: {reasons[1]}",
                 status=chains[1].status if chains[1].status not in _FAILED
                 else chains[0].status)


MAX_JUMP = 1.5  # a corrected point farther than this × the step from the last is refused
CORNER_MODES = ("continue", "stop")
MAX_CORNERS = 16  # corners passed in one direction before a curve is ended
_FAILED = (Status.STALLED, Status.FAILED)


class _Pt(NamedTuple):
    """A point of a curve: x = (s0, s1, Ω), λ = the parameter, the PeriodMap there."""

    x: np.ndarray
    lam: float
    data: object


def _pt(z, data):
    return _Pt(np.asarray(z[:-1], dtype=float).copy(), float(z[-1]), data)


def _z(p):
    return np.append(p.x, p.lam)


class _Chain:
    """The curve traced from its start point one way: points in order of travel, the
    cusps, the corners passed (point, note), why it ended."""

    def __init__(self):
        self.points, self.cusps, self.passed = [], [], []
        self.end, self.end_kind, self.status = "", "end", None

    def add(self, pts):
        """Append points, skipping one that repeats the last."""
        for p in pts:
            if self.points and np.array_equal(p.x, self.points[-1].x) and \
                    p.lam == self.points[-1].lam:
                continue
            self.points.append(p)

    def finish(self, message, status, kind="end"):
        self.end, self.status, self.end_kind = message, status, kind
        return self

    def summary(self) -> str:
        if not self.passed:
            return self.end
        where = "; ".join(n.split(": a corner")[0].replace("meets", "passed")
                          for _, n in self.passed)
        return f"{where}; then {self.end}"


class _Tracer:
    """Traces a curve one way from its start point, through grazing corners
    (``corners.py`` says how): ordinary continuation of [φ − s; g] away from grazing,
    an offset of the grazing curve Γ within GRAZE_BAND of it, a located corner between."""

    def __init__(self, setup, problem, bounds, window, cfg, corners):
        self.setup, self.problem, self.cfg, self.mode = setup, problem, cfg, corners
        self.lo, self.hi = bounds
        self.w_lo, self.w_hi = window
        self.tests = ({"cusp": lambda q: float(q.tangent[-1])} if setup.kind == "fold"
                      else None)
        self.parameter = setup.parameter

    # -- the pieces ----------------------------------------------------------------------
    def _run(self, problem, z, direction=1.0, tangent=None, tests=None, watch=None):
        """One pseudo-arclength run from z; returns (result, why it stopped).  ``watch``: a
        Graze whose gap ends the run when it approaches the boundary (within FREE_BAND/4
        on the free side, GRAZE_BAND/4 on the far side) and may not cross."""
        setup, why, last = self.setup, {}, {"z": np.asarray(z, float)}
        wstate, wcache = {}, {}
        if watch is not None:
            wstate["gap"] = watch.gap(setup, np.asarray(z, float))[0]

        def stop(q):
            zq = np.append(q.x, q.lam)
            last["z"] = zq
            if not self.w_lo <= q.x[-1] <= self.w_hi:
                why["window"] = True
                return (f"Ω left omega = ({self.w_lo:g}, {self.w_hi:g}) at "
                        f"{self.parameter} = {q.lam:.8g}")
            if watch is not None:
                gam = watched(q)
                prev = wstate.get("gap")
                wstate["gap"] = gam
                near = 0.0 < gam < 0.25 * FREE_BAND or 0.0 < -gam < 0.25 * GRAZE_BAND
                if near and prev is not None and abs(gam) < abs(prev):
                    why["watch"] = gam
                    return "near grazing"
            if q.step < CORNER_STEP:  # creeping: at a grazing corner the steps shrink
                why["creep"] = True
                return (f"the steps shrink below {CORNER_STEP:g} at Ω = {q.x[-1]:.8g}, "
                        f"{self.parameter} = {q.lam:.8g}")
            linear = self._linear(zq, q.data)
            if linear:
                why["linear"] = True
                return linear
            return None

        def watched(q):
            key = (q.lam, *q.x.tolist())
            if key not in wcache:
                gam, te = watch.gap(setup, np.append(q.x, q.lam))
                wcache.clear()
                wcache[key] = gam
                if math.isfinite(te):
                    watch.tau = te
            return wcache[key]

        def reject(q):
            # a corrected point much farther than the step from the last one has jumped to
            # another curve (Newton across a grazing corner): refuse it, the step shrinks;
            # so is one across the watched grazing boundary (the corner is located first)
            if float(np.linalg.norm(np.append(q.x, q.lam) - last["z"])) > MAX_JUMP * q.step:
                return True
            if watch is not None and wstate.get("gap") is not None:
                gam = watched(q)
                return math.isfinite(gam) and (gam > 0.0) != (wstate["gap"] > 0.0)
            return False

        res = pseudo_arclength(problem, z[:-1], z[-1], (self.lo, self.hi), self.cfg,
                               direction=direction, initial_tangent=tangent, tests=tests,
                               stop=stop, reject=reject, partial=True)
        return res, why

    def _regular(self, chain, z, direction=1.0, tangent=None, watch=None):
        res, why = self._run(self.problem, z, direction, tangent, self.tests, watch)
        pts = [_Pt(p.x, p.lam, p.data) for p in res.points]
        chain.add(pts)
        chain.cusps += [sp.point for sp in res.special]
        return res, why

    def _linear(self, z, data):
        """Why a period-n curve (n ≥ 2) ends at z, if its orbit there stays in one flank's
        contact: the system is linear, its period-n orbits exist only at Hill's transition
        frequencies (as a family), so the curve cannot be continued there; else None."""
        n = self.setup.period
        if n < 2 or data is None or not (data.u_min > 1.0 or data.u_max < -1.0):
            return None
        flank = "drive" if data.u_min > 1.0 else "back-flank"
        return (f"its period-{n} orbit stays in {flank} contact at Ω = {z[-2]:.8g}, "
                f"{self.parameter} = {z[-1]:.8g}: the equation is linear there and has "
                f"period-{n} orbits only at a transition frequency of Hill's equation, a "
                f"family of them; the curve ends")

    def _restart(self, chain, z, tangent, graze, after):
        """An ordinary run from z (a solution found beyond a corner) along ``tangent``,
        watching ``graze``; (result, why) or (None, message) if it cannot start."""
        linear = self._linear(z, self.setup.evaluate(z))
        if linear:
            return None, f"{after}, {linear}"
        try:
            return self._regular(chain, z, tangent=tangent, watch=graze)
        except ContinuationError as e:
            return None, (f"{after}, the curve could not be continued from Ω = "
                          f"{z[-2]:.8g}, {self.parameter} = {z[-1]:.8g}: {e}")

    def _grazing(self, chain, graze, zG, tG):
        """Γ of ``graze`` from zG along tG, with the curve's offset at each of its points.
        Returns (reason, the last offset point, the bracket of a sign change of g on Γ):
        reason "bound", "window", "flip" (g_free changes sign: a corner), "handover" (the
        offset leaves GRAZE_BAND), or why Γ could not be continued."""
        setup = self.setup
        e_p = np.zeros(np.size(zG))  # the parameter's axis (z = (state, Ω, p))
        e_p[-1] = 1.0
        state = {"rho": None, "sign": None, "prev": None, "flip": None}
        good = []

        def visit(gp):
            ell = e_p if gp.on_bound else gp.tangent
            o = offset(setup, graze, gp.z, ell, gp.data, state["rho"])
            if o is not None and o.z is None and state["rho"] is not None:
                o = offset(setup, graze, gp.z, ell, gp.data)  # bracket afresh
            if o is None:
                return "lost"
            sign = o.g_free > 0.0
            if state["sign"] is None:
                state["sign"] = sign
            if sign != state["sign"]:
                state["flip"] = (state["prev"], gp)
                return "flip"
            state["prev"] = gp
            if o.z is None:
                return "handover"
            state["rho"] = o.rho
            z = o.z.copy()
            if gp.on_bound:
                z[-1] = gp.z[-1]  # the cut p = bound (to round-off already)
            if self.lo <= z[-1] <= self.hi:
                good.append(_pt(z, o.data))
            if not self.w_lo <= z[-2] <= self.w_hi:
                return "window"
            return None

        pts, reason = follow_gamma(setup, graze, zG, tG, (self.lo, self.hi), self.cfg, visit)
        chain.add(good)
        return reason, (good[-1] if good else None), state["flip"], pts

    def _flip_corner(self, graze, a, b):
        """The corner between two points a, b of Γ at which g (free side) has opposite
        signs: Brent's method along a's tangent (each point on Γ), then polished."""
        setup = self.setup
        grad = gap_gradient(setup, graze, a.z)
        t = a.tangent
        found = {}

        def f(sigma):
            if sigma == 0.0:
                return setup.g(a.data)
            hit = gamma_point(setup, graze, a.z + sigma * t, t, float(t @ a.z) + sigma,
                              grad, self.cfg.max_iter)
            if hit is None:
                raise ArithmeticError
            found[sigma] = hit[0]
            return setup.g(hit[1])

        try:
            sigma = brentq(f, 0.0, float(t @ (b.z - a.z)), xtol=1e-13, rtol=1e-12)
            z0 = found.get(sigma, a.z)
        except (ArithmeticError, ValueError, RuntimeError):
            z0 = a.z
        return locate_corner(setup, graze, z0)

    # -- corners -------------------------------------------------------------------------
    def _corner_note(self, corner, passed):
        z = corner.z
        note = (f"meets the grazing boundary {corner.graze.label} at Ω = {z[-2]:.8g}, "
                f"{self.parameter} = {z[-1]:.8g}: a corner of the non-smooth system (the "
                f"period map is not differentiable there)")
        if passed:
            return note + "; continued on the other side"
        return note + ("; the curve beyond it is traced from a special point on the other "
                       "side (corners='stop')")

    def _at_corner(self, chain, corner, seen):
        """Record a located corner; None to go on, else the chain (ended)."""
        pt = _pt(corner.z, corner.data)
        chain.add([pt])
        if self.mode == "stop":
            return chain.finish(self._corner_note(corner, False), Status.STOPPED, "corner")
        for z in seen:
            if np.max(np.abs(z - corner.z)) < 1e-7:
                return chain.finish(f"closes on itself at the corner at Ω = "
                                    f"{corner.z[-2]:.8g}, {self.parameter} = "
                                    f"{corner.z[-1]:.8g}", Status.STOPPED)
        seen.append(corner.z)
        chain.passed.append((chain.points[-1], self._corner_note(corner, True)))
        return None

    def _cannot_pass(self, chain, corner, why):
        chain.passed.pop()  # recorded by _at_corner, not passed after all
        z = corner.z
        return chain.finish(f"meets the grazing boundary {corner.graze.label} at Ω = "
                            f"{z[-2]:.8g}, {self.parameter} = {z[-1]:.8g} and cannot be "
                            f"continued past this corner: {why}", Status.STALLED, "corner")

    def _leave_free_corner(self, corner):
        """From a corner reached on the free side: the side of Γ on which the curve's
        offset exists (a fold or period doubling), or straight on (a grazing curve, or
        no offset within GRAZE_BAND).  Returns ("grazing", zG, tG) or ("ordinary", z, t)
        or ("fail", reason)."""
        setup, graze, zc = self.setup, corner.graze, corner.z
        tG = None
        if setup.kind != "grazing":
            try:
                tG = null_vector(gamma_rows(setup, graze, zc, corner.data,
                                            corner.gap_gradient))
            except Outside:
                pass
        if tG is not None:
            found = []
            for sgn in (1.0, -1.0):
                ref = zc + sgn * PROBE_STEP * tG
                hit = Cut(setup, graze, ref, tG).point(FREE_SIDE)
                if hit is None:
                    continue
                o = offset(setup, graze, hit[0], tG, hit[1])
                if o is not None and o.z is not None:
                    found.append((o.rho, hit[0], sgn * tG))
            if found:
                rho, zG, t = min(found, key=lambda f: f[0])
                return "grazing", zG, t
        t = -corner.free_tangent  # on along the free branch, into the far side
        sigma = FREE_BAND / max(abs(float(corner.gap_gradient @ t)), 1e-300)
        hit = solve_curve_at_gap(setup, graze, zc + min(sigma, 0.1) * t, -FREE_BAND)
        if hit is None:
            return "fail", (f"no point of the curve at depth {FREE_BAND:g} beyond it")
        return "ordinary", hit[0], t

    def _leave_far_corner(self, corner):
        """From a corner reached along Γ: the free branch, from its point at gap FREE_BAND
        (reached through gaps 1e-8 and 1e-6).  Returns (z, t) or a string saying why not."""
        z, t, grad = corner.z, corner.free_tangent, corner.gap_gradient
        for eta in (1e-8, 1e-6, FREE_BAND):
            sigma = (eta - FREE_SIDE) / max(float(grad @ t), 1e-300)
            hit = free_point(self.setup, corner.graze, z + min(sigma, 0.05) * t, eta)
            if isinstance(hit, str):
                return f"no point of the free branch at gap {eta:g}: {hit}"
            z, _, t, grad = hit
        return z, t

    # -- one direction -------------------------------------------------------------------
    def run(self, z0, direction) -> _Chain:
        """The chain of ordinary runs and stretches along grazing boundaries from z0 in
        ``direction``, through at most MAX_CORNERS corners."""
        chain, seen = _Chain(), []
        res, why = self._regular(chain, z0, direction=direction)
        watch = None
        for _ in range(MAX_CORNERS + 1):
            if why.get("window") or why.get("linear") or res.status in (Status.BOUND,
                                                                        Status.MAX_POINTS):
                return self._finish_run(chain, res)
            end = chain.points[-1]
            z_end = _z(end)
            graze, gam = (watch, why["watch"]) if "watch" in why else \
                nearest_graze(self.setup, z_end, end.data, CORNER_GAP, GRAZE_BAND)
            if graze is None:
                return chain.finish(res.message.replace("λ", self.parameter), res.status)
            if self.setup.period > 1 and graze.extreme and graze.maximum == (graze.flank < 0):
                return self._into_contact(chain, graze, z_end)
            step = (self._from_free_side(chain, graze, z_end, seen) if gam > 0.0 else
                    self._from_far_side(chain, graze, z_end, res.points[-1].tangent,
                                        end.data))
            if step[0] == "along":
                step = self._along(chain, graze, step[1], step[2], seen)
            if step[0] == "done":
                return step[1]
            res, why = step[1], step[2]
            if res is None:
                return chain.finish(why, Status.STALLED)
            watch = graze
        return chain.finish(f"ended after {MAX_CORNERS} corners", Status.STOPPED)

    def _finish_run(self, chain, res):
        """End the chain where an ordinary run ended (a bound, the Ω window, the point
        budget, or linear permanent contact)."""
        if res.status is Status.BOUND:
            return chain.finish(res.message.replace("λ", self.parameter), res.status)
        return chain.finish(res.message, res.status)

    def _into_contact(self, chain, graze, z_end):
        """Beyond this grazing boundary the period-n orbit would stay in contact, where the
        equation is linear and has no period-n orbits: the curve ends there."""
        return chain.finish(
            f"meets the grazing boundary {graze.label} at Ω = {z_end[-2]:.8g}, "
            f"{self.parameter} = {z_end[-1]:.8g}; beyond it the period-"
            f"{self.setup.period} orbit would stay in "
            f"{'drive' if graze.flank > 0 else 'back-flank'} contact, where the "
            f"equation is linear and has period-{self.setup.period} orbits only at "
            f"a transition frequency of Hill's equation: the curve ends there",
            Status.STOPPED, "corner")

    def _from_free_side(self, chain, graze, z_end, seen):
        """A corner reached from its free side: ("done", chain), ("restart", res, why) for
        an ordinary run past it, or ("along", zG, tG) to go on along the boundary Γ."""
        corner = locate_corner(self.setup, graze, z_end)
        ended = self._ended_at(chain, corner, seen, f"stops near the grazing boundary "
                               f"{graze.label} at Ω = {z_end[-2]:.8g}, {self.parameter} = "
                               f"{z_end[-1]:.8g}")
        if ended is not None:
            return "done", ended
        how = self._leave_free_corner(corner)
        if how[0] == "fail":
            return "done", self._cannot_pass(chain, corner, how[1])
        if how[0] == "ordinary":
            return ("restart", *self._restart(chain, how[1], how[2], graze,
                                              "past the corner"))
        return "along", how[1], how[2]

    def _ended_at(self, chain, corner, seen, where):
        """The finished chain where the curve ends at a corner (``corner`` a message: not
        located, ``where`` it was sought; or a corner met before: ``_at_corner``), else
        None: go on past it."""
        if isinstance(corner, str):
            return chain.finish(f"{where}; the corner there was not located: {corner}",
                                Status.STALLED, "corner")
        return chain if self._at_corner(chain, corner, seen) else None

    def _from_far_side(self, chain, graze, z_end, t_end, data):
        """Back near Γ from the far side: ("along", zG, tG) on the boundary, or ("done",
        chain) where no grazing orbit lies on the cut."""
        hit = Cut(self.setup, graze, z_end, t_end, data).point(FREE_SIDE)
        where = (f"stops near the grazing boundary {graze.label} at Ω = {z_end[-2]:.8g}, "
                 f"{self.parameter} = {z_end[-1]:.8g}")
        if hit is None:
            return "done", chain.finish(f"{where}: no grazing orbit on the cut",
                                        Status.STALLED)
        try:
            tG = null_vector(gamma_rows(self.setup, graze, hit[0], hit[1]), t_end)
        except Outside as e:
            return "done", chain.finish(f"{where}: {e}", Status.STALLED)
        return "along", hit[0], tG

    def _along(self, chain, graze, zG, tG, seen):
        """Follow the grazing boundary Γ from (zG, tG): ("done", chain) where the curve
        ends on it, or ("restart", res, why) for the ordinary run that leaves it."""
        reason, last_off, flip, gpts = self._grazing(chain, graze, zG, tG)
        if reason == "bound":
            return "done", chain.finish(f"reached the end of the range at {self.parameter} "
                                        f"= {gpts[-1].z[-1]:.10g}", Status.BOUND)
        if reason == "window":
            return "done", chain.finish(f"Ω left omega = ({self.w_lo:g}, {self.w_hi:g}) at "
                                        f"{self.parameter} = {chain.points[-1].lam:.8g}",
                                        Status.STOPPED)
        if reason == "flip":  # the far branch meets the free branch: a corner
            a, b = flip
            corner = self._flip_corner(graze, a, b) if a is not None else \
                locate_corner(self.setup, graze, b.z)
            ended = self._ended_at(chain, corner, seen, f"meets the grazing boundary "
                                   f"{graze.label} again near Ω = {b.z[-2]:.8g}, "
                                   f"{self.parameter} = {b.z[-1]:.8g}")
            if ended is not None:
                return "done", ended
            nxt = self._leave_far_corner(corner)
            if isinstance(nxt, str):
                return "done", self._cannot_pass(chain, corner, nxt)
            return ("restart", *self._restart(chain, nxt[0], nxt[1], graze,
                                              "past the corner"))
        if reason == "handover" and last_off is not None:  # leaves the band
            hit = solve_curve_at_gap(self.setup, graze, _z(last_off), -GRAZE_BAND)
            z_h = hit[0] if hit is not None else _z(last_off)
            return ("restart", *self._restart(chain, z_h, gpts[-1].tangent, graze,
                                              f"leaving the grazing boundary "
                                              f"{graze.label}"))
        q = gpts[-1].z
        why_not = {"handover": "the curve has no continuation along it here",
                   "lost": "no grazing orbit on the cut of the grazing curve",
                   "stalled": "the grazing curve itself stalls",
                   "max_points": f"max_points = {self.cfg.max_points} reached"}
        return "done", chain.finish(
            f"meets the grazing boundary {graze.label} at Ω = {q[-2]:.8g}, {self.parameter} "
            f"= {q[-1]:.8g} and cannot be continued along it: {why_not.get(reason, reason)}",
            Status.MAX_POINTS if reason == "max_points" else Status.STALLED, "corner")


def _inside(pts, w_lo, w_hi):
    """The points without repeats (a start on a bound) and without an end point that left
    the ``omega`` window (the stop test sees it only after the step)."""
    out = [p for i, p in enumerate(pts) if i == 0 or np.any(p.x != pts[i - 1].x)
           or p.lam != pts[i - 1].lam]
    while len(out) > 1 and not w_lo <= out[-1].x[-1] <= w_hi:
        out.pop()
    while len(out) > 1 and not w_lo <= out[0].x[-1] <= w_hi:
        out.pop(0)
    return out


CORNER_GAP = 1e-4  # an end this close to a flank boundary is a grazing corner
CORNER_STEP = 1e-6  # a curve creeping with steps below this is stopped (at a corner)


_DOC_OPTIONS = """
    Traced both ways until the parameter leaves ``bounds`` or Ω leaves ``omega``; the
    ends are special points of kind "end" with the reason.  Where the orbit grazes a flank
    boundary (a local extremum of u reaches u = ±1) the curve has a corner: it is located
    (φ − s = 0, g = 0 and the extremum on the boundary) and passed, the curve continued on
    the other side (``corners.py``); each is a special point of kind "corner".  With
    ``corners="stop"`` the curve ends at its first corner instead.  ``settings``/``options``
    as for ``frequency_response`` (default ``CURVE_SETTINGS``)."""


def fold_curve(model, point, parameter="load", bounds=(0.0, 5.0), omega=(0.3, 2.5),
               steps_per_period=None, settings=None, corners="continue", **options) -> Curve:
    """The curve of folds, det(M − I) = 0, through the fold ``point`` (a SpecialPoint of
    kind "fold" of a response of ``model``) in (Ω, ``parameter``); cusps located."""
    return _trace(model, point, "fold", parameter, bounds, omega, steps_per_period,
                  settings, options, corners)


def period_doubling_curve(model, point, parameter="load", bounds=(0.0, 5.0),
                          omega=(0.3, 2.5), steps_per_period=None, settings=None,
                          corners="continue", **options) -> Curve:
    """The curve of period doublings, det(M + I) = 0, through the period-doubling
    ``point`` in (Ω, ``parameter``).  In permanent contact the system is linear: the curve
    is vertical in the load at the transition frequencies of Hill's equation."""
    return _trace(model, point, "period-doubling", parameter, bounds, omega,
                  steps_per_period, settings, options, corners)


def grazing_curve(model, point, parameter="load", bounds=(0.0, 5.0), omega=(0.3, 2.5),
                  steps_per_period=None, settings=None, corners="continue",
                  **options) -> Curve:
    """The grazing curve through the grazing ``point`` in (Ω, ``parameter``): u_min = 1
    (the contact-loss boundary), u_min = −1 (the back-flank boundary), or u_max = ±1 —
    whichever the point lies on (``Curve.boundary``)."""
    return _trace(model, point, "grazing", parameter, bounds, omega, steps_per_period,
                  settings, options, corners)


for _f in (fold_curve, period_doubling_curve, grazing_curve):
    _f.__doc__ += _DOC_OPTIONS
