"""SymPy derivation of the hypoid-pair mesh model and generation of ``_generated.py``.

Run ``python -m hypoidlib.derivation`` to regenerate the numeric kernels, and
``python -m hypoidlib.derivation --check`` to verify (exit status 1 when they are stale).
Notebook ``01_model_derivation.ipynb`` displays every step.

Derivation, in brief (all steps are carried out symbolically below, nothing typed in):

1. Torsional equations of motion of pinion and gear (seed):
   ``I_p θp'' + r_p W = T_p`` and ``I_g θg'' − r_g W = −T_g``, with the mesh force
   ``W = c_m δ' + k(t) f(δ)`` along the line of action.
2. LOA displacement ``q = r_p θ_p − r_g θ_g`` and mesh deflection (dynamic transmission
   error, DTE) ``δ = q − e(t)``.  Eliminating the two angles gives
   ``m_eq δ'' + c_m δ' + k(t) f(δ) = F_eq − m_eq e''``.
3. Nondimensionalisation with ``u = δ/b``, ``τ = ω_n t`` and the mesh phase ``θ = Ω τ``:
   ``u'' + 2ζ u' + k(τ) f(u) = F − e''(τ)``.
4. State space ``y = (u, v)``, its Jacobian (variational equations) and the
   sensitivity ∂g/∂Ω at fixed mesh phase θ.

SymPy is imported only here: ``import hypoidlib`` never imports it.
"""
from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

GENERATED_PATH = Path(__file__).with_name("_generated.py")


# ----------------------------------------------------------------------------------------
# 1-2. Dimensional equations of motion and the equivalent single-DOF equation
# ----------------------------------------------------------------------------------------
def dimensional_model():
    """Derive m_eq, F_eq and the DTE equation from the two torsional equations.

    Returns a dict of SymPy objects (symbols, equations and derived expressions) so that
    notebook 01 can display each step.
    """
    t = sp.symbols("t", real=True)
    I_p, I_g, r_p, r_g = sp.symbols("I_p I_g r_bp r_bg", positive=True)
    T_p, T_g, c_m, b = sp.symbols("T_p T_g c_m b", positive=True)
    theta_p = sp.Function("theta_p", real=True)(t)
    theta_g = sp.Function("theta_g", real=True)(t)
    e = sp.Function("e", real=True)(t)
    k = sp.Function("k_m", positive=True)(t)
    f = sp.Function("f", real=True)
    W = sp.Symbol("W", real=True)  # mesh force along the line of action

    eom_pinion = sp.Eq(I_p * theta_p.diff(t, 2) + r_p * W, T_p)
    eom_gear = sp.Eq(I_g * theta_g.diff(t, 2) - r_g * W, -T_g)

    q = r_p * theta_p - r_g * theta_g  # LOA displacement of the rigid bodies
    delta = sp.Function("delta", real=True)(t)  # mesh deflection = DTE = q - e

    # Angular accelerations from the two equations, then q'' = r_p θp'' − r_g θg''.
    acc_p = sp.solve(eom_pinion, theta_p.diff(t, 2))[0]
    acc_g = sp.solve(eom_gear, theta_g.diff(t, 2))[0]
    q_dd = sp.expand(r_p * acc_p - r_g * acc_g)
    # q'' = A - B W: read off the coefficient of W (1/m_eq) and the torque term.
    inv_m_eq = -q_dd.coeff(W)
    m_eq = sp.simplify(1 / inv_m_eq)
    F_eq = sp.simplify((q_dd.subs(W, 0)) * m_eq)

    # DTE equation: δ = q − e  ⇒  m_eq δ'' = m_eq q'' − m_eq e'' = F_eq − W − m_eq e''.
    mesh_force = c_m * delta.diff(t) + k * f(delta)
    dte_equation = sp.Eq(
        m_eq * delta.diff(t, 2) + c_m * delta.diff(t) + k * f(delta),
        sp.simplify(m_eq * (q_dd.subs(W, 0)) - m_eq * e.diff(t, 2)),
    )
    # Check that the DTE equation is the exact consequence of the EOMs: with
    # δ'' = q'' − e'' (q'' from the EOMs, containing W),  m_eq δ'' + W = F_eq − m_eq e''.
    assert sp.simplify(m_eq * (q_dd - e.diff(t, 2)) + W - (F_eq - m_eq * e.diff(t, 2))) == 0
    assert sp.simplify(dte_equation.rhs - (F_eq - m_eq * e.diff(t, 2))) == 0

    balanced = sp.simplify(F_eq.subs(T_g, T_p * r_g / r_p))
    seed_F_eq = T_p / r_p + T_g / r_g
    seed_m_eq = I_p * I_g / (I_g * r_p**2 + I_p * r_g**2)
    assert sp.simplify(m_eq - seed_m_eq) == 0
    return dict(
        t=t, I_p=I_p, I_g=I_g, r_p=r_p, r_g=r_g, T_p=T_p, T_g=T_g, c_m=c_m, b=b,
        theta_p=theta_p, theta_g=theta_g, e=e, k=k, f=f, W=W, q=q, delta=delta,
        eom_pinion=eom_pinion, eom_gear=eom_gear, q_dd=q_dd, m_eq=m_eq, F_eq=F_eq,
        F_eq_balanced=balanced, seed_F_eq=seed_F_eq,
        seed_F_eq_balanced=sp.simplify(seed_F_eq.subs(T_g, T_p * r_g / r_p)),
        mesh_force=mesh_force, dte_equation=dte_equation,
    )


# ----------------------------------------------------------------------------------------
# 3. Nondimensional form
# ----------------------------------------------------------------------------------------
def nondimensional_model():
    """Nondimensionalise the DTE equation: u = δ/b, τ = ω_n t, θ = Ωτ.

    Returns the nondimensional groups (as expressions of the dimensional data), the
    backlash function, the Fourier terms of k, e and −e'' per harmonic r, and a check that
    the dimensional equation divided by k_mean·b is the nondimensional one.
    """
    d = dimensional_model()
    m, c, b = sp.symbols("m_eq c_m b", positive=True)
    k_mean, omega_mesh, F_dim = sp.symbols("k_mean omega_mesh F_eq", positive=True)
    omega_n = sp.sqrt(k_mean / m)
    zeta = sp.simplify(c / (2 * m * omega_n))
    Omega = sp.simplify(omega_mesh / omega_n)
    F_bar = F_dim / (k_mean * b)

    # Backlash (dead-zone) function of half-width b, with coast/drive stiffness ratio κ_c,
    # and its nondimensional form f̄(u) = f(b u)/b.
    x, u = sp.symbols("x u", real=True)
    kappa_c = sp.symbols("kappa_c", positive=True)
    f_dim = sp.Piecewise((x - b, x > b), (kappa_c * (x + b), x < -b), (0, True))
    folded = sp.piecewise_fold(f_dim.subs(x, b * u) / b)
    # Divide each condition by b > 0 (a valid operation on a strict inequality).
    f_bar = sp.Piecewise(*[
        (sp.simplify(ex), cond if cond == True  # noqa: E712
         else cond.func(sp.simplify(cond.lhs / b), sp.simplify(cond.rhs / b)))
        for ex, cond in folded.args])

    # One Fourier harmonic r of stiffness and TE, in the phase variable θ = Ωτ.
    tau, theta = sp.symbols("tau theta", real=True)
    r = sp.symbols("r", positive=True, integer=True)
    Om = sp.symbols("Omega", positive=True)
    alpha_r, phi_r, eps_r, psi_r = sp.symbols("alpha_r phi_r epsilon_r psi_r", real=True)
    fa_r, chi_r = sp.symbols("Fa_r chi_r", real=True)
    k_term = alpha_r * sp.cos(r * Om * tau + phi_r)
    e_term = eps_r * sp.cos(r * Om * tau + psi_r)
    minus_e_dd = sp.simplify(-e_term.diff(tau, 2))  # −e'' per harmonic, an Ω²-scaled force
    ext_term = fa_r * sp.cos(r * Om * tau + chi_r)  # optional constant-amplitude force
    to_phase = {tau: theta / Om}

    # Check: time scaling of the dimensional equation reproduces the nondimensional one.
    # With δ(t) = b u(ω_n t): m δ'' = m b ω_n² u'' = k_mean b u''; c δ' = c b ω_n u'.
    lhs_scaled = sp.simplify((m * b * omega_n**2 * sp.Symbol("upp") + c * b * omega_n
                              * sp.Symbol("up")) / (k_mean * b))
    assert sp.simplify(lhs_scaled - (sp.Symbol("upp") + 2 * zeta * sp.Symbol("up"))) == 0
    # TE: e(t) = b ε cos(r ω_mesh t + ψ) ⇒ −m e''/(k_mean b) = ε (rΩ)² cos(...)
    tt = d["t"]
    e_dim = b * eps_r * sp.cos(r * omega_mesh * tt + psi_r)
    te_force = sp.simplify((-m * e_dim.diff(tt, 2) / (k_mean * b)).subs(tt, tau / omega_n))
    assert sp.simplify(te_force - minus_e_dd.subs(Om, Omega)) == 0

    return dict(
        dim=d, m=m, c=c, b=b, k_mean=k_mean, omega_mesh=omega_mesh, omega_n=omega_n,
        zeta=zeta, Omega=Omega, F_bar=F_bar, u=u, kappa_c=kappa_c, f_bar=f_bar,
        tau=tau, theta=theta, r=r, Om=Om, alpha_r=alpha_r, phi_r=phi_r, eps_r=eps_r,
        psi_r=psi_r, fa_r=fa_r, chi_r=chi_r,
        k_term=k_term, e_term=e_term, minus_e_dd=minus_e_dd, ext_term=ext_term,
        k_term_phase=k_term.subs(to_phase), e_term_phase=e_term.subs(to_phase),
        minus_e_dd_phase=minus_e_dd.subs(to_phase), ext_term_phase=ext_term.subs(to_phase),
    )


# ----------------------------------------------------------------------------------------
# 4. State space, variational and Ω-sensitivity equations
# ----------------------------------------------------------------------------------------
def state_space():
    """First-order system y' = g(y, θ; Ω) with y = (u, v), its Jacobian and ∂g/∂Ω|_θ.

    Here ``k`` and ``force = F − e'' + Σ Fa_r cos(...)`` are the values of the excitation
    at the current phase; ``fu`` and ``dfu`` are f(u) and f'(u) on the current contact
    region.  The Ω-derivatives are taken at fixed mesh phase θ = Ωτ, which is what the
    shooting residual over a fixed phase interval [θ0, θ0 + 2πn] needs.
    """
    nd = nondimensional_model()
    u, v, zeta, k, force, fu, dfu = sp.symbols("u v zeta k force fu dfu", real=True)
    dk, dforce = sp.symbols("dk_dOmega dforce_dOmega", real=True)
    y = sp.Matrix([u, v])
    g = sp.Matrix([v, force - 2 * zeta * v - k * fu])
    # Jacobian: replace f(u) by a function of u to differentiate, then substitute f'.
    F = sp.Function("f")
    g_u = g.subs(fu, F(u))
    jac = g_u.jacobian(y).subs(sp.Derivative(F(u), u), dfu).subs(F(u), fu)
    dg_dOmega = sp.Matrix([0, dforce - dk * fu])
    Phi = sp.Matrix(2, 2, sp.symbols("Phi00 Phi01 Phi10 Phi11", real=True))
    S = sp.Matrix(sp.symbols("S0 S1", real=True))
    # τ-time forms: Φ' = J Φ,  S' = J S + ∂g/∂Ω|_θ − g/Ω (time rescaling τ = θ/Ω).
    Om = nd["Om"]
    variational = jac * Phi
    sensitivity = jac * S + dg_dOmega - g / Om
    trace = sp.simplify(jac.trace())
    return dict(nd=nd, u=u, v=v, zeta=zeta, k=k, force=force, fu=fu, dfu=dfu, dk=dk,
                dforce=dforce, y=y, g=g, jac=jac, dg_dOmega=dg_dOmega, Phi=Phi, S=S,
                variational=variational, sensitivity=sensitivity, trace=trace)


# ----------------------------------------------------------------------------------------
# Code generation
# ----------------------------------------------------------------------------------------
class _Printer(PythonCodePrinter):
    """Python printer that writes ``math.cos`` etc. (numba-compilable scalars) and small
    integer powers as products (``x*x`` rather than a ``pow`` call)."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 2 <= int(exp) <= 4:
            b = self.parenthesize(base, 100)
            return "*".join([b] * int(exp))
        return super()._print_Pow(expr, rational=rational)


def _code(expr) -> str:
    return _Printer({"fully_qualified_modules": True}).doprint(expr)


def _derived_expressions():
    ss = state_space()
    nd = ss["nd"]
    d = nd["dim"]
    theta, Om, r = nd["theta"], nd["Om"], nd["r"]
    u, kappa_c = nd["u"], nd["kappa_c"]
    f_bar = nd["f_bar"]
    pieces = {}
    for ex, cond in f_bar.args:  # classify each piece by a point inside its region
        if cond == True:  # noqa: E712
            pieces[0] = ex
        elif bool(cond.subs(u, 2)):
            pieces[1] = ex
        else:
            pieces[-1] = ex
    return dict(
        m_eq=d["m_eq"], F_eq=d["F_eq"], f_bar=f_bar, f_slope=sp.diff(f_bar, u),
        piece={reg: ex for reg, ex in pieces.items()},
        piece_slope={reg: sp.diff(ex, u) for reg, ex in pieces.items()},
        k_term=nd["k_term_phase"], e_term=nd["e_term_phase"],
        minus_e_dd=nd["minus_e_dd_phase"],
        minus_e_dd_dOmega=sp.diff(nd["minus_e_dd_phase"], Om),
        k_term_dOmega=sp.diff(nd["k_term_phase"], Om),
        ext_term=nd["ext_term_phase"],
        g=ss["g"], jac=ss["jac"], dg_dOmega=ss["dg_dOmega"],
        symbols=dict(theta=theta, Om=Om, r=r, u=u, kappa_c=kappa_c),
    )


def _input_hash(ex) -> str:
    keys = ["m_eq", "F_eq", "f_bar", "k_term", "e_term", "minus_e_dd", "minus_e_dd_dOmega",
            "k_term_dOmega", "ext_term", "g", "jac", "dg_dOmega"]
    text = "\n".join(sp.srepr(ex[k]) for k in keys)
    text += "\n".join(sp.srepr(ex["piece"][r]) for r in (1, 0, -1))
    return hashlib.sha256(text.encode()).hexdigest()


def generate_source() -> str:
    """Return the text of ``_generated.py`` produced from the derivation."""
    ex = _derived_expressions()
    h = _input_hash(ex)
    renames = {"Omega": "Omega", "alpha_r": "H[0, i]", "phi_r": "H[1, i]",
               "epsilon_r": "H[2, i]", "psi_r": "H[3, i]", "Fa_r": "H[4, i]", "chi_r": "H[5, i]",
               "r": "r", "theta": "theta"}

    def harm(expr):
        s = _code(expr)
        for a, b in sorted(renames.items(), key=lambda kv: -len(kv[0])):
            s = _replace_symbol(s, a, b)
        return s

    g, jac, dg = ex["g"], ex["jac"], ex["dg_dOmega"]
    # one cosine per TE harmonic: common subexpressions of e, -e'' and d(-e'')/dOmega
    te_cse = sp.cse([ex["e_term"], ex["minus_e_dd"], ex["minus_e_dd_dOmega"]],
                    symbols=sp.numbered_symbols("c"))
    piece = ex["piece"]
    slope = ex["piece_slope"]
    lines = [
        '"""Numeric kernels of the hypoid mesh model — generated, do not edit.',
        "",
        "Generated by ``python -m hypoidlib.derivation`` from the SymPy derivation in",
        "``hypoidlib/derivation.py`` (see notebook 01_model_derivation.ipynb).",
        '"""',
        "import math",
        "",
        "import numba",
        "",
        f'INPUT_HASH = "{h}"',
        "",
        "",
        "def equivalent_mass(I_p, I_g, r_bp, r_bg):",
        '    """m_eq from eliminating both angles (seed notation)."""',
        f"    return {_code(ex['m_eq'])}",
        "",
        "",
        "def equivalent_force(T_p, T_g, I_p, I_g, r_bp, r_bg):",
        '    """F_eq = m_eq (r_bp T_p/I_p + r_bg T_g/I_g); equals T_p/r_bp when torques balance."""',
        f"    return {_code(ex['F_eq'])}",
        "",
        "",
        "@numba.njit(cache=True)",
        "def backlash(u, kappa_c):",
        '    """Nondimensional dead-zone f(u) of half-width 1, coast/drive stiffness kappa_c."""',
        f"    return {_code(ex['f_bar'])}",
        "",
        "",
        "@numba.njit(cache=True)",
        "def backlash_slope(u, kappa_c):",
        '    """f\'(u), piecewise constant: 1 in drive contact, 0 in the gap, kappa_c in coast."""',
        f"    return float({_code(ex['f_slope'])})",
        "",
        "",
        "@numba.njit(cache=True)",
        "def backlash_piece(u, region, kappa_c):",
        '    """f on a fixed contact region (+1 drive, 0 gap, -1 coast), extended past the kink."""',
        "    if region == 1:",
        f"        return {_code(piece[1])}",
        "    elif region == -1:",
        f"        return {_code(piece[-1])}",
        f"    return {_code(piece[0]) if piece[0] != 0 else '0.0'}",
        "",
        "",
        "@numba.njit(cache=True)",
        "def backlash_piece_slope(region, kappa_c):",
        '    """f\' on a fixed contact region."""',
        "    if region == 1:",
        f"        return {float(slope[1]) if slope[1].is_number else _code(slope[1])}",
        "    elif region == -1:",
        f"        return {_code(slope[-1])}",
        f"    return {float(slope[0])}",
        "",
        "",
        "@numba.njit(cache=True)",
        "def excitation(theta, Omega, H):",
        '    """Excitation at mesh phase theta = Omega*tau, summed over harmonics r = i + 1.',
        "",
        "    H rows (zero-padded to the highest harmonic): alpha_r, phi_r (stiffness),",
        "    epsilon_r, psi_r (static TE / b), Fa_r, chi_r (constant-amplitude force).",
        "    Returns (k, e, -e'', d(-e'')/dOmega, dk/dOmega, external force), the",
        "    Omega-derivatives taken at fixed phase.",
        '    """',
        "    k = 1.0",
        "    e = 0.0",
        "    med = 0.0",
        "    dmed = 0.0",
        "    dk = 0.0",
        "    ext = 0.0",
        "    for i in range(H.shape[1]):",
        "        r = i + 1.0",
        "        if H[0, i] != 0.0:",
        f"            k += {harm(ex['k_term'])}",
        f"            dk += {harm(ex['k_term_dOmega'])}",
        "        if H[2, i] != 0.0:",
        *[f"            {sym} = {harm(val)}" for sym, val in te_cse[0]],
        f"            e += {harm(te_cse[1][0])}",
        f"            med += {harm(te_cse[1][1])}",
        f"            dmed += {harm(te_cse[1][2])}",
        "        if H[4, i] != 0.0:",
        f"            ext += {harm(ex['ext_term'])}",
        "    return k, e, med, dmed, dk, ext",
        "",
        "",
        "@numba.njit(cache=True)",
        "def state_rhs(u, v, zeta, k, force, fu):",
        '    """g(y) = (u\', v\') of u\'\' + 2 zeta u\' + k f(u) = force."""',
        f"    return {_code(g[0])}, {_code(g[1])}",
        "",
        "",
        "@numba.njit(cache=True)",
        "def state_jacobian(zeta, k, dfu):",
        '    """dg/dy = [[J00, J01], [J10, J11]] (variational equations Phi\' = J Phi)."""',
        f"    return {_num(jac[0, 0])}, {_num(jac[0, 1])}, {_code(jac[1, 0])}, {_code(jac[1, 1])}",
        "",
        "",
        "@numba.njit(cache=True)",
        "def state_dOmega(dk_dOmega, dforce_dOmega, fu):",
        '    """dg/dOmega at fixed mesh phase."""',
        f"    return {_num(dg[0])}, {_code(dg[1])}",
        "",
    ]
    return "\n".join(lines)


def _num(expr) -> str:
    return repr(float(expr)) if expr.is_number else _code(expr)


def _replace_symbol(code: str, name: str, new: str) -> str:
    import re
    return re.sub(rf"(?<![\w.\[]){re.escape(name)}(?![\w\[])", new, code)


def write(path: Path = GENERATED_PATH) -> None:
    path.write_text(generate_source())


def check(path: Path = GENERATED_PATH) -> bool:
    """True when ``path`` equals what the derivation generates now."""
    return path.exists() and path.read_text() == generate_source()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true",
                   help="exit 1 if regenerating would change _generated.py")
    p.add_argument("--path", type=Path, default=GENERATED_PATH)
    a = p.parse_args(argv)
    if a.check:
        ok = check(a.path)
        print(f"{a.path}: {'up to date' if ok else 'STALE: run python -m hypoidlib.derivation'}")
        return 0 if ok else 1
    write(a.path)
    print(f"wrote {a.path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
