"""Periodic orbits by Newton shooting, with Floquet multipliers and the impact regime.

Solves  H(s) = φ(nT; s) − s = 0  (T = 2π/Ω, n = ``period``) by Newton–Raphson with
∂H/∂s = M − I, the monodromy M from the variational equations (``hypoidlib.engine``),
safeguarded by step halving.  The Floquet multipliers are the eigenvalues of M; since
tr J = −2ζ, μ₁μ₂ = exp(−2ζ nT) exactly (notebook 03).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import validation as check
from ..model.axes import Axis
from .continuation import Evaluation, bordered_newton
from ..engine.integrator import default_start, flow, shooting_map, steps_for
from ..model.mesh import regime_of

__all__ = ["Orbit", "ShootingError", "ShootingProblem", "periodic_orbit", "multipliers_of",
           "is_stable"]

# |μ| within this of 1 is neutral (a bifurcation point itself), not asymptotically stable
NEUTRAL = 1e-9
MAX_PERIOD = 1024  # longest period (in excitation periods) of a shot orbit


class ShootingProblem:
    """The one shooting problem: G(s, λ) = φ(nT; s, λ) − s = 0 for the period-n orbits of
    ``model`` (n = ``period`` excitation periods from mesh ``phase``), λ = Ω
    (``parameter="omega"`` or ``hl.OMEGA``) or the mean load F (``"load"``) at the fixed
    frequency ``omega``.

    ``problem(s, λ)`` evaluates G, G_s = M − I and G_λ = ∂φ/∂λ with the period map as
    data (``continuation.Problem``); ``problem.correct(z, z_pred, t, tol, max_iter)`` is
    the bordered Newton corrector of pseudo-arclength continuation in one compiled call
    (``continuation.SelfCorrecting``; ``engine.shooting_correct``).  Steps per period:
    ``steps_per_period`` or the step policy of ``engine.default_steps`` at each Ω.
    Notebook 03 derives the shooting equations, notebook 04 the continuation."""

    def __init__(self, model, period=1, parameter="omega", omega=None, steps_per_period=None,
                 phase=0.0):
        if isinstance(parameter, Axis):
            parameter = parameter.name
        if parameter not in ("omega", "load"):
            raise ValueError(f"parameter must be 'omega' or 'load' (or their Axis), got "
                             f"{parameter!r}")
        if parameter == "load" and not (omega and omega > 0):
            raise ValueError(f"omega must be > 0 for load continuation, got {omega!r}")
        self.model, self.period, self.parameter = model, int(period), parameter
        self.phase, self.steps_per_period = float(phase), steps_per_period
        self.in_load = parameter == "load"
        self.omega = float(omega) if self.in_load else None
        self.map = shooting_map(model, self.period, self.in_load, omega, steps_per_period,
                                self.phase)
        self.n_states = self.map.n_states
        self._eye = _I2 if self.n_states == 2 else np.eye(self.n_states)
        self._nan = _NAN_EVALUATION if self.n_states == 2 else Evaluation(
            np.full(self.n_states, np.nan), self._eye, np.zeros(self.n_states), None)

    def period_map(self, s, lam, load=None):
        """The ``PeriodMap`` at (s, λ), or None where λ or s is not admissible (λ ≤ 0 for
        Ω, λ < 0 for F, a non-finite state).  ``load``: for λ = Ω, the mean load F to use
        instead of the model's (it enters only the kernel record; the curves of
        ``hypoidlib.curves`` move it as their second parameter)."""
        return self.map(s, lam, load)

    def __call__(self, s, lam) -> Evaluation:
        pm = self.map(s, lam)
        if pm is None:
            return self._nan
        return Evaluation(pm.state - s, pm.monodromy - self._eye, pm.sensitivity, pm)

    def correct(self, z, z_pred, t0, tol, max_iter):
        """Bordered Newton on [G(z); t0·(z − z_pred)] = 0 from z: the map's compiled
        corrector, else ``continuation.bordered_newton``; returns (z, Evaluation,
        iterations) or (None, None, iterations)."""
        own = getattr(self.map, "correct", None)
        if own is None:
            return bordered_newton(self, z, z_pred, t0, tol, max_iter)
        zz, pm, its = own(z, z_pred, t0, tol, max_iter)
        if zz is None:
            return None, None, its
        return zz, Evaluation(pm.state - zz[:-1], pm.monodromy - self._eye, pm.sensitivity,
                              pm), its


_I2 = np.eye(2)
# not admissible: a non-finite residual, so that a corrector fails and the step shortens
_NAN_EVALUATION = Evaluation(np.full(2, np.nan), _I2, np.zeros(2), None)


class ShootingError(RuntimeError):
    """Newton shooting failed; carries where (Ω, period) and why (residual history)."""

    def __init__(self, message, omega=None, period=None, residuals=()):
        super().__init__(message)
        self.omega = omega
        self.period = period
        self.residuals = list(residuals)


def multipliers_of(M: np.ndarray) -> np.ndarray:
    """Eigenvalues of a monodromy matrix sorted by decreasing modulus (complex array); for
    2x2 in closed form, μ = tr/2 ± √((tr/2)² − det)."""
    M = np.asarray(M, dtype=float)
    if M.shape != (2, 2):
        mu = np.linalg.eigvals(M).astype(complex)
        return mu[np.argsort(-np.abs(mu), kind="stable")]
    (a, b), (c, d) = M.tolist()
    half = 0.5 * (a + d)
    disc = complex(half * half - (a * d - b * c)) ** 0.5
    mu = np.array([half + disc, half - disc])
    if mu[0].imag != 0.0 and abs(mu[0].imag) < 1e-300:
        mu = mu.real.astype(complex)
    return mu if abs(mu[0]) >= abs(mu[1]) else mu[::-1]


def is_stable(multipliers) -> bool:
    """max |μ| < 1 − NEUTRAL: a point at a bifurcation, |μ| = 1, is not stable."""
    return bool(np.max(np.abs(multipliers)) < 1.0 - NEUTRAL)


@dataclass
class Orbit:
    """A periodic orbit of period ``period``·T at frequency ratio ``omega``.

    ``state0`` is (u, u') at mesh phase ``phase``; ``u_max``/``u_min`` are located extremes;
    ``residuals`` is the Newton history ‖H(s_j)‖."""

    model: object
    omega: float
    period: int
    state0: np.ndarray
    monodromy: np.ndarray
    multipliers: np.ndarray
    u_max: float
    u_min: float
    residuals: list = field(default_factory=list)
    steps_per_period: int = 0
    phase: float = 0.0

    @property
    def stable(self) -> bool:
        """``is_stable(multipliers)``."""
        return is_stable(self.multipliers)

    @property
    def regime(self) -> str:
        return regime_of(self.u_min, self.u_max)

    @property
    def half_peak_to_peak(self) -> float:
        return 0.5 * (self.u_max - self.u_min)

    @property
    def iterations(self) -> int:
        return len(self.residuals) - 1

    def stroboscopic(self) -> np.ndarray:
        """The orbit's states at its mesh phase, one per excitation period: φ^k(s₀),
        k = 0 … period − 1, an (period, 2) array (a period-n orbit passes the phase at n
        states; notebook 07 draws them)."""
        pts, s = [self.state0], self.state0
        for _ in range(self.period - 1):
            s = flow(self.model, self.omega, s, periods=1, phase=self.phase,
                     steps_per_period=self.steps_per_period or None).state
            pts.append(s)
        return np.array(pts)

    def time_history(self, periods=None, steps_per_period=None):
        """(τ, u, u', k(τ)) over the orbit (``periods`` excitation periods, default its own)."""
        n = self.period if periods is None else check.count("periods", periods, 1,
                                                            check.MAX_PERIODS)
        N = steps_for(self.model, self.omega, check.steps(
            steps_per_period, self.omega, self.model.harmonics) or self.steps_per_period)
        fl = flow(self.model, self.omega, self.state0, periods=n, phase=self.phase,
                  steps_per_period=N, history=True)
        tau, u, du = fl.history.T
        k = getattr(self.model, "response_mesh", self.model).stiffness_at(tau, self.omega)
        return tau, u, du, k

    def __repr__(self):
        mu = ", ".join(f"{m.real:+.6f}{m.imag:+.6f}j" for m in self.multipliers)
        return (f"Orbit(Ω={self.omega:.6g}, period={self.period}, u∈[{self.u_min:.6g}, "
                f"{self.u_max:.6g}], {self.regime}, {'stable' if self.stable else 'unstable'},"
                f" μ=({mu}))")


ZERO_LOAD = ("With no mean load (load = 0) the pair floats in the backlash: the motions "
             "that touch neither flank form a continuum (a multiplier is exactly +1), so "
             "they are not isolated orbits to continue.  Use a small load > 0, or "
             "continue_orbit() from a double-sided impacting orbit (gear rattle) found with "
             "periodic_orbit(..., guess=...)")


def forcing_terms(model, omega):
    """{parameter: size of its forcing term at Ω}: load F, te[r] ε_r (rΩ)²,
    external_force[r] |Fa_r| (to name the parameter behind a start state out of range)."""
    out = {"load": abs(model.load)}
    for r, e in enumerate(model.te):
        out[f"te[{r}]"] = abs(e) * ((r + 1) * omega) ** 2
    for r, f in enumerate(model.external_force):
        out[f"external_force[{r}]"] = abs(f)
    return out


def _check_start(model, omega, s, what):
    """The derived start state ``s`` (``what`` says how it was made) must be finite and
    within STATE_MAX; otherwise a ValueError naming the largest forcing parameter."""
    if np.all(np.isfinite(s)) and np.all(np.abs(s) <= check.STATE_MAX):
        return s
    if not hasattr(model, "te"):  # a system of several states: its meshes' terms differ
        raise ValueError(f"the {type(model).__name__} is forced too hard at Ω = {omega:g}: "
                         f"{what} is {s} (beyond {check.STATE_MAX:g} half backlashes, where "
                         f"the integration would overflow)")
    terms = forcing_terms(model, omega)
    name = max(terms, key=terms.get)
    value = (model.load if name == "load" else
             getattr(model, name.split("[")[0])[int(name[name.index("[") + 1:-1])])
    raise ValueError(
        f"{name} = {value:g} is too large for this model at Ω = {omega:g}: {what} is "
        f"{s} (beyond |u|, |u'| ≤ {check.STATE_MAX:g} half backlashes, where the "
        f"integration would overflow); the forcing terms are "
        + ", ".join(f"{k} {v:.3g}" for k, v in terms.items())
        + f" (coast_ratio {model.coast_ratio:g})")


def _settled_guess(model, omega, N, phase, settle):
    """Initial guess: integrate ``settle`` periods from the static equilibrium 1 + F."""
    s = _check_start(model, omega, default_start(model), "the static equilibrium (1 + F, 0)")
    if settle == 0:
        return s
    fl = flow(model, omega, s, periods=settle, phase=phase, steps_per_period=N)
    return _check_start(model, omega, fl.state, f"the state after settle = {settle} periods "
                        "from the static equilibrium")


MAX_RESTARTS = 3  # a failed Newton step restarts from the iterate integrated onward


def _onward(problem, omega, s, settle):
    """(s, Evaluation, ‖G‖) after integrating ``settle`` periods of the orbit's period
    onward from ``s``: a poor Newton iterate is replaced by where its motion goes."""
    s = flow(problem.model, omega, s, periods=max(settle, 1) * problem.period,
             phase=problem.phase, steps_per_period=problem.steps_per_period).state
    ev = problem(s, omega)
    return s, ev, float(np.linalg.norm(ev.residual))


def _newton_direction(ev, s, r, omega, period, it, residuals):
    """−(M − I)⁻¹ G; where M − I is exactly singular (an iterate whose trajectory stays in
    the gap for the whole period: free flight, v'' + 2ζv' = 0, has the multiplier 1, the
    orbit need not) the least-squares step, which changes the velocity so that the next
    trajectory can reach a flank."""
    try:
        return -np.linalg.solve(ev.jacobian, ev.residual)
    except np.linalg.LinAlgError:
        ds = -np.linalg.lstsq(ev.jacobian, ev.residual, rcond=None)[0]
    if np.any(ds):
        return ds
    raise ShootingError(
        f"Newton shooting at Ω = {omega:.8g} (period {period}): M − I is singular at the "
        f"iterate s = {s} (residual {r:.3e}, iteration {it}) and no least-squares step "
        "exists: the orbits form a continuum there (a multiplier exactly +1, as at F = 0 "
        "in the gap); try another guess", omega, period, residuals)


def _damped_step(problem, omega, s, ds, r, tol):
    """(s, Evaluation, ‖G‖) of the first of s + ds, s + ds/2, … (12 halvings) that reduces
    ‖G‖ (or meets 10 tol), steps beyond the integrable states skipped; None if none."""
    lam = 1.0
    for _ in range(12):
        s_new = s + lam * ds
        lam *= 0.5
        if not (np.all(np.isfinite(s_new)) and np.all(np.abs(s_new) <= check.STATE_MAX)):
            continue
        ev = problem(s_new, omega)
        r_new = float(np.linalg.norm(ev.residual))
        if np.isfinite(r_new) and (r_new < r or r_new <= tol * 10):
            return s_new, ev, r_new
    return None


def periodic_orbit(model, omega, period=1, guess=None, tol=1e-10, max_iter=30,
                   steps_per_period=None, phase=0.0, settle=200) -> Orbit:
    """Periodic orbit of ``period`` excitation periods: damped Newton on the
    ``ShootingProblem`` G(s) = φ(nT; s) − s at this Ω, G_s = M − I (notebook 03).

    ``guess``: (u, u') at phase ``phase``; default: the state after ``settle`` periods of
    integration from the static equilibrium.  Converged when ‖G‖ ≤ tol·max(1, ‖s‖).  A
    step that reduces ‖G‖ by no halving restarts Newton from the iterate integrated
    ``settle`` periods onward (``MAX_RESTARTS`` times).  Raises ``ShootingError`` (with
    the residual history) when Newton fails.
    """
    check.model(model, systems=True)
    omega = check.omega(omega)
    period = check.count("period", period, 1, MAX_PERIOD, what="excitation periods")
    tol = check.real("tol", tol, 1e-15, 1e-3, what="Newton tolerance (relative)")
    max_iter = check.count("max_iter", max_iter, 1, 1000)
    phase = check.real("phase", phase, what="mesh phase [rad]")
    settle = check.count("settle", settle, 0, check.MAX_PERIODS, what="periods")
    steps_per_period = check.steps(steps_per_period, omega, model.harmonics)
    N = steps_for(model, omega, steps_per_period)
    problem = ShootingProblem(model, period, phase=phase, steps_per_period=N)
    s = _settled_guess(model, omega, N, phase, settle) if guess is None else \
        check.state("guess", guess, n=model.n_states)
    ev = problem(s, omega)
    r = float(np.linalg.norm(ev.residual))
    residuals, restarts = [r], 0
    for it in range(max_iter + 1):
        scale = float(np.linalg.norm(s))
        if not (math.isfinite(r) and math.isfinite(scale)):
            raise ShootingError(
                f"Newton shooting at Ω = {omega:.8g} (period {period}): the residual is not "
                f"finite at iteration {it} (the trajectory overflowed from s = {s})",
                omega, period, residuals)
        if r <= tol * max(1.0, scale):
            break
        if it == max_iter:
            raise ShootingError(
                f"Newton shooting did not converge at Ω = {omega:.8g} (period {period}) in "
                f"{max_iter} iterations: residual {r:.3e} > tol {tol:.1e}",
                omega, period, residuals)
        ds = _newton_direction(ev, s, r, omega, period, it, residuals)
        step = _damped_step(problem, omega, s, ds, r, tol)
        if step is None and restarts == MAX_RESTARTS:
            raise ShootingError(
                f"Newton shooting at Ω = {omega:.8g} (period {period}): no step reduces the "
                f"residual {r:.3e} (iteration {it}), also after integrating onward "
                f"{MAX_RESTARTS} times ({max(settle, 1) * period} periods each): the motion "
                "settles elsewhere, so an orbit of this period here is unstable or absent; "
                "a guess close to it (from continuation: frequency_response) finds it",
                omega, period, residuals)
        if step is None:  # a poor iterate: integrate onward and retry
            restarts += 1
            step = _onward(problem, omega, s, settle)
        s, ev, r = step
        residuals.append(r)
    return _orbit(problem, omega, s, ev.data.monodromy, residuals)


def _orbit(problem, omega, s, monodromy, residuals) -> Orbit:
    """The converged orbit with its multipliers and located extremes; a floating motion
    with μ ≈ +1 (no mean load) is refused."""
    model, period, phase, N = (problem.model, problem.period, problem.phase,
                               problem.steps_per_period)
    ext = flow(model, omega, s, periods=period, phase=phase, steps_per_period=N,
               record_from=0)
    mu = multipliers_of(monodromy)
    if regime_of(ext.u_min, ext.u_max) == "floating" and abs(mu[0] - 1.0) < 1e-6:
        raise ShootingError(
            f"periodic_orbit at Ω = {omega:.8g} (period {period}) found a motion that touches "
            f"neither flank (u in [{ext.u_min:.6g}, {ext.u_max:.6g}]) with a multiplier "
            f"μ = {mu[0].real:.9g} ≈ +1 at load = {model.load:g}: not an isolated orbit.  "
            f"{ZERO_LOAD}", omega, period, residuals)
    return Orbit(model=model, omega=omega, period=period, state0=s.copy(),
                 monodromy=monodromy, multipliers=mu,
                 u_max=ext.u_max, u_min=ext.u_min, residuals=residuals,
                 steps_per_period=N, phase=float(phase))
