"""Contact laws of a mesh flank: the force beyond the flank against the deflection beyond it
(notebook 11).

With d ≥ 0 the deflection past contact (d = δ/b − 1 on the drive flank, −δ/b − 1 on the
coast flank, in half backlashes) the flank force is g(d) in units of k_m b: f(x) = g(x − 1)
beyond the drive flank, −κ_c g(−x − 1) beyond the coast flank, 0 in the gap.  So f stays
continuous at the flanks (g(0) = 0) and the contact events stay at x = ±1, located as for the
piecewise-linear law.

* ``ContactLaw.linear()``: g(d) = d, the workbook's law (k_m the mesh stiffness);
* ``ContactLaw.power(p)``: g(d) = d^p, p ≥ 1, a Hertzian-type hardening law (p = 3/2 for point
  contact, 10/9 for line contact after Palmgren).  k_m is then the force per half backlash
  at one half backlash past contact;
* ``ContactLaw.table(deflection_m, force_n)``: a force–deflection curve, e.g. from loaded
  tooth contact analysis, in SI units from (0, 0).  It is interpolated by the monotone cubic
  Hermite interpolant (SciPy's PCHIP slopes: C¹, no overshoot) and extended beyond the last
  point with its end slope.

The kernels take ``kernel_data(k_m, b)`` = (code, exponent, knots), the knots (m, 3) rows of
(d, g, g') in half backlashes and k_m b.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from . import validation as check

__all__ = ["ContactLaw", "LAW_CODES"]

LAW_CODES = {"linear": 0, "power": 1, "table": 2}
MAX_TABLE = 10_000


@dataclass(frozen=True)
class ContactLaw:
    """A flank's force–deflection law (module docstring); build it with ``linear``,
    ``power`` or ``table``."""

    kind: str = "linear"
    exponent: float = 1.0
    deflection_m: tuple = ()
    force_n: tuple = ()

    def __post_init__(self):
        kind = check.choice("contact law kind", self.kind, tuple(LAW_CODES))
        if kind == "power":
            e = check.real("contact law exponent", self.exponent, 1.0, 10.0,
                           what="p of g(d) = d^p (at least 1: a finite contact stiffness)")
            object.__setattr__(self, "exponent", float(e))
        if kind == "table":
            d = np.asarray(self.deflection_m, dtype=float)
            f = np.asarray(self.force_n, dtype=float)
            if d.ndim != 1 or f.shape != d.shape or not 3 <= len(d) <= MAX_TABLE:
                raise ValueError(f"contact law table: deflection_m and force_n must be two "
                                 f"lists of the same length, 3 to {MAX_TABLE} points, got "
                                 f"{d.shape} and {f.shape}")
            if not (np.all(np.isfinite(d)) and np.all(np.isfinite(f))):
                raise ValueError("contact law table: deflection_m and force_n must be finite")
            if d[0] != 0.0 or f[0] != 0.0:
                raise ValueError(f"contact law table: the curve starts at contact, (0 m, 0 N)"
                                 f", got ({d[0]!r}, {f[0]!r})")
            if not np.all(np.diff(d) > 0):
                raise ValueError("contact law table: deflection_m must increase strictly")
            if not np.all(np.diff(f) > 0):
                raise ValueError("contact law table: force_n must increase strictly with the "
                                 "deflection (a flank pushes harder the more it deflects)")
            object.__setattr__(self, "deflection_m", tuple(float(x) for x in d))
            object.__setattr__(self, "force_n", tuple(float(x) for x in f))

    @classmethod
    def linear(cls) -> "ContactLaw":
        return cls("linear")

    @classmethod
    def power(cls, exponent) -> "ContactLaw":
        return cls("power", exponent)

    @classmethod
    def table(cls, deflection_m, force_n) -> "ContactLaw":
        return cls("table", 1.0, tuple(deflection_m), tuple(force_n))

    @property
    def code(self) -> int:
        return LAW_CODES[self.kind]

    def knots(self, mesh_stiffness, half_backlash) -> np.ndarray:
        """(m, 3) rows (d, g, g') of the table in half backlashes and k_m b (PCHIP slopes);
        one zero row for the other laws."""
        if self.kind != "table":
            return np.zeros((1, 3))
        from scipy.interpolate import PchipInterpolator
        d = np.asarray(self.deflection_m) / half_backlash
        g = np.asarray(self.force_n) / (mesh_stiffness * half_backlash)
        slope = PchipInterpolator(d, g).derivative()(d)
        return np.column_stack((d, g, slope))

    def g(self, d, mesh_stiffness=1.0, half_backlash=1.0):
        """g(d) (half backlashes in, k_m b out) for d ≥ 0, as the kernels evaluate it."""
        d = np.asarray(d, dtype=float)
        if self.kind == "linear":
            return d.copy()
        if self.kind == "power":
            return np.maximum(d, 0.0) ** self.exponent
        k = self.knots(mesh_stiffness, half_backlash)
        return np.array([law_value(float(x), 2, 1.0, k)[0] for x in d.ravel()]).reshape(
            d.shape)

    def inverse(self, force, mesh_stiffness=1.0, half_backlash=1.0) -> float:
        """The deflection d ≥ 0 with g(d) = force (units of k_m b): the static deflection."""
        force = float(force)
        if self.kind == "linear":
            return force
        if self.kind == "power":
            return force ** (1.0 / self.exponent)
        from scipy.optimize import brentq
        hi = 1.0
        while self.g(hi, mesh_stiffness, half_backlash) < force:
            hi *= 2.0
        return float(brentq(lambda x: float(self.g(x, mesh_stiffness, half_backlash)) - force,
                            0.0, hi, xtol=1e-15, rtol=1e-15))


@numba.njit(cache=True)
def law_value(d, code, exponent, knots):
    """(g(d), g'(d)) of a law (``ContactLaw.code``, its exponent and knots) at d ≥ 0, one
    compiled definition for the kernels and for Python (at d ≤ 0, the contact point: g = 0
    and the slope from the contact side)."""
    if code == 0:
        return d, 1.0
    if d <= 0.0:
        if code == 1:
            return 0.0, 1.0 if exponent == 1.0 else 0.0
        return 0.0, knots[0, 2]
    if code == 1:
        return d ** exponent, exponent * d ** (exponent - 1.0)
    m = knots.shape[0]
    if d >= knots[m - 1, 0]:
        return knots[m - 1, 1] + knots[m - 1, 2] * (d - knots[m - 1, 0]), knots[m - 1, 2]
    lo, hi = 0, m - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if knots[mid, 0] <= d:
            lo = mid
        else:
            hi = mid
    h = knots[hi, 0] - knots[lo, 0]
    t = (d - knots[lo, 0]) / h
    y0, y1, s0, s1 = knots[lo, 1], knots[hi, 1], knots[lo, 2] * h, knots[hi, 2] * h
    t2, t3 = t * t, t * t * t
    val = (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * s0 + (-2 * t3 + 3 * t2) * y1 \
        + (t3 - t2) * s1
    der = ((6 * t2 - 6 * t) * y0 + (3 * t2 - 4 * t + 1) * s0 + (-6 * t2 + 6 * t) * y1
           + (3 * t2 - 2 * t) * s1) / h
    return val, der

