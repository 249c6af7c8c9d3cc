"""Independent semi-analytic oracle (docs/validation.md §6.10): with constant stiffness each
region is a linear ODE with harmonic forcing and a closed-form solution; a single-sided
period-1 orbit is fixed by the time it leaves contact (u = 1, going down) and its velocity
there, found from continuity after one period.  No numerical integration is involved."""
import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

import hypoidlib as hl

Z = 0.05


class PiecewiseLinear:
    """u'' + 2ζu' + f(u) = F + ε Ω² cos Ωτ, f = u − 1 in contact, 0 in the gap."""

    def __init__(self, F, eps, om, zeta=Z, periods=1):
        """``periods``: the orbit's period in excitation periods (one gap excursion in it)."""
        self.F, self.om, self.z, self.n = F, om, zeta, periods
        self.wd = np.sqrt(1 - zeta**2)
        self.G = eps * om**2
        self.Hc = self.G / (1 - om**2 + 2j * zeta * om)   # contact: y_p = F + Re(Hc e^{iΩτ})
        self.Hg = self.G / (-om**2 + 2j * zeta * om)      # gap: u_p = Fτ/2ζ + Re(Hg e^{iΩτ})

    def contact(self, ta, ua, va, t):
        e = np.exp(1j * self.om * t)
        ea = np.exp(1j * self.om * ta)
        yp, ypa = self.F + (self.Hc * e).real, self.F + (self.Hc * ea).real
        dyp, dypa = (1j * self.om * self.Hc * e).real, (1j * self.om * self.Hc * ea).real
        c1 = (ua - 1) - ypa
        c2 = (va - dypa + self.z * c1) / self.wd
        s = t - ta
        ex, co, si = np.exp(-self.z * s), np.cos(self.wd * s), np.sin(self.wd * s)
        y = yp + ex * (c1 * co + c2 * si)
        dy = dyp + ex * ((-self.z * c1 + self.wd * c2) * co + (-self.z * c2 - self.wd * c1) * si)
        return 1 + y, dy

    def gap(self, ta, ua, va, t):
        k = self.F / (2 * self.z)
        up = lambda t: k * t + (self.Hg * np.exp(1j * self.om * t)).real  # noqa: E731
        dup = lambda t: k + (1j * self.om * self.Hg * np.exp(1j * self.om * t)).real  # noqa: E731
        c2 = -(va - dup(ta)) / (2 * self.z)
        c1 = ua - up(ta) - c2
        ex = np.exp(-2 * self.z * (t - ta))
        return up(t) + c1 + c2 * ex, dup(t) - 2 * self.z * c2 * ex

    def reentry(self, t1, v1):
        """First time after t1 at which the gap solution from (1, v1) returns to u = 1."""
        T = 2 * np.pi / self.om * self.n
        ts = t1 + np.linspace(1e-9, T, 4001 * self.n)
        u, _ = self.gap(t1, 1.0, v1, ts)
        i = np.flatnonzero(u[1:] >= 1.0)[0] + 1
        return brentq(lambda t: self.gap(t1, 1.0, v1, t)[0] - 1.0, ts[i - 1], ts[i],
                      xtol=1e-15, rtol=1e-15)

    def residual(self, p):
        t1, v1 = p
        T = 2 * np.pi / self.om * self.n
        t2 = self.reentry(t1, v1)
        _, v2 = self.gap(t1, 1.0, v1, t2)
        u, v = self.contact(t2, 1.0, v2, t1 + T)
        return [u - 1.0, v - v1]

    def state_at(self, t1, v1, t):
        """(u, u') of the orbit at time t in [t1, t1 + nT)."""
        t2 = self.reentry(t1, v1)
        if t <= t2:
            return self.gap(t1, 1.0, v1, t)
        _, v2 = self.gap(t1, 1.0, v1, t2)
        return self.contact(t2, 1.0, v2, t)


@pytest.mark.parametrize("om", [0.93, 1.0, 1.05])
def test_shooting_equals_the_piecewise_closed_form_orbit(om):
    F, eps = 0.1, 0.02
    orb = hl.periodic_orbit(hl.Model(zeta=Z, load=F, te=[eps]), om)
    assert orb.regime == "single-sided"
    tau, u, du, k = orb.time_history()
    i = np.flatnonzero((u[:-1] > 1) & (u[1:] <= 1))[0]  # leaves contact on the way down
    guess = [tau[i], du[i]]
    pw = PiecewiseLinear(F, eps, om)
    t1, v1 = fsolve(pw.residual, guess, xtol=1e-14)
    assert np.max(np.abs(pw.residual([t1, v1]))) < 1e-12
    T = 2 * np.pi / om
    s = pw.state_at(t1, v1, T)  # phase 0 ≡ τ = T, inside [t1, t1 + T)
    np.testing.assert_allclose(orb.state0, s, atol=1e-10)
    # the gap excursion stays above u = −1 (single-sided) and the located minimum agrees
    ts = np.linspace(t1, pw.reentry(t1, v1), 20001)
    ug, _ = pw.gap(t1, 1.0, v1, ts)
    assert ug.min() > -1
    assert orb.u_min == pytest.approx(ug.min(), abs=1e-8)
