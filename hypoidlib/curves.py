"""Curves of codimension-one points in two parameters: folds of period-n orbits traced in
(Ω, p) by continuation of their defining system, with the exact non-smooth shooting.

The fold curve solves, for the unknowns (s, Ω) and the second parameter p (``load``,
``zeta``, ``coast_ratio``, ``te[r]``, ``stiffness[r]``),

    φ(nT; s, Ω, p) − s = 0,        det(M(s, Ω, p) − I) = 0,

three equations in four unknowns, continued by the generic pseudo-arclength engine.  The
derivatives of φ in s and Ω are the monodromy and the Ω-sensitivity of the period map; those
in p and all derivatives of det(M − I) are central differences of the period map (one
parameter or state step each).  A **cusp** — where the two folds of a hysteresis loop meet
and the jump ends — is a fold of this curve in p: the p-component of its tangent changes
sign there; it is located by the engine like any fold.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import validation as check
from .continuation import ContinuationSettings, Evaluation, Status, pseudo_arclength
from .engine import kernel_params, period_map, steps_for

__all__ = ["Curve", "fold_curve", "CURVE_PARAMETERS"]

CURVE_PARAMETERS = ("load", "zeta", "coast_ratio", "te[r]", "stiffness[r]")
FD_STEP = 1e-6  # relative step of the central differences


@dataclass
class Curve:
    """Points of a curve of special points in (Ω, ``parameter``): ``omega``, ``values``
    (the second parameter), ``state`` (n, 2); ``special_points``: (kind, Ω, value) with kind
    "cusp"; ``end_reason``/``status`` as for a Branch."""

    model: object
    kind: str
    parameter: str
    period: int
    omega: np.ndarray
    values: np.ndarray
    state: np.ndarray
    special_points: list = field(default_factory=list)
    end_reason: str = ""
    status: Status | None = None

    def __len__(self):
        return len(self.omega)

    def cusps(self):
        return [p for p in self.special_points if p[0] == "cusp"]

    def plot(self, ax=None, x="omega", gear_pair=None, **kw):
        """The curve in (Ω or rpm, parameter); cusps marked ◆."""
        from .plotting import _ax, axis_values
        ax = _ax(ax)
        X = axis_values(self.omega, x, gear_pair)
        ax.plot(X, self.values, **({"color": "k", "lw": 1.2} | kw))
        for kind, w, v in self.cusps():
            ax.plot(axis_values(np.array([w]), x, gear_pair)[0], v, "D", mfc="none", mec="k")
        ax.set_ylabel(self.parameter)
        return ax

    def __repr__(self):
        return (f"Curve({self.kind}, period {self.period}, {len(self)} points, Ω in "
                f"[{self.omega.min():.6g}, {self.omega.max():.6g}], {self.parameter} in "
                f"[{self.values.min():.6g}, {self.values.max():.6g}], "
                f"{len(self.cusps())} cusps, end_reason={self.end_reason!r})")


def _parameter(model, parameter):
    """(current value, model_at) of a scalar ``parameter`` of ``model``: model_at(p) is
    the model with the parameter set to p."""
    if parameter in ("load", "zeta", "coast_ratio"):
        return float(getattr(model, parameter)), \
            lambda p: model.replace(**{parameter: float(p)})
    for name in ("te", "stiffness"):
        if parameter.startswith(name + "[") and parameter.endswith("]"):
            r = check.count(f"{name} harmonic index", int(parameter[len(name) + 1:-1]), 0,
                            len(getattr(model, name)) - 1)

            def at(p, name=name, r=r):
                vals = list(getattr(model, name))
                vals[r] = float(p)
                return model.replace(**{name: vals})
            return float(getattr(model, name)[r]), at
    raise ValueError(f"parameter must be one of {', '.join(CURVE_PARAMETERS)} (r an existing "
                     f"harmonic index), got {parameter!r}")


def _fold_problem(model_at, period, steps_per_period):
    """problem(x = (s0, s1, Ω), p) -> Evaluation of [φ − s; det(M − I)]."""
    I2 = np.eye(2)

    def pm(s, om, p):
        m = model_at(p)
        return period_map(m, kernel_params(m, om), s, period,
                          steps_for(m, om, steps_per_period))

    def det(s, om, p):
        return float(np.linalg.det(pm(s, om, p).monodromy - I2))

    def problem(x, p):
        s, om = x[:2], float(x[2])
        base = pm(s, om, p)
        h = FD_STEP * max(1.0, abs(p))
        dphi_dp = (pm(s, om, p + h).state - pm(s, om, p - h).state) / (2 * h)
        grad = np.empty(4)  # ∂det/∂(s0, s1, Ω, p)
        for j in range(3):
            d = FD_STEP * max(1.0, abs(x[j]))
            xp, xm = x.copy(), x.copy()
            xp[j] += d
            xm[j] -= d
            grad[j] = (det(xp[:2], float(xp[2]), p) - det(xm[:2], float(xm[2]), p)) / (2 * d)
        grad[3] = (det(s, om, p + h) - det(s, om, p - h)) / (2 * h)
        G = np.append(base.state - s, np.linalg.det(base.monodromy - I2))
        Gx = np.zeros((3, 3))
        Gx[:2, :2] = base.monodromy - I2
        Gx[:2, 2] = base.sensitivity
        Gx[2] = grad[:3]
        Glam = np.append(dphi_dp, grad[3])
        return Evaluation(G, Gx, Glam, base)
    return problem


def fold_curve(model, point, parameter="load", bounds=(0.0, 5.0), omega=(0.3, 2.5),
               steps_per_period=None, settings=None, **options) -> Curve:
    """The curve of folds through the fold ``point`` (a SpecialPoint of kind "fold" of a
    frequency response of ``model``) in (Ω, ``parameter``), traced both ways until the
    parameter leaves ``bounds`` or Ω leaves ``omega``; cusps located.  ``settings``/
    ``options`` as for ``frequency_response`` (smaller steps by default)."""
    check.model(model)
    if getattr(point, "kind", None) != "fold":
        raise ValueError(f"point must be a fold (a SpecialPoint of kind 'fold'), got "
                         f"{getattr(point, 'kind', type(point).__name__)!r}")
    lo, hi = check.interval("bounds", bounds)
    w_lo, w_hi = check.omega_interval(omega)
    p0, model_at = _parameter(model, parameter)
    if parameter == "load":
        p0 = point.load  # the fold's own load (a load branch's point carries it)
    if not lo <= p0 <= hi:
        raise ValueError(f"the fold's {parameter} = {p0:g} lies outside bounds = {bounds!r}")
    cfg = ContinuationSettings.resolve(settings, **({"ds": 0.01, "ds_max": 0.05} | options))
    problem = _fold_problem(model_at, point.period, steps_per_period)
    x0 = np.append(point.state, point.omega)

    def leaves_omega(q):
        if not w_lo <= q.x[2] <= w_hi:
            return f"Ω left omega = ({w_lo:g}, {w_hi:g}) at {parameter} = {q.lam:.8g}"
        return None

    tests = {"cusp": lambda q: float(q.tangent[-1])}
    runs = [pseudo_arclength(problem, x0, p0, (lo, hi), cfg, direction=d, tests=tests,
                             stop=leaves_omega, partial=True) for d in (1.0, -1.0)]
    pts = runs[1].points[::-1] + runs[0].points[1:]
    cusps = [("cusp", float(sp.point.x[2]), float(sp.point.lam)) for r in runs
             for sp in r.special]
    return Curve(model=model, kind="fold", parameter=parameter, period=point.period,
                 omega=np.array([p.x[2] for p in pts]), values=np.array([p.lam for p in pts]),
                 state=np.array([p.x[:2] for p in pts]), special_points=cusps,
                 end_reason=f"decreasing {parameter}: {runs[1].message}; increasing "
                            f"{parameter}: {runs[0].message}",
                 status=runs[0].status if runs[0].ok else runs[1].status)

