"""A gear system of several degrees of freedom as a nonlinear model for the engine: the
reduced, nondimensional equations of a ``GearSystem`` (``model.lagrange.reduced_equations``,
notebook 11)

    x'' + C̃ x' + K̃ x + a k(τ) f(x₀) = F ĝ − e₀ ε''(τ),

integrated by the compiled kernel of ``coupled_kernel``.  The state is
y = (u, u', x₁, x₁', …): the mesh deflection u = δ/b first, then each shaft's twist
(scaled by L_s = b √(A_ss/A₀₀), see ``ReducedEquations``) and their τ-derivatives.  Ω is the
mesh frequency over the mesh mode's ω_n = √(k_m A₀₀) (the pinion and gear alone: the Ω of
``GearPair.model()``), F the mean mesh force over k_m b.  ``SystemModel`` brings what
docs/architecture.md §6 asks of a system: ``shooting_map``, ``flow``, ``default_start``,
``harmonics``, ``load``/``replace(load=…)`` and ``response_mesh`` (the pinion–gear mesh
``Model``: its ζ, series and κ_c, for the mesh force w = k(τ) f(u) + 2ζu').
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..model import validation as check
from ..model.mesh import Model
from ..model.system import GearSystem
from ..model.contact import law_value
from .coupled_kernel import CoupledParams, coupled_integrate
from .integrator import H_MAX, MAX_HISTORY, Flow, PeriodMap, default_steps

__all__ = ["SystemModel", "OrbitLoads"]


class OrbitLoads(NamedTuple):
    """An orbit's loads in engineering units (``SystemModel.loads``): the peak-to-peak DTE
    [µm], the (max, min, mean) dynamic mesh force [N], the dynamic factor (peak mesh force
    over the mean load) and per shaft name its (max, min, mean) torque [N m] (means over the
    grid points of the orbit's periods)."""

    dte_pp_um: float
    mesh_force_n: tuple
    dynamic_factor: float
    shaft_torque_nm: dict


@dataclass(frozen=True)
class SystemModel:
    """The nonlinear model of a ``GearSystem`` with one mesh whose parts form a tree
    (``SystemModel(system)``; ``load`` overrides the torques' mean mesh force F = F̄/(k_m b),
    the torques scaled alike).  ``n_states`` = 2 (bodies − 1)."""

    system: object
    load: float = None
    # u is coupled to the other states: no mesh-kernel history of it (grazing curves)
    response_states = None
    # derived from (system, load): not compared (two models are equal when these are)
    reduced: object = field(init=False, repr=False, compare=False)
    response_mesh: Model = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        from ..model.lagrange import reduced_equations  # SymPy: only when a system is built
        if not isinstance(self.system, GearSystem):
            raise TypeError(f"SystemModel.system must be a hypoidlib.GearSystem, got "
                            f"{type(self.system).__name__}")
        red = reduced_equations(self.system)
        if red.load == 0:
            raise ValueError("torques: the applied torques leave the mesh unloaded (F = 0); "
                             "the torques give the direction in which the load acts on the "
                             "bodies, so apply them (load=… then rescales them, down to 0)")
        if not red.load > 0:
            raise ValueError(f"torques: the applied torques load the mesh with F = "
                             f"{red.load:.6g} (mean mesh force / k_m b); the model carries "
                             "its mean load on the drive flank (F > 0): reverse the torques "
                             "(and use coast_ratio for the other flank's stiffness)")
        if not red.zeta < 1.0:
            raise ValueError(f"mesh {self.system.meshes[0].name!r}: damping gives ζ = "
                             f"{red.zeta:.4g} ≥ 1 on the mesh mode (overdamped)")
        load = red.load if self.load is None else check.real("load", self.load, 0.0)
        object.__setattr__(self, "load", float(load))
        object.__setattr__(self, "reduced", red)
        m = self.system.meshes[0]
        mesh = m.model(red.zeta, load)
        knots = m.contact.knots(m.mesh_stiffness, m.half_backlash)
        knots.setflags(write=False)
        object.__setattr__(self, "_knots", knots)
        object.__setattr__(self, "response_mesh", mesh if m.contact.kind == "linear" else
                           LawMesh(mesh, m.contact, knots))
        radius = np.zeros((2, len(red.radius_variation)))
        radius[0], radius[1] = red.radius_variation, red.radius_phase
        radius.setflags(write=False)
        object.__setattr__(self, "_radius", radius)

    @property
    def n_states(self) -> int:
        return 2 * len(self.reduced.coordinates)

    @property
    def coordinates(self) -> tuple:
        """Names of the coordinates x_i (the state holds each and its τ-derivative)."""
        return self.reduced.coordinates

    @property
    def zeta(self) -> float:
        """The damping ratio of the mesh mode (the pinion and gear alone)."""
        return self.reduced.zeta

    @property
    def harmonics(self) -> int:
        """The highest mesh harmonic of the excitation: of k(τ), the TE and s(τ)."""
        return max(self.response_mesh.harmonics, len(self.reduced.radius_variation))

    def harmonic_table(self):
        return self.response_mesh.harmonic_table()

    @property
    def omega_max(self) -> float:
        """The spectral radius of the engaged system's Jacobian over ω_n — its highest
        natural frequency, or a heavy damping's rate — which the step policy resolves as the
        mesh model's resolves 1.  For a contact law other than the
        linear one the mesh enters with its slope g' at d = 3 (1 + d_static), a response
        three times the static deflection (at least the linear law's 1)."""
        cache = self.__dict__.get("_omega_max")
        if cache is None:
            red, m = self.reduced, self.system.meshes[0]
            slope = 1.0
            if m.contact.kind != "linear":
                d = 3.0 * (1.0 + m.contact.inverse(self.load, m.mesh_stiffness,
                                                   m.half_backlash))
                slope = max(1.0, law_value(d, m.contact.code, float(m.contact.exponent),
                                           self._knots)[1])
            nq = len(red.mesh_column)
            jac = np.zeros((2 * nq, 2 * nq))  # the engaged Jacobian: stiffness and damping
            jac[:nq, nq:] = np.eye(nq)
            arm = self.radius_factor_max ** 2  # the mesh force's moment arm, squared
            jac[nq:, :nq] = -(red.stiffness + arm * slope * np.outer(red.mesh_column,
                                                                      np.eye(nq)[0]))
            jac[nq:, nq:] = -red.damping
            jac[nq:, nq] *= arm
            cache = float(np.max(np.abs(np.linalg.eigvals(jac))))
            object.__setattr__(self, "_omega_max", cache)
        return cache

    @property
    def radius_factor_max(self) -> float:
        """The largest s(τ) = λ(τ)/λ̄ bound, 1 + Σ|β_r| (1 for constant radii)."""
        return 1.0 + float(np.sum(np.abs(self.reduced.radius_variation)))

    @property
    def trace(self) -> float:
        """The period mean of tr ∂g/∂y: −tr C̃, with time-varying radii
        −(C̃₀₀ ⟨s²⟩ + Σ_{i≥1} C̃_ii), ⟨s²⟩ = 1 + ½ Σ β_r² (the mesh row's 2s'/s has mean
        zero); Liouville: det M = exp(trace · n T) over n periods."""
        C = self.reduced.damping
        mean_s2 = 1.0 + 0.5 * float(np.sum(np.square(self.reduced.radius_variation)))
        return -float(C[0, 0] * mean_s2 + np.trace(C) - C[0, 0])

    def radius_rate(self, omega) -> float:
        """The fastest rate of the radius terms of the mesh row at Ω: with S = Σ|β_r|,
        max(√(Σ|β_r|(rΩ)²/(1 − S) + 2(Σ|β_r| rΩ)²/(1 − S)²), 2Σ|β_r| rΩ/(1 − S)), bounds
        of √|s''/s − 2s'²/s²| (a stiffness) and |2s'/s| (a damping); 0 for constant radii.
        They grow with Ω, so the step policy resolves them as it resolves ω_max."""
        beta = np.abs(np.asarray(self.reduced.radius_variation, dtype=float))
        if beta.size == 0:
            return 0.0
        r = np.arange(1, beta.size + 1) * omega
        low = 1.0 - float(beta.sum())
        slope = float(np.sum(beta * r)) / low
        return max(math.sqrt(float(np.sum(beta * r * r)) / low + 2.0 * slope ** 2),
                   2.0 * slope)

    def steps(self, omega, steps_per_period=None) -> int:
        """The step policy: the mesh model's, with h_max divided by max(1, ω_max, the
        radius terms' rate at Ω)."""
        if steps_per_period is not None:
            return int(steps_per_period)
        n = default_steps(omega, self.harmonics,
                          H_MAX / max(1.0, self.omega_max, self.radius_rate(omega)))
        if n > check.MAX_STEPS_PER_PERIOD:
            raise ValueError(
                f"Ω = {omega:g} needs {n} steps per period (more than "
                f"{check.MAX_STEPS_PER_PERIOD}) to resolve the system's fastest mode "
                f"({self.omega_max:.4g} ω_n; {self.harmonics} mesh harmonics; the radius "
                f"terms' rate {self.radius_rate(omega):.4g}): a shaft stiffness or damping "
                f"({', '.join(f'{s.name}: k = {s.stiffness:g} N m/rad, c = {s.damping:g}' for s in self.system.shafts)}) "
                "is too large for this mesh; stiffen the model less, or lump the bodies the "
                "shaft joins")
        return n

    def params(self, omega, load=None, sensitivity_to="omega", engaged=False
               ) -> CoupledParams:
        red, law = self.reduced, self.system.meshes[0].contact
        return CoupledParams(red.damping, red.stiffness, red.mesh_column,
                             red.load_direction, float(self.load if load is None else load),
                             float(self.response_mesh.coast_ratio), float(omega),
                             sensitivity_to == "load", bool(engaged), law.code,
                             float(law.exponent), self._knots, self._radius)

    def engaged_monodromy(self, omega) -> np.ndarray:
        """The monodromy over one forcing period of the engaged homogeneous system
        x'' + C̃x' + (K̃ + a e₀ᵀ k(τ))x = 0 (the mesh always on its drive flank; with
        time-varying radii the row scalings and radius terms of ``ReducedEquations``): with
        κ_c = 1 the limit of a response large against the backlash, so where it has a
        multiplier outside the unit circle a large enough run grows without bound."""
        omega = check.omega(omega)
        law = self.system.meshes[0].contact
        if law.kind != "linear":
            raise ValueError(f"the mesh's contact law is {law.kind}: the engaged system is "
                             "linear only for the linear law (a response large against the "
                             "backlash then sees an amplitude-dependent stiffness)")
        n = self.n_states
        y0 = np.zeros(n + n * n)
        y0[n:] = np.eye(n).ravel()
        out = coupled_integrate(0.0, 1, self.steps(omega), y0, n + n * n, 0, False,
                                self.harmonic_table(), self.params(omega, engaged=True))
        return out[0][n:].reshape(n, n)

    def replace(self, **changes) -> "SystemModel":
        """The model at another mean load (``load``; every torque scaled alike)."""
        if set(changes) - {"load"}:
            raise ValueError(f"SystemModel.replace changes only the load (change the parts "
                             f"of the GearSystem for the rest), got "
                             f"{', '.join(sorted(changes))}")
        return SystemModel(self.system, changes.get("load", self.load))

    def default_start(self) -> np.ndarray:
        """The static equilibrium, x' = 0: the mesh carries the mean load, g(u − 1) = F
        (u = 1 + F for the linear law), and the shafts the rest, K̃ x = F ĝ − a F (K̃'s
        first column is zero: the mesh deflection strains no shaft)."""
        red, m = self.reduced, self.system.meshes[0]
        nq = len(red.coordinates)
        x = np.zeros(nq)
        x[0] = 1.0 + m.contact.inverse(self.load, m.mesh_stiffness, m.half_backlash)
        if nq > 1:
            x[1:] = np.linalg.solve(red.stiffness[1:, 1:], (self.load * red.load_direction
                                                            - red.mesh_column * self.load)[1:])
        if not np.max(np.abs(x)) <= check.STATE_MAX:
            j = int(np.argmax(np.abs(x)))
            raise ValueError(f"the static state is beyond |x| ≤ {check.STATE_MAX:g}: "
                             f"{red.coordinates[j]} = {x[j]:.4g} (in units of its scale "
                             f"L = {red.lengths[j]:.4g}): the load F = {self.load:g} on too "
                             "soft a shaft (raise its stiffness or lower the torques)")
        y = np.zeros(2 * nq)
        y[0::2] = x
        return y

    def shooting_map(self, period, in_load, omega, steps_per_period, phase):
        return _CoupledMap(self, period, in_load, omega, steps_per_period, phase)

    def integrate(self, omega, state, periods, nv, phase=0.0, record_from=0,
                  history=False, steps_per_period=None, load=None, sensitivity_to="omega"):
        """The kernel's raw result (no argument checks)."""
        n = self.n_states
        y0 = np.zeros(nv)
        y0[:n] = state
        if nv > n:
            y0[n:n + n * n] = np.eye(n).ravel()
        N = self.steps(omega, steps_per_period)
        out = coupled_integrate(float(phase), int(periods), N, y0, nv, int(record_from),
                                bool(history), self.harmonic_table(),
                                self.params(omega, load, sensitivity_to))
        return out, N

    def flow(self, omega, state, periods=1, phase=0.0, variational=False, sensitivity=False,
             steps_per_period=None, record_from=0, history=False, sensitivity_to="omega",
             locate_events=True) -> Flow:
        """``engine.flow`` of the system: ``state`` of ``n_states`` numbers at mesh phase
        ``phase``; the extremes and history are of the mesh deflection u."""
        omega = check.omega(omega)
        periods = check.count("periods", periods, 1, check.MAX_PERIODS)
        n = self.n_states
        s0 = check.state("state", state, n=n)
        phase = check.real("phase", phase, what="mesh phase [rad]")
        record_from = check.count("record_from", record_from, 0, periods - 1,
                                  what="the first recorded period; periods − 1 at most")
        check.steps(steps_per_period, omega, self.harmonics)
        sensitivity_to = check.choice("sensitivity_to", sensitivity_to, ("omega", "load"))
        for name, v in (("variational", variational), ("sensitivity", sensitivity),
                        ("history", history)):
            check.flag(name, v)
        if not locate_events:
            raise ValueError("locate_events=False is the mesh model's accuracy study only; "
                             "a SystemModel always locates the contact events")
        nv = n + n * n + n if sensitivity else (n + n * n if variational else n)
        (y, umax, umin, poinc, hist, nev), N = self.integrate(
            omega, s0, periods, nv, phase, record_from, history, steps_per_period,
            sensitivity_to=sensitivity_to)
        return Flow(state=y[:n].copy(),
                    monodromy=y[n:n + n * n].reshape(n, n).copy() if nv > n else None,
                    sensitivity=y[n + n * n:].copy() if sensitivity else None,
                    u_max=float(umax), u_min=float(umin), poincare=poinc,
                    history=hist[:, :3] if history else None, events=int(nev),
                    steps_per_period=N)

    def loads(self, omega, state, period=1) -> "OrbitLoads":
        """What the orbit through ``state`` at ``omega`` (``period`` forcing periods) does
        to the parts, in engineering units, from its history on the integration grid:
        DTE peak-to-peak [µm] (δ = b u), the mesh force k_m b (k(τ) f(u) + 2ζu') [N] and
        the dynamic factor (its peak over the mean mesh force F k_m b; NaN at F = 0, no
        mean force; with time-varying radii it is ⟨s F̂⟩ = F that balances the torques, so
        the grid mean of the contact force F̂ differs from F by the correlation of s and
        F̂), and per shaft its
        torque k_s q_s + c_s q̇_s [N m] (q_s = L_s x_s, q̇_s = ω_n L_s x_s')."""
        omega = check.omega(omega)
        state = check.state("state", state, n=self.n_states)
        period = check.count("period", period, 1, 64)
        if period * self.steps(omega) > MAX_HISTORY:
            raise ValueError(f"period = {period}: the history would exceed {MAX_HISTORY} "
                             "samples")
        (_, umax, umin, _, hist, _), _ = self.integrate(
            omega, state, period, self.n_states, history=True)
        m, red = self.system.meshes[0], self.reduced
        scale = m.mesh_stiffness * m.half_backlash
        mesh = self.response_mesh
        tau = hist[:, 0]
        w = scale * mesh.mesh_force(hist[:, 1], hist[:, 2], mesh.stiffness_at(tau, omega))
        torques = {}
        for j, s in enumerate(self.system.shafts, start=1):
            L = red.lengths[j]
            t = s.stiffness * L * hist[:, 1 + 2 * j] \
                + s.damping * red.omega_n * L * hist[:, 2 + 2 * j]
            torques[s.name] = (float(t.max()), float(t.min()), float(np.mean(t[:-1])))
        return OrbitLoads(dte_pp_um=1e6 * m.half_backlash * float(umax - umin),
                          mesh_force_n=(float(w.max()), float(w.min()),
                                        float(np.mean(w[:-1]))),
                          dynamic_factor=float(w.max()) / (self.load * scale)
                          if self.load > 0 else math.nan,
                          shaft_torque_nm=torques)

    def __repr__(self):
        return (f"SystemModel({self.system.name!r}, {self.n_states} states, F={self.load:.6g},"
                f" ζ_mesh={self.zeta:.4g})")


class LawMesh:
    """The response mesh of a ``SystemModel`` whose contact law is not linear: the mesh
    ``Model`` (its ζ, series, κ_c, load) with the mesh force k(τ) f(u) + 2ζu' of the law."""

    def __init__(self, mesh, law, knots):
        self._mesh, self.contact, self._knots = mesh, law, knots

    def __getattr__(self, name):
        return getattr(self._mesh, name)

    def mesh_force(self, u, du, k):
        """w = k(τ) f(u) + 2ζu' with f of the contact law (units of k_m b)."""
        u, du, k = (np.asarray(x, dtype=float) for x in (u, du, k))
        f = np.zeros(np.broadcast(u, du, k).shape)
        uu = np.broadcast_to(u, f.shape)
        c, e, kn, kc = self.contact.code, float(self.contact.exponent), self._knots, \
            self._mesh.coast_ratio
        for i in np.ndindex(f.shape):
            x = float(uu[i])
            f[i] = law_value(x - 1.0, c, e, kn)[0] if x > 1.0 else (
                -kc * law_value(-x - 1.0, c, e, kn)[0] if x < -1.0 else 0.0)
        return k * f + 2.0 * self._mesh.zeta * du


class _CoupledMap:
    """The shooting map of a ``SystemModel`` (no compiled corrector: the generic bordered
    Newton corrects it)."""

    correct = None

    def __init__(self, model, period, in_load, omega, steps_per_period, phase):
        self.model, self.period, self.in_load = model, int(period), bool(in_load)
        self.omega, self.phase, self.steps_per_period = omega, float(phase), steps_per_period
        self.n_states = model.n_states
        self.nv = self.n_states * (self.n_states + 2)

    def __call__(self, s, lam, load=None):
        if not ((lam >= 0 if self.in_load else lam > 0) and np.all(np.isfinite(s))):
            return None
        n = self.n_states
        if self.in_load:
            (y, umax, umin, pc, _, _), _ = self.model.integrate(
                self.omega, s, self.period, self.nv, self.phase, 0, False,
                self.steps_per_period, load=float(lam), sensitivity_to="load")
        else:
            (y, umax, umin, pc, _, _), _ = self.model.integrate(
                float(lam), s, self.period, self.nv, self.phase, 0, False,
                self.steps_per_period, load=load)
        if not math.isfinite(umax):
            return None
        return PeriodMap(y[:n], y[n:n + n * n].reshape(n, n), y[n + n * n:], float(umax),
                         float(umin), pc)
