"""Equations of motion of a ``GearSystem`` by Lagrange's equations, in SymPy (notebook 11).

With θ_i the rotation of body i,

    T = ½ Σ_i I_i θ̇_i²,
    V = ½ Σ_shafts k (θ_a − θ_b)² + Σ_meshes k_m κ(t) b² Φ(δ/b),
    D = ½ Σ_shafts c (θ̇_a − θ̇_b)² + ½ Σ_meshes c_m δ̇²,
    δ = λ_p θ_p − λ_g θ_g − e(t),

where κ(t) = k(t)/k_m = 1 + Σ α_r cos(r ω_m t + φ_r), e(t) the static TE and Φ the dead-zone
potential, Φ' = f (f(x) = x − 1 beyond the drive flank, κ_c (x + 1) beyond the coast flank, 0
in the gap).  Lagrange's equations with dissipation,

    d/dt ∂T/∂θ̇_i − ∂T/∂θ_i + ∂V/∂θ_i + ∂D/∂θ̇_i = Q_i  (the applied torques),

give I_i θ̈_i + Σ shaft forces ± λ F_m = Q_i with the mesh force F_m = c_m δ̇ + k_m κ b f(δ/b)
acting on the pinion (−λ_p F_m) and the gear (+λ_g F_m).  For two bodies and one mesh,
λ_p/I_p times the pinion's equation minus λ_g/I_g times the gear's eliminates the rigid
rotation and leaves the mesh equation m_eq δ̈ + c_m δ̇ + k_m κ b f(δ/b) = F_eq − m_eq ë with
m_eq = 1/(λ_p²/I_p + λ_g²/I_g) and F_eq = m_eq (λ_p Q_p/I_p − λ_g Q_g/I_g): the workbook's
single-mesh model (notebook 01 derives it by eliminating the angles).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

__all__ = ["dead_zone", "dead_zone_potential", "LagrangeEquations", "equations_of_motion",
           "ReducedEquations", "reduced_equations"]


class dead_zone(sp.Function):
    """f(x; κ_c): x − 1 for x > 1, 0 for |x| ≤ 1, κ_c (x + 1) for x < −1."""

    nargs = 2

    @classmethod
    def eval(cls, x, kappa):
        if x.is_Number and kappa.is_Number:
            return x - 1 if x > 1 else (kappa * (x + 1) if x < -1 else sp.Integer(0))
        return None


class dead_zone_potential(sp.Function):
    """Φ(x; κ_c) with Φ' = f: the mesh's elastic energy per k_m b² (its derivative is all
    Lagrange's equations need)."""

    nargs = 2

    def fdiff(self, argindex=1):
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return dead_zone(*self.args)


def _symbols(system):
    """Symbols of the parts and their values [SI]."""
    sym, val = {}, {}

    def add(key, name, value):
        sym[key] = sp.Symbol(name, positive=True) if value > 0 else sp.Symbol(name, real=True)
        val[sym[key]] = float(value)

    for i, b in enumerate(system.bodies):
        add(("I", i), f"I_{i + 1}", b.inertia)
    for j, s in enumerate(system.shafts):
        add(("k", j), f"k_s{j + 1}", s.stiffness)
        add(("c", j), f"c_s{j + 1}", s.damping)
    for j, m in enumerate(system.meshes):
        for f, label in (("radius_pinion", "lambda_p"), ("radius_gear", "lambda_g"),
                         ("mesh_stiffness", "k_m"), ("damping", "c_m"),
                         ("half_backlash", "b"), ("coast_ratio", "kappa_c")):
            add((f, j), f"{label}{j + 1}" if len(system.meshes) > 1 else label,
                getattr(m, f))
    total = {}
    for t in system.torques:  # several torques on one body add
        i = system.index(t.body)
        total[i] = total.get(i, 0.0) + float(t.value)
    for i, q in sorted(total.items()):
        sym[("Q", i)] = sp.Symbol(f"Q_{i + 1}", real=True)
        val[sym[("Q", i)]] = q
    return sym, val


@dataclass
class LagrangeEquations:
    """The equations of motion of ``system``: ``equations[i]`` = 0 is body i's (SymPy, in
    the angles ``theta[i]``(t)); ``T``, ``V``, ``D`` the kinetic and potential energies and
    the dissipation function, ``stiffness_factor[j]``(t) = κ(t), ``te[j]``(t) = e(t) and
    ``radius_factor[j]``(t) = s(t) of mesh j (λ(t) = λ̄ s(t); 1 for constant radii),
    ``deflection[j]`` its δ; ``values`` {symbol: SI value} of the parameters."""

    system: object
    t: sp.Symbol
    theta: list
    T: sp.Expr
    V: sp.Expr
    D: sp.Expr
    equations: list
    deflection: list
    stiffness_factor: list
    te: list
    values: dict
    symbols: dict
    radius_factor: list = None  # s(t) of each mesh (1 where its radii are constant)

    def engaged(self, flanks=None):
        """The equations with every mesh in contact on its flank of ``flanks`` ("drive":
        f(x) = x − 1, "coast": f(x) = κ_c (x + 1); default all "drive"), at its mean
        stiffness (κ = 1) and mean radii (s = 1), without TE: linear in θ."""
        flanks = self._flanks(flanks)
        contact = {}
        for j, (delta, flank) in enumerate(zip(self.deflection, flanks)):
            x = sp.expand(delta / self.symbols[("half_backlash", j)])
            kappa = self.symbols[("coast_ratio", j)]
            contact[dead_zone(x, kappa)] = x - 1 if flank == "drive" else kappa * (x + 1)
        out = []
        for eq in self.equations:
            eq = eq.subs(contact)
            if eq.has(dead_zone):
                raise ArithmeticError("a mesh's dead zone was not matched to its flank")
            for kf, e, sf in zip(self.stiffness_factor, self.te, self.radius_factor):
                eq = eq.subs(kf, 1).subs(e, 0).subs(sf, 1)
            out.append(sp.expand(eq.doit()))
        return out

    def _flanks(self, flanks):
        n = len(self.system.meshes)
        flanks = ("drive",) * n if flanks is None else tuple(flanks)
        if len(flanks) != n or not set(flanks) <= {"drive", "coast"}:
            raise ValueError(f"flanks must give 'drive' or 'coast' for each of the {n} "
                             f"meshes, got {flanks!r}")
        return flanks

    def linear_matrices(self, flanks=None):
        """(M, C, K): the Jacobians of the engaged equations (``engaged(flanks)``) in θ̈,
        θ̇ and θ (SI); computed once per choice of flanks."""
        flanks = self._flanks(flanks)
        cache = self.__dict__.setdefault("_matrices", {})
        if flanks in cache:
            return cache[flanks]
        eqs = sp.Matrix(self.engaged(flanks))
        acc = [sp.diff(q, self.t, 2) for q in self.theta]
        vel = [sp.diff(q, self.t) for q in self.theta]
        mats = [eqs.jacobian(v) for v in (acc, vel, self.theta)]
        cache[flanks] = tuple(np.array(m.subs(self.values), dtype=float) for m in mats)
        return cache[flanks]

    def mesh_equation(self):
        """(m_eq, F_eq, equation) of a two-body, one-mesh system: the combination
        λ_p/I_p (pinion) − λ_g/I_g (gear) written in δ(t) alone (the rigid rotation
        eliminated, checked), divided by λ_p²/I_p + λ_g²/I_g: m_eq δ̈ + c_m δ̇ +
        k_m κ b f(δ/b) − F_eq + m_eq ë = 0, with m_eq and F_eq as SymPy expressions."""
        m = self.system.meshes[0]
        p, g = self.system.index(m.pinion), self.system.index(m.gear)
        s = self.symbols
        lp, lg = s[("radius_pinion", 0)], s[("radius_gear", 0)]
        ip, ig = s[("I", p)], s[("I", g)]
        t = self.t
        delta = sp.Function("delta")(t)
        combo = lp / ip * self.equations[p] - lg / ig * self.equations[g]
        # θ_p in terms of δ and θ_g: δ = λ_p θ_p − λ_g θ_g − e(t)
        theta_p = (delta + lg * self.theta[g] + self.te[0]) / lp
        combo = combo.subs(self.theta[p], theta_p).doit()
        combo = sp.expand(sp.simplify(combo / (lp ** 2 / ip + lg ** 2 / ig)))
        if combo.has(self.theta[g]):
            raise ArithmeticError("the mesh equation still holds the gear's angle: the rigid "
                                  "rotation was not eliminated")
        acc = sp.diff(delta, t, 2)
        m_eq = sp.simplify(sp.diff(combo, acc))
        rest = combo.subs({acc: 0}).subs({sp.diff(delta, t): 0})
        rest = rest.replace(dead_zone, lambda x, kappa: 0).subs(sp.diff(self.te[0], t, 2), 0)
        f_eq = sp.simplify(-rest)
        return m_eq, f_eq, sp.Eq(combo, 0)

    def mesh_model(self):
        """The single-mesh ``Model`` of a two-body system (see ``mesh_equation``):
        ζ = c_m/(2√(k_m m_eq)), F = F_eq/(k_m b), ε_r = e_r/b, α_r, κ_c."""
        m = self.system.meshes[0]
        if m.time_varying_radii:
            raise ValueError(f"mesh {m.name!r}: radius_variation makes the moment arms vary "
                             "in time, which the single-mesh Model does not carry: use "
                             "hl.SystemModel(system)")
        m_eq, f_eq, _ = self.mesh_equation()
        m_eq, f_eq = float(m_eq.subs(self.values)), float(f_eq.subs(self.values))
        zeta = m.damping / (2.0 * np.sqrt(m.mesh_stiffness * m_eq))
        if f_eq < 0:
            raise ValueError(f"mesh {m.name!r}: the torques load the coast flank (F_eq = "
                             f"{f_eq:.6g} N < 0); the single-mesh Model carries its mean load "
                             "on the drive flank: reverse the torques (and use coast_ratio "
                             "for the flank's stiffness)")
        if not zeta < 1.0:
            raise ValueError(f"mesh {m.name!r}: damping c_m = {m.damping:g} N s/m gives the "
                             f"damping ratio ζ = c_m/(2√(k_m m_eq)) = {zeta:.4g} ≥ 1 on the "
                             "mesh mode (overdamped); the Model needs ζ < 1")
        return m.model(zeta, f_eq / (m.mesh_stiffness * m.half_backlash))


@lru_cache(maxsize=64)
def equations_of_motion(system) -> LagrangeEquations:
    """Lagrange's equations of ``system`` (a ``GearSystem``): see the module docstring.
    Derived once per system (cached: the result is shared, read it only)."""
    t = sp.Symbol("t", real=True)
    sym, val = _symbols(system)
    theta = [sp.Function(f"theta_{i + 1}")(t) for i in range(len(system.bodies))]
    dth = [sp.diff(q, t) for q in theta]
    T = sum(sp.Rational(1, 2) * sym[("I", i)] * dth[i] ** 2 for i in range(len(theta)))
    V = sp.Integer(0)
    D = sp.Integer(0)
    for j, s in enumerate(system.shafts):
        a, b = system.index(s.a), system.index(s.b)
        V += sp.Rational(1, 2) * sym[("k", j)] * (theta[a] - theta[b]) ** 2
        D += sp.Rational(1, 2) * sym[("c", j)] * (dth[a] - dth[b]) ** 2
    deflections, factors, tes, radii = [], [], [], []
    for j, m in enumerate(system.meshes):
        p, g = system.index(m.pinion), system.index(m.gear)
        kf = sp.Function(f"kappa_{j + 1}" if len(system.meshes) > 1 else "kappa")(t)
        e = sp.Function(f"e_{j + 1}" if len(system.meshes) > 1 else "e")(t)
        lp, lg = sym[("radius_pinion", j)], sym[("radius_gear", j)]
        b, km = sym[("half_backlash", j)], sym[("mesh_stiffness", j)]
        # time-varying radii λ(t) = λ̄ s(t) (model.kinematics): one factor s(t) on both
        sf = sp.Function(f"s_{j + 1}" if len(system.meshes) > 1 else "s")(t) \
            if m.time_varying_radii else sp.Integer(1)
        delta = sf * (lp * theta[p] - lg * theta[g]) - e
        V += km * kf * b ** 2 * dead_zone_potential(delta / b, sym[("coast_ratio", j)])
        D += sp.Rational(1, 2) * sym[("damping", j)] * sp.diff(delta, t) ** 2
        deflections.append(delta)
        factors.append(kf)
        tes.append(e)
        radii.append(sf)
    eqs = []
    for i, q in enumerate(theta):
        Q = sym.get(("Q", i), sp.Integer(0))
        eq = sp.diff(sp.diff(T, dth[i]), t) - sp.diff(T, q) + sp.diff(V, q) \
            + sp.diff(D, dth[i]) - Q
        eqs.append(sp.expand(eq))
    return LagrangeEquations(system, t, theta, T, V, D, eqs, deflections, factors, tes, val,
                             sym, radii)


@dataclass
class ReducedEquations:
    """The equations of a tree-shaped ``GearSystem`` with one mesh in its deformation
    coordinates (the rigid rotation removed; notebook 11): with q = E θ the n − 1 edge
    coordinates (the mesh's q₀ = λ_p θ_p − λ_g θ_g = (δ + e)/s first, then each shaft's twist
    θ_a − θ_b), Lagrange's equations are M θ̈ + Eᵀ F_e = Q with the edge forces F_e (the
    mesh force c_m δ̇ + k_m κ b f(δ/b), the shaft torques c q̇ + k q), so that

        q̈ + A F_e(q, q̇, t) = E M⁻¹ Q − e₀ ë,   A = E M⁻¹ Eᵀ

    (checked against the derived equations symbolically).  On the mesh mode
    (ω_n² = k_m A₀₀, the pinion and gear alone: A₀₀ = λ_p²/I_p + λ_g²/I_g) with
    x_i = q_i/L_i (L₀ = b, L_s = b √(A_ss/A₀₀)) and τ = ω_n t,

        x'' + C̃ x' + K̃ x + a κ(τ) f(x₀) = F ĝ + e₀ (−ε''(τ)),

    C̃ = D⁻¹AĈD/ω_n, K̃ = D⁻¹AK̂D/ω_n² (shafts only), a = D⁻¹A e₀ k_m b/ω_n² (a₀ = 1);
    F = the mean mesh force/(k_m b) and ĝ the direction of D⁻¹E M⁻¹Q/ω_n² per unit F.
    With time-varying radii (s(τ) = 1 + Σ β_r cos(rΩτ + ψ_r), ``radius_variation``,
    ``radius_phase``) the mesh force is s F̂ on every row (its moment arm), and the mesh
    row is written in x₀ = δ/b (``deflection_equation``):

        x₀'' = s (F ĝ₀ − shafts) − s² (a₀ κ f + C̃₀₀ x₀') + 2 (s'/s)(x₀' + ε')
               + (s''/s − 2 s'²/s²)(x₀ + ε) − ε''.

    ``E``, ``A`` are SymPy matrices in the parts' symbols; the other fields floats."""

    E: sp.Matrix
    A: sp.Matrix
    coordinates: tuple      # names of q_i
    lengths: np.ndarray     # L_i [m or rad]
    omega_n: float          # [rad/s]
    damping: np.ndarray     # C̃
    stiffness: np.ndarray   # K̃
    mesh_column: np.ndarray  # a
    load: float             # F
    load_direction: np.ndarray  # ĝ
    zeta: float             # of the mesh mode: c_m A₀₀/(2 ω_n)
    radius_variation: tuple = ()  # β_r of s(τ) (empty: constant radii)
    radius_phase: tuple = ()      # ψ_r

    def deflection_equation(self):
        """The mesh row in the deflection δ = s(t) q₀ − e(t) itself (what the kernel
        integrates, so that contact stays at δ = ±b): q̈₀ = R₀ − A₀₀ s F̂ (R₀ the load and the
        shafts' share, F̂ = c_m δ̇ + k_m κ b f the contact force) rewritten for δ̈, a SymPy
        Eq.  The λ̇ terms are those in ṡ and s̈."""
        t = sp.Symbol("t", real=True)
        delta, e, sf = (sp.Function(n)(t) for n in ("delta", "e", "s"))
        R0, A00, F = sp.symbols("R_0 A_00 Fhat", real=True)
        q0 = (delta + e) / sf
        acc = sp.diff(delta, t, 2)
        rhs = sp.solve(sp.Eq(sp.diff(q0, t, 2), R0 - A00 * sf * F), acc)[0]
        return sp.Eq(acc, sp.collect(sp.expand(rhs), [R0, F, sp.diff(delta, t)]))


def reduced_equations(system) -> ReducedEquations:
    """``ReducedEquations`` of ``system`` (a ``GearSystem`` whose parts form a tree — as
    many shafts and meshes as bodies less one — with one mesh); a ValueError otherwise."""
    if len(system.meshes) != 1:
        raise ValueError(f"meshes: the reduced (nonlinear) equations take one mesh, got "
                         f"{len(system.meshes)}: several meshes excite at different mesh "
                         "frequencies, so the forcing is not periodic in one Ω")
    edges = len(system.shafts) + len(system.meshes)
    if edges != len(system.bodies) - 1:
        raise ValueError(f"shafts: the parts must form a tree (shafts + meshes = bodies − 1 "
                         f"= {len(system.bodies) - 1}), got {edges}: a loop of parts has no "
                         "independent deformation coordinates")
    return _reduced(system)


@lru_cache(maxsize=64)
def _reduced(system):
    le = equations_of_motion(system)
    s, t, th = le.symbols, le.t, le.theta
    n = len(th)
    M = sp.diag(*[s[("I", i)] for i in range(n)])
    mesh = system.meshes[0]
    lp, lg = s[("radius_pinion", 0)], s[("radius_gear", 0)]
    sf = le.radius_factor[0]
    # the mesh's edge coordinate at the mean radii: δ = s(t) q₀ − e(t)
    delta = lp * th[system.index(mesh.pinion)] - lg * th[system.index(mesh.gear)]
    rows = [[sp.diff(delta, q) for q in th]]
    names = [f"mesh {system.meshes[0].name!r} (δ/b)"]
    for j, sh in enumerate(system.shafts):
        a, b = system.index(sh.a), system.index(sh.b)
        rows.append([1 if i == a else (-1 if i == b else 0) for i in range(n)])
        names.append(f"shaft {sh.name!r} twist")
    E = sp.Matrix(rows)
    q = E * sp.Matrix(th)
    qd = q.diff(t)
    b_, km, cm = s[("half_backlash", 0)], s[("mesh_stiffness", 0)], s[("damping", 0)]
    fe = [sf * (cm * sp.diff(le.deflection[0], t) + km * le.stiffness_factor[0] * b_
                * dead_zone(le.deflection[0] / b_, s[("coast_ratio", 0)]))]
    fe += [s[("c", j)] * qd[j + 1] + s[("k", j)] * q[j + 1] for j in range(len(system.shafts))]
    Q = sp.Matrix([s.get(("Q", i), 0) for i in range(n)])
    acc = sp.Matrix([sp.diff(x, t, 2) for x in th])
    residual = M * acc + E.T * sp.Matrix(fe) - Q - sp.Matrix(le.equations)
    if any(sp.expand(sp.expand_func(r).doit()) != 0 for r in residual):
        raise ArithmeticError("the edge form M θ̈ + Eᵀ F_e = Q differs from the derived "
                              "Lagrange equations")
    A = sp.simplify(E * M.inv() * E.T)
    val = le.values
    An = np.array(A.subs(val), dtype=float)
    En = np.array(E.subs(val), dtype=float)
    Mi = np.diag(1.0 / np.array([val[s[("I", i)]] for i in range(n)]))
    Qn = np.array(Q.subs(val), dtype=float).ravel()
    omega_n = float(np.sqrt(val[km] * An[0, 0]))
    L = val[b_] * np.sqrt(np.diag(An) / An[0, 0])
    D, Di = np.diag(L), np.diag(1.0 / L)
    Ch = np.diag([val[cm]] + [val[s[("c", j)]] for j in range(len(system.shafts))])
    Kh = np.diag([0.0] + [val[s[("k", j)]] for j in range(len(system.shafts))])
    g = Di @ En @ Mi @ Qn / omega_n ** 2
    a = Di @ An[:, 0] * val[km] * val[b_] / omega_n ** 2
    Kt = Di @ An @ Kh @ D / omega_n ** 2
    # the static state: K̃ x + a (x₀ − 1) = g, so F = x₀ − 1 (the mean mesh force / k_m b)
    F = float(np.linalg.solve(Kt + np.outer(a, np.eye(len(a))[0]), g + a)[0] - 1.0)
    return ReducedEquations(
        E=E, A=A, coordinates=tuple(names), lengths=L, omega_n=omega_n,
        damping=Di @ An @ Ch @ D / omega_n, stiffness=Kt, mesh_column=a, load=F,
        load_direction=g / F if F != 0 else np.zeros_like(g),
        zeta=float(val[cm] * An[0, 0] / (2 * omega_n)),
        radius_variation=tuple(mesh.radius_variation) if mesh.time_varying_radii else (),
        radius_phase=tuple(mesh.radius_phase) if mesh.time_varying_radii else ())
