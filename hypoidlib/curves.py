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
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import validation as check
from .model import GearPair
from .branch import TableExport, _model_dict, orbit_columns
from .continuation import (ContinuationError, ContinuationSettings, Evaluation, Status,
                           pseudo_arclength)
from .engine import kernel_params, period_map, steps_for
from .response import _det_shift
from .shooting import MAX_PERIOD, multipliers_of

__all__ = ["Curve", "CurvePoint", "fold_curve", "period_doubling_curve", "grazing_curve",
           "CURVE_PARAMETERS", "GRAZING_BOUNDARIES", "parameter_in_units"]

CURVE_PARAMETERS = ("load", "zeta", "coast_ratio", "te[r]", "stiffness[r]")
FD_STEP = 1e-6  # relative step of the central differences
CURVE_STEPS = {"ds": 0.01, "ds_max": 0.05}  # the curves' default step lengths


# test functions g(period-map evaluation) of each kind of curve; the grazing boundaries are
# those of the one-parameter responses (response.GRAZING_NOTES says what each means)
GRAZING_BOUNDARIES = {
    "u_min=1": lambda e: e.u_min - 1.0,
    "u_min=-1": lambda e: e.u_min + 1.0,
    "u_max=1": lambda e: e.u_max - 1.0,
    "u_max=-1": lambda e: e.u_max + 1.0,
}
_TEST_FUNCTIONS = {
    "fold": lambda e: _det_shift(e.monodromy, -1.0),
    "period-doubling": lambda e: _det_shift(e.monodromy, 1.0),
} | {f"grazing:{k}": f for k, f in GRAZING_BOUNDARIES.items()}


class CurvePoint(NamedTuple):
    """A special point of a Curve: ``kind`` "cusp", "corner" (the curve ends where its
    orbit grazes a flank boundary: the period map is not differentiable there) or "end"
    (it leaves the bounds or could not be continued); ``note`` says why."""

    kind: str
    omega: float
    value: float
    note: str = ""


def parameter_in_units(parameter, values, gear_pair=None):
    """(axis label, values) of a curve parameter, in engineering units with a gear pair:
    the load as pinion torque [N m], a TE amplitude in µm."""
    values = np.asarray(values, dtype=float)
    if gear_pair is not None and not isinstance(gear_pair, GearPair):
        raise ValueError(f"gear_pair must be a GearPair, got {type(gear_pair).__name__}")
    if gear_pair is None:
        names = {"load": "mean load F [-]", "zeta": "damping ratio ζ [-]",
                 "coast_ratio": "coast stiffness ratio κ_c [-]"}
        return names.get(parameter, f"{parameter} [-]"), values
    if parameter == "load":
        return "pinion torque [N m]", gear_pair.torque_from_load(values)
    if parameter.startswith("te["):
        return f"TE amplitude {parameter} [µm]", gear_pair.dte_um(values)
    return parameter_in_units(parameter, values)[0], values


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
        return parameter_in_units(self.parameter, self.values, gear_pair)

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
                    parameter=self.parameter, model=_model_dict(self.model),
                    end_reason=self.end_reason, points=self.rows(gear_pair),
                    special_points=[p._asdict() for p in self.special_points])

    def plot(self, ax=None, x="omega", gear_pair=None, **kw):
        """The curve in (Ω or rpm/Hz, parameter or its engineering unit); cusps ◆."""
        from .plotting import _XLABEL, _ax, axis_values
        _check_plot(x, gear_pair)
        ax = _ax(ax)
        ylabel, Y = self.values_in(gear_pair)
        X = axis_values(self.omega, x, gear_pair)
        ax.plot(X, Y, **({"color": "k", "lw": 1.2, "label": self.label} | kw))
        for p in self.cusps():
            ax.plot(axis_values(np.array([p.omega]), x, gear_pair)[0],
                    parameter_in_units(self.parameter, [p.value], gear_pair)[1][0],
                    "D", mfc="none", mec="k")
        ax.set_xlabel(_XLABEL.get(x, x))
        ax.set_ylabel(ylabel)
        return ax

    def __repr__(self):
        if not len(self):
            return f"Curve({self.kind}, no points, end_reason={self.end_reason!r})"
        return (f"Curve({self.label}, {len(self)} points, Ω in "
                f"[{self.omega.min():.6g}, {self.omega.max():.6g}], {self.parameter} in "
                f"[{self.values.min():.6g}, {self.values.max():.6g}], "
                f"{len(self.cusps())} cusps, end_reason={self.end_reason!r})")


def _check_plot(x, gear_pair, shade=True, legend=True):
    """The x axis of a map or curve plot: Ω, or with a GearPair rpm or mesh Hz."""
    if x not in ("omega", "rpm", "hz"):
        raise ValueError(f"x must be 'omega', 'rpm' or 'hz' (the second parameter is the "
                         f"y axis), got {x!r}")
    if gear_pair is not None and not isinstance(gear_pair, GearPair):
        raise ValueError(f"gear_pair must be a GearPair, got {type(gear_pair).__name__}")
    if x != "omega" and gear_pair is None:
        raise ValueError(f"x = {x!r} needs a gear_pair for the unit conversion")
    check.flag("shade", shade)
    check.flag("legend", legend)


def _parameter(model, parameter):
    """(current value, model_at) of a scalar ``parameter`` of ``model``: model_at(p) is
    the model with the parameter set to p."""
    if not isinstance(parameter, str):
        raise ValueError(f"parameter must be one of {', '.join(CURVE_PARAMETERS)}, got "
                         f"{parameter!r}")
    if parameter in ("load", "zeta", "coast_ratio"):
        return float(getattr(model, parameter)), \
            lambda p: model.replace(**{parameter: float(p)})
    for name in ("te", "stiffness"):
        if parameter.startswith(name + "[") and parameter.endswith("]"):
            index = parameter[len(name) + 1:-1]
            if not (index.isascii() and index.isdigit()) or index != str(int(index)):
                break
            r = check.count(f"{name} harmonic index", int(index), 0,
                            len(getattr(model, name)) - 1)

            def at(p, name=name, r=r):
                vals = list(getattr(model, name))
                vals[r] = float(p)
                return model.replace(**{name: vals})
            return float(getattr(model, name)[r]), at
    raise ValueError(f"parameter must be one of {', '.join(CURVE_PARAMETERS)} (r an existing "
                     f"harmonic index), got {parameter!r}")


def parameter_domain(model, parameter):
    """(low, high) of the values ``parameter`` may take in ``model`` (open at an end where
    the model refuses the end value itself): load ≥ 0, 0 ≤ ζ < 1, κ_c > 0, any TE
    amplitude, |α_r| < 1 − Σ of the other |α|."""
    if parameter == "load":
        return 0.0, math.inf
    if parameter == "zeta":
        return 0.0, 1.0
    if parameter == "coast_ratio":
        return 0.0, math.inf
    if parameter.startswith("stiffness["):
        r = int(parameter[len("stiffness["):-1])
        rest = 1.0 - sum(abs(a) for i, a in enumerate(model.stiffness) if i != r)
        return -rest, rest
    return -math.inf, math.inf


def _same_model(a, b, parameter):
    """The name of the first field in which models a and b differ beyond round-off (the
    parameter itself excepted), or None."""
    for f in ("zeta", "load", "coast_ratio", "stiffness", "te", "stiffness_phase", "te_phase",
              "external_force", "external_force_phase"):
        if f == parameter or parameter.startswith(f + "["):
            continue
        x, y = np.atleast_1d(getattr(a, f)), np.atleast_1d(getattr(b, f))
        if x.shape != y.shape or not np.allclose(x, y, rtol=1e-12, atol=1e-15):
            return f
    return None


def _evaluator(model, parameter, model_at, period, steps_per_period):
    """pm(s, Ω, p): the period map with the parameter at p (None where the model refuses
    p: a continuation step past the edge of the parameter's domain).  The load enters only
    the kernel record, so no model is built for it."""
    if parameter == "load":
        def pm(s, om, p):
            return period_map(model, kernel_params(model, om, load=p), s, period,
                              steps_for(model, om, steps_per_period))
        return pm

    def pm(s, om, p):
        try:
            m = model_at(p)
        except ValueError:  # outside the parameter's domain (e.g. ζ < 0)
            return None
        return period_map(m, kernel_params(m, om), s, period,
                          steps_for(m, om, steps_per_period))
    return pm


def _curve_problem(pm, g):
    """problem(x = (s0, s1, Ω), p) -> Evaluation of [φ − s; g]."""
    I2 = np.eye(2)

    nan = Evaluation(np.full(3, np.nan), np.eye(3), np.zeros(3), None)

    def problem(x, p):
        s, om = x[:2], float(x[2])
        if not om > 0:
            return nan
        base = pm(s, om, p)
        h = FD_STEP * max(1.0, abs(p))
        plus, minus = pm(s, om, p + h), pm(s, om, p - h)
        if base is None or plus is None or minus is None:
            return nan  # the corrector fails here and the step is shortened
        grad = np.empty(3)  # ∂g/∂(s0, s1, Ω)
        for j in range(3):
            d = FD_STEP * max(1.0, abs(x[j]))
            xp, xm = x.copy(), x.copy()
            xp[j] += d
            xm[j] -= d
            grad[j] = (g(pm(xp[:2], float(xp[2]), p)) - g(pm(xm[:2], float(xm[2]), p))) \
                / (2 * d)
        G = np.append(base.state - s, g(base))
        Gx = np.zeros((3, 3))
        Gx[:2, :2] = base.monodromy - I2
        Gx[:2, 2] = base.sensitivity
        Gx[2] = grad
        Glam = np.append((plus.state - minus.state) / (2 * h), (g(plus) - g(minus)) / (2 * h))
        return Evaluation(G, Gx, Glam, base)
    return problem


def _grazing_boundary(point):
    """Which extreme of a grazing point lies on which flank: the boundary whose test
    function is smallest there."""
    return min(GRAZING_BOUNDARIES, key=lambda k: abs(GRAZING_BOUNDARIES[k](point)))


def _trace(model, point, kind, parameter, bounds, omega, steps_per_period, settings,
           options) -> Curve:
    check.model(model)
    if getattr(point, "kind", None) != kind:
        raise ValueError(f"point must be a {kind} point (a SpecialPoint of kind {kind!r}), "
                         f"got {getattr(point, 'kind', type(point).__name__)!r}")
    period = check.count("point.period", getattr(point, "period", None), 1, MAX_PERIOD,
                         what="excitation periods")
    state = check.state("point.state", getattr(point, "state", None))
    lo, hi = check.interval("bounds", bounds)
    w_lo, w_hi = check.omega_interval(omega)
    for w in (w_lo, w_hi):
        check.steps(steps_per_period, w, model.harmonics)
    p0, model_at = _parameter(model, parameter)
    d_lo, d_hi = parameter_domain(model, parameter)
    if not (d_lo <= lo and hi < d_hi):
        raise ValueError(f"bounds = {bounds!r} must lie in the domain of {parameter}: "
                         f"[{d_lo:g}, {d_hi:g})")
    own = getattr(point, "model", None)
    if own is not None:  # the point's own value (a point of a load branch carries its load)
        p0 = _parameter(own, parameter)[0]
        differs = _same_model(model, own, parameter)
        if differs:
            raise ValueError(f"the point belongs to another model: its {differs} is "
                             f"{getattr(own, differs)!r}, model's is "
                             f"{getattr(model, differs)!r}")
    elif parameter == "load":
        p0 = point.load
    if not lo <= p0 <= hi:
        raise ValueError(f"the point's {parameter} = {p0:g} lies outside bounds = {bounds!r}")
    if not w_lo <= point.omega <= w_hi:
        raise ValueError(f"the point's Ω = {point.omega:g} lies outside omega = {omega!r}")
    boundary = _grazing_boundary(point) if kind == "grazing" else ""
    g = _TEST_FUNCTIONS[f"grazing:{boundary}" if boundary else kind]
    cfg = ContinuationSettings.resolve(settings, **(CURVE_STEPS | options))
    problem = _curve_problem(_evaluator(model, parameter, model_at, period,
                                        steps_per_period), g)
    x0 = np.append(state, point.omega)
    x0_z = np.append(x0, p0)
    last = {}  # the last accepted point of the run being traced (z = (s, Ω, p))

    def stop(q):
        last["z"] = np.append(q.x, q.lam)
        if not w_lo <= q.x[2] <= w_hi:
            return f"Ω left omega = ({w_lo:g}, {w_hi:g}) at {parameter} = {q.lam:.8g}"
        if q.step < CORNER_STEP:  # creeping: at a grazing corner the steps shrink to nil
            return _corner_message(q, parameter, boundary)
        return None

    def reject(q):
        # a corrected point much farther than the step from the last one has jumped to
        # another curve (Newton across a grazing corner): refuse it, the step shrinks
        prev = last.get("z", x0_z)
        return float(np.linalg.norm(np.append(q.x, q.lam) - prev)) > MAX_JUMP * q.step

    tests = {"cusp": lambda q: float(q.tangent[-1])} if kind == "fold" else None
    runs = []
    for d in (-1.0, 1.0):
        last.clear()
        try:
            runs.append(pseudo_arclength(problem, x0, p0, (lo, hi), cfg, direction=d,
                                         tests=tests, stop=stop, reject=reject,
                                         partial=True))
        except ContinuationError as e:
            raise ValueError(f"the point is not a {kind} orbit of model at Ω = "
                             f"{point.omega:g}, {parameter} = {p0:g}: {e}") from None
    pts = _inside(runs[0].points[::-1] + runs[1].points[1:], w_lo, w_hi)
    special = [CurvePoint("cusp", float(sp.point.x[2]), float(sp.point.lam),
                          "two folds meet: hysteresis on one side only")
               for r in runs for sp in r.special]
    ends = []
    for r, end in zip(runs, (pts[0], pts[-1])):
        corner = None if r.status is Status.BOUND else _corner_message(end, parameter,
                                                                        boundary)
        ends.append(("corner", corner) if corner else
                    ("end", r.message.replace("λ", parameter)))
    for (kind_end, msg), end in zip(ends, (pts[0], pts[-1])):
        special.append(CurvePoint(kind_end, float(end.x[2]), float(end.lam), msg))
    return Curve(model=model, kind=kind, parameter=parameter, period=period,
                 omega=np.array([p.x[2] for p in pts]), values=np.array([p.lam for p in pts]),
                 state=np.array([p.x[:2] for p in pts]),
                 u_max=np.array([p.data.u_max for p in pts]),
                 u_min=np.array([p.data.u_min for p in pts]),
                 multipliers=np.array([multipliers_of(p.data.monodromy) for p in pts]),
                 boundary=boundary, special_points=special,
                 end_reason=f"started towards lower {parameter}: {ends[0][1]}; started "
                            f"towards higher {parameter}: {ends[1][1]}",
                 status=runs[1].status if runs[1].ok else runs[0].status)


MAX_JUMP = 1.5  # a corrected point farther than this × the step from the last is refused


def _inside(pts, w_lo, w_hi):
    """The points without repeats (a start on a bound) and without an end point that left
    the ``omega`` window (the stop test sees it only after the step)."""
    out = [p for i, p in enumerate(pts) if i == 0 or np.any(p.x != pts[i - 1].x)
           or p.lam != pts[i - 1].lam]
    while len(out) > 1 and not w_lo <= out[-1].x[2] <= w_hi:
        out.pop()
    while len(out) > 1 and not w_lo <= out[0].x[2] <= w_hi:
        out.pop(0)
    return out


CORNER_GAP = 1e-4  # an end this close to a flank boundary is a grazing corner
CORNER_STEP = 1e-6  # a curve creeping with steps below this is stopped (at a corner)


def _corner_message(q, parameter, own_boundary=""):
    """At a grazing corner — an extreme of the orbit on a flank boundary (other than the
    curve's own), where the period map is not differentiable — the message that says so;
    else None."""
    gaps = {b: abs(f(q.data)) for b, f in GRAZING_BOUNDARIES.items()
            if b != own_boundary}
    b = min(gaps, key=gaps.get)
    if gaps[b] > CORNER_GAP:
        return None
    return (f"meets the grazing boundary {b} at Ω = {q.x[2]:.8g}, {parameter} = "
            f"{q.lam:.8g}: a corner of the non-smooth system (the period map is not "
            f"differentiable there); the curve beyond it is traced from a special point "
            f"on the other side")


_DOC_OPTIONS = """
    Traced both ways until the parameter leaves ``bounds`` or Ω leaves ``omega``; the
    ends are special points of kind "end" (or "corner" at a grazing corner) with the
    reason.  ``settings``/``options`` as for
    ``frequency_response`` (default steps ``CURVE_STEPS``)."""


def fold_curve(model, point, parameter="load", bounds=(0.0, 5.0), omega=(0.3, 2.5),
               steps_per_period=None, settings=None, **options) -> Curve:
    """The curve of folds, det(M − I) = 0, through the fold ``point`` (a SpecialPoint of
    kind "fold" of a response of ``model``) in (Ω, ``parameter``); cusps located."""
    return _trace(model, point, "fold", parameter, bounds, omega, steps_per_period,
                  settings, options)


def period_doubling_curve(model, point, parameter="load", bounds=(0.0, 5.0),
                          omega=(0.3, 2.5), steps_per_period=None, settings=None,
                          **options) -> Curve:
    """The curve of period doublings, det(M + I) = 0, through the period-doubling
    ``point`` in (Ω, ``parameter``).  In permanent contact the system is linear: the curve
    is vertical in the load at the transition frequencies of Hill's equation."""
    return _trace(model, point, "period-doubling", parameter, bounds, omega,
                  steps_per_period, settings, options)


def grazing_curve(model, point, parameter="load", bounds=(0.0, 5.0), omega=(0.3, 2.5),
                  steps_per_period=None, settings=None, **options) -> Curve:
    """The grazing curve through the grazing ``point`` in (Ω, ``parameter``): u_min = 1
    (the contact-loss boundary), u_min = −1 (the back-flank boundary), or u_max = ±1 —
    whichever the point lies on (``Curve.boundary``)."""
    return _trace(model, point, "grazing", parameter, bounds, omega, steps_per_period,
                  settings, options)


for _f in (fold_curve, period_doubling_curve, grazing_curve):
    _f.__doc__ += _DOC_OPTIONS
