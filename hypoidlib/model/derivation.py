"""SymPy derivation of the hypoid-pair mesh model and generation of ``_generated.py`` (and of
the engine's Runge–Kutta stages ``_rk_stages.py`` from the tableau in ``rk_tableau.py``).

Run ``python -m hypoidlib.model.derivation`` to regenerate the numeric kernels and the stages, and
``python -m hypoidlib.model.derivation --check`` to verify (exit status 1 when one is stale).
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
4. State space ``y = (u, v)`` (solved from the equation of motion), its Jacobian
   ``J = ∂g/∂y`` (variational equations ``Φ' = JΦ``), the sensitivity ∂g/∂Ω at fixed mesh
   phase θ and the load sensitivity ∂g/∂F; the augmented right-hand side (y, Φ, S) by
   matrix algebra, for any number of states.

Code generation: the expressions are printed with SymPy's ``PythonCodePrinter`` (with
``cse`` for shared subexpressions; the harmonic table as the ``IndexedBase`` ``H[row, i]``)
into the slots of the template ``_generated.py.tmpl``.  The Runge–Kutta stages are unrolled
from the exact tableau (its order conditions checked first) into ``_rk_stages.py.tmpl``,
each coefficient the literal of its nearest double, zero ones skipped.

SymPy is imported only here and in ``rk_tableau``: ``import hypoidlib`` never imports it.
"""
from __future__ import annotations

import argparse
import ast
import hashlib
import string
import sys
import textwrap
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from . import rk_tableau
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
def _backlash_function(b):
    """(u, κ_c, f̄): the backlash (dead-zone) function of half-width b with coast/drive
    stiffness ratio κ_c, f(x) = x − b (x > b), κ_c (x + b) (x < −b), 0 between, in its
    nondimensional form f̄(u) = f(b u)/b."""
    x, u = sp.symbols("x u", real=True)
    kappa_c = sp.symbols("kappa_c", positive=True)
    f_dim = sp.Piecewise((x - b, x > b), (kappa_c * (x + b), x < -b), (0, True))
    folded = sp.piecewise_fold(f_dim.subs(x, b * u) / b)
    # Divide each condition by b > 0 (a valid operation on a strict inequality).
    f_bar = sp.Piecewise(*[
        (sp.simplify(ex), cond if cond == True  # noqa: E712
         else cond.func(sp.simplify(cond.lhs / b), sp.simplify(cond.rhs / b)))
        for ex, cond in folded.args])
    return u, kappa_c, f_bar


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

    u, kappa_c, f_bar = _backlash_function(b)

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
    upp, up = sp.Symbol("upp"), sp.Symbol("up")
    lhs_scaled = sp.simplify((m * b * omega_n**2 * upp + c * b * omega_n * up) / (k_mean * b))
    assert sp.simplify(lhs_scaled - (upp + 2 * zeta * up)) == 0
    # The nondimensional equation of motion, in τ-time, with the excitation values at the
    # current phase as symbols: k = k(τ) (stiffness / k_mean) and
    # force = F − e''(τ) + Σ Fa_r cos(rθ + χ_r); the damping group ζ as a symbol.
    zeta_s = sp.Symbol("zeta", real=True)
    k_s, force_s = sp.symbols("k force", real=True)
    U = sp.Function("u", real=True)(tau)
    fn = sp.Function("f", real=True)
    lhs_nd = sp.expand(lhs_scaled.subs(c, 2 * zeta_s * sp.sqrt(k_mean * m)))
    assert lhs_nd == upp + 2 * zeta_s * up
    equation = sp.Eq(lhs_nd.subs({upp: U.diff(tau, 2), up: U.diff(tau)}) + k_s * fn(U),
                     force_s)
    # force as the sum of its nondimensional parts (one harmonic r shown), in phase form,
    # with the nondimensional load F = F_eq/(k_mean b) as a symbol
    F_s = sp.Symbol("F", real=True)
    force_r = F_s + minus_e_dd.subs(to_phase) + ext_term.subs(to_phase)
    # TE: e(t) = b ε cos(r ω_mesh t + ψ) ⇒ −m e''/(k_mean b) = ε (rΩ)² cos(...)
    tt = d["t"]
    e_dim = b * eps_r * sp.cos(r * omega_mesh * tt + psi_r)
    te_force = sp.simplify((-m * e_dim.diff(tt, 2) / (k_mean * b)).subs(tt, tau / omega_n))
    assert sp.simplify(te_force - minus_e_dd.subs(Om, Omega)) == 0
    # The Ω-free TE acceleration per harmonic in phase form: −e'' = Ω² · te_accel.
    te_accel_phase = sp.simplify(minus_e_dd.subs(to_phase) / Om**2)
    assert not te_accel_phase.has(Om)

    return dict(
        dim=d, m=m, c=c, b=b, k_mean=k_mean, omega_mesh=omega_mesh, omega_n=omega_n,
        zeta=zeta, Omega=Omega, F_bar=F_bar, u=u, kappa_c=kappa_c, f_bar=f_bar,
        tau=tau, theta=theta, r=r, Om=Om, alpha_r=alpha_r, phi_r=phi_r, eps_r=eps_r,
        psi_r=psi_r, fa_r=fa_r, chi_r=chi_r,
        k_term=k_term, e_term=e_term, minus_e_dd=minus_e_dd, ext_term=ext_term,
        k_term_phase=k_term.subs(to_phase), e_term_phase=e_term.subs(to_phase),
        minus_e_dd_phase=minus_e_dd.subs(to_phase), ext_term_phase=ext_term.subs(to_phase),
        te_accel_phase=te_accel_phase,
        U=U, f=fn, zeta_s=zeta_s, k_s=k_s, force_s=force_s, equation=equation,
        F_s=F_s, force_r=force_r,
    )


# ----------------------------------------------------------------------------------------
# 4. State space, variational and Ω-sensitivity equations
# ----------------------------------------------------------------------------------------
def first_order_system(equations, coordinates, velocities, tau):
    """Write second-order equations of motion in τ as the first-order system y' = g(y).

    ``coordinates`` pairs each coordinate function q_j(τ) with its position symbol,
    ``velocities`` lists the matching velocity symbols.  Returns ``(y, g)`` with
    y = (positions..., velocities...); g is found by solving the equations for the
    accelerations, so a model with more degrees of freedom takes the same path.
    """
    accelerations = [sp.Symbol(f"a_{j}") for j in range(len(coordinates))]
    to_state = []
    for (q, pos), vel, acc in zip(coordinates, velocities, accelerations):
        to_state += [(q.diff(tau, 2), acc), (q.diff(tau), vel), (q, pos)]
    solved = sp.solve([eq.subs(to_state) for eq in equations], accelerations, dict=True)
    assert len(solved) == 1
    y = sp.Matrix([pos for _, pos in coordinates] + list(velocities))
    g = sp.Matrix(list(velocities) + [solved[0][acc] for acc in accelerations])
    return y, g


def state_space():
    """First-order system y' = g(y, θ; Ω) with y = (u, v), its Jacobian and ∂g/∂Ω|_θ.

    Here ``k`` and ``force = F − e'' + Σ Fa_r cos(...)`` are the values of the excitation
    at the current phase; ``fu`` and ``dfu`` are f(u) and f'(u) on the current contact
    region.  The Ω-derivatives are taken at fixed mesh phase θ = Ωτ, which is what the
    shooting residual over a fixed phase interval [θ0, θ0 + 2πn] needs.

    Also the augmented system (state, variational Φ' = JΦ and a sensitivity S, all in
    τ-time) for the Ω-sensitivity S' = J S + ∂g/∂Ω|_θ − g/Ω and for the load sensitivity
    S' = J S + ∂g/∂F, each as one column vector over ``states`` = (y, vec Φ, S).
    """
    nd = nondimensional_model()
    tau, Om, f = nd["tau"], nd["Om"], nd["f"]
    u, zeta, k, force = nd["u"], nd["zeta_s"], nd["k_s"], nd["force_s"]
    v = sp.Symbol("v", real=True)
    fu, dfu = sp.symbols("fu dfu", real=True)
    dk, dforce = sp.symbols("dk_dOmega dforce_dOmega", real=True)
    y, g_f = first_order_system([nd["equation"]], [(nd["U"], u)], [v], tau)
    n = y.rows
    # Jacobian while f is still a function of u, then f(u) -> fu and f'(u) -> dfu.
    jac = g_f.jacobian(y).subs(sp.Derivative(f(u), u), dfu).subs(f(u), fu)
    g = g_f.subs(f(u), fu)
    # At fixed y and θ, g depends on Ω only through the excitation values k and force.
    dg_dOmega = g.diff(k) * dk + g.diff(force) * dforce
    # ... and on the load F only through force (∂force/∂F from its sum of parts).
    dg_dF = g.diff(force) * sp.diff(nd["force_r"], nd["F_s"])
    Phi = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"p{i}{j}", real=True))
    S = sp.Matrix(n, 1, lambda i, _: sp.Symbol(f"s{i}", real=True))
    # τ-time forms: Φ' = J Φ,  S' = J S + ∂g/∂Ω|_θ − g/Ω (time rescaling τ = θ/Ω).
    variational = jac * Phi
    sensitivity = jac * S + dg_dOmega - g / Om
    sensitivity_load = jac * S + dg_dF
    trace = sp.simplify(jac.trace())
    states = list(y) + list(Phi) + list(S)  # Φ row-major
    augmented = sp.Matrix.vstack(g, variational.reshape(n * n, 1), sensitivity)
    augmented_load = sp.Matrix.vstack(g, variational.reshape(n * n, 1), sensitivity_load)
    return dict(nd=nd, u=u, v=v, zeta=zeta, k=k, force=force, fu=fu, dfu=dfu, dk=dk,
                dforce=dforce, y=y, g=g, jac=jac, dg_dOmega=dg_dOmega, dg_dF=dg_dF,
                Phi=Phi, S=S, variational=variational, sensitivity=sensitivity,
                sensitivity_load=sensitivity_load, trace=trace, states=states,
                augmented=augmented, augmented_load=augmented_load)


# ----------------------------------------------------------------------------------------
# Code generation
# ----------------------------------------------------------------------------------------
TEMPLATE_PATH = Path(__file__).with_name("_generated.py.tmpl")


class _Printer(PythonCodePrinter):
    """Python printer that writes ``math.cos`` etc. (numba-compilable scalars) and small
    integer powers as products (``x*x`` rather than a ``pow`` call); ``H[row, i]`` for
    the indexed harmonic table."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 2 <= int(exp) <= 4:
            b = self.parenthesize(base, 100)
            return "*".join([b] * int(exp))
        return super()._print_Pow(expr, rational=rational)


def _code(expr) -> str:
    return _Printer({"fully_qualified_modules": True}).doprint(expr)


def _num(expr) -> str:
    """Printed expression; a constant as a float literal (uniform numba return types)."""
    expr = sp.sympify(expr)
    return repr(float(expr)) if expr.is_number else _code(expr)


def _temporaries(prefix, exprs):
    """Names for common subexpressions, avoiding every symbol the expressions use."""
    used = set().union(*(sp.sympify(e).free_symbols for e in exprs))
    return sp.numbered_symbols(prefix, exclude=used)


def _body(outputs, labels=None, indent="    "):
    """Function body returning ``outputs``: common subexpressions first, then return
    (one output a line, commented with its label, when ``labels`` are given)."""
    outputs = [sp.sympify(o) for o in outputs]
    temps, reduced = sp.cse(outputs, symbols=_temporaries("x", outputs))
    lines = [f"{indent}{_code(t)} = {_code(e)}" for t, e in temps]
    if labels is None:
        lines.append(f"{indent}return {', '.join(_num(o) for o in reduced)}")
    else:
        lines.append(f"{indent}return (")
        lines += [f"{indent * 2}{_num(o)},  # {label}" for o, label in zip(reduced, labels)]
        lines.append(f"{indent})")
    return "\n".join(lines)


def _arguments(name, args, width=92):
    """The argument list of ``def name(...)``, wrapped with a hanging indent."""
    head = f"def {name}("
    text = textwrap.fill(", ".join(_code(a) for a in args), width=width - 2,
                         initial_indent=" " * len(head), subsequent_indent=" " * 8,
                         break_on_hyphens=False)
    return text[len(head):]


def _check_closed(source):
    """Every name a generated function reads is an argument, a local or a module name."""
    tree = ast.parse(source)
    known = {"float", "range"}
    for node in tree.body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            known.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.FunctionDef):
            known.add(node.name)
        elif isinstance(node, ast.Assign):
            known.update(t.id for t in node.targets if isinstance(t, ast.Name))
    for fn in (n for n in tree.body if isinstance(n, ast.FunctionDef)):
        bound = {a.arg for a in fn.args.args}
        loaded = set()
        for node in ast.walk(fn):
            if isinstance(node, ast.Name):
                (bound if isinstance(node.ctx, ast.Store) else loaded).add(node.id)
        assert loaded <= bound | known, (fn.name, loaded - bound - known)


def _harmonic_table(nd):
    """The harmonic table H[row, i] (column i holds harmonic r = i + 1) as an indexed
    base, and the map from each per-harmonic symbol to its entry."""
    H = sp.IndexedBase("H")
    i = sp.Symbol("i", integer=True, nonnegative=True)
    rows = [nd[name] for name in ("alpha_r", "phi_r", "eps_r", "psi_r", "fa_r", "chi_r")]
    return H, i, {sym: H[row, i] for row, sym in enumerate(rows)}


def _harmonic_sums(sums, harmonics, r, indent="    "):
    """Body of a kernel summing per-harmonic terms over the columns of H.

    ``sums``: (accumulator, mean value, amplitude symbol, per-harmonic term) in return
    order.  Each amplitude guards its group of terms (zero-padded columns are skipped);
    a term that is identically zero leaves its accumulator at the mean value, set once.
    """
    H, i, table = harmonics
    amplitude_row = {sym: entry.indices[0] for sym, entry in table.items()}
    lines = [f"{indent}{_code(acc)} = {_num(mean)}" for acc, mean, _, _ in sums]
    lines.append(f"{indent}for {_code(i)} in range({_code(H)}.shape[1]):")
    lines.append(f"{indent * 2}{_code(r)} = {_code(i)} + 1.0")
    groups = {}
    for acc, _, amp, term in sums:
        if sp.simplify(term) != 0:
            groups.setdefault(amp, []).append((acc, term.xreplace(table)))
    terms = [t for group in groups.values() for _, t in group]
    temporaries = _temporaries("c", terms)
    for amp in sorted(groups, key=amplitude_row.get):
        lines.append(f"{indent * 2}if {_code(table[amp])} != 0.0:")
        temps, reduced = sp.cse([t for _, t in groups[amp]], symbols=temporaries)
        lines += [f"{indent * 3}{_code(t)} = {_code(e)}" for t, e in temps]
        lines += [f"{indent * 3}{_code(acc)} += {_code(e)}"
                  for (acc, _), e in zip(groups[amp], reduced)]
    lines.append(f"{indent}return {', '.join(_code(acc) for acc, _, _, _ in sums)}")
    return "\n".join(lines)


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
    # the augmented kernels' arguments: states, then the excitation and contact values
    exc = [ss["zeta"], ss["k"], ss["force"]]
    contact = [ss["fu"], ss["dfu"]]
    augmented_args = ss["states"] + exc + [ss["dforce"], ss["dk"]] + contact + [Om]
    augmented_load_args = ss["states"] + exc + contact
    for expr, args in ((ss["augmented"], augmented_args),
                       (ss["augmented_load"], augmented_load_args)):
        assert expr.free_symbols <= set(args)
    return dict(
        m_eq=d["m_eq"], F_eq=d["F_eq"], f_bar=f_bar, f_slope=sp.diff(f_bar, u),
        piece={reg: ex for reg, ex in pieces.items()},
        piece_slope={reg: sp.diff(ex, u) for reg, ex in pieces.items()},
        k_term=nd["k_term_phase"], e_term=nd["e_term_phase"],
        minus_e_dd=nd["minus_e_dd_phase"],
        minus_e_dd_dOmega=sp.diff(nd["minus_e_dd_phase"], Om),
        k_term_dOmega=sp.diff(nd["k_term_phase"], Om),
        ext_term=nd["ext_term_phase"], te_accel=nd["te_accel_phase"],
        g=ss["g"], jac=ss["jac"], dg_dOmega=ss["dg_dOmega"], dg_dF=ss["dg_dF"],
        augmented=ss["augmented"], augmented_load=ss["augmented_load"],
        augmented_args=augmented_args, augmented_load_args=augmented_load_args,
        harmonics=_harmonic_table(nd),
        symbols=dict(theta=theta, Om=Om, r=r, u=u, kappa_c=kappa_c,
                     alpha_r=nd["alpha_r"], eps_r=nd["eps_r"], fa_r=nd["fa_r"]),
    )


def _input_hash(ex) -> str:
    """SHA-256 of the derived expressions and the template the file is generated from."""
    keys = ["m_eq", "F_eq", "f_bar", "k_term", "e_term", "minus_e_dd", "minus_e_dd_dOmega",
            "k_term_dOmega", "ext_term", "te_accel", "g", "jac", "dg_dOmega", "dg_dF",
            "augmented", "augmented_load"]
    parts = [sp.srepr(ex[k]) for k in keys]
    parts += [sp.srepr(ex["piece"][r]) for r in (1, 0, -1)]
    parts += [sp.srepr(tuple(ex[k])) for k in ("augmented_args", "augmented_load_args")]
    parts.append(TEMPLATE_PATH.read_text())
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def generate_source() -> str:
    """Return the text of ``_generated.py``: the template with the printed derivation."""
    ex = _derived_expressions()
    sym = ex["symbols"]
    alpha, eps, fa = sym["alpha_r"], sym["eps_r"], sym["fa_r"]
    k, e, med, dmed, dk, ext, te_accel = sp.symbols("k e med dmed dk ext te_accel")
    # k is the stiffness over its mean: 1 + Σ α_r cos(rθ + φ_r)
    excitation = [(k, 1, alpha, ex["k_term"]), (e, 0, eps, ex["e_term"]),
                  (med, 0, eps, ex["minus_e_dd"]), (dmed, 0, eps, ex["minus_e_dd_dOmega"]),
                  (dk, 0, alpha, ex["k_term_dOmega"]), (ext, 0, fa, ex["ext_term"])]
    in_phase = [(k, 1, alpha, ex["k_term"]), (e, 0, eps, ex["e_term"]),
                (te_accel, 0, eps, ex["te_accel"]), (ext, 0, fa, ex["ext_term"])]
    for _, _, _, term in in_phase:
        assert not term.has(sym["Om"])
    piece, slope = ex["piece"], ex["piece_slope"]
    n_aug = ex["augmented"].rows
    labels = [f"{_code(a)}'" for a in ex["augmented_args"][:n_aug]]
    slots = dict(
        input_hash=_input_hash(ex),
        equivalent_mass=_body([ex["m_eq"]]),
        equivalent_force=_body([ex["F_eq"]]),
        backlash=_code(ex["f_bar"]),
        backlash_slope=_code(ex["f_slope"]),
        piece_drive=_num(piece[1]), piece_coast=_num(piece[-1]), piece_gap=_num(piece[0]),
        piece_slope_drive=_num(slope[1]), piece_slope_coast=_num(slope[-1]),
        piece_slope_gap=_num(slope[0]),
        excitation=_harmonic_sums(excitation, ex["harmonics"], sym["r"]),
        excitation_in_phase=_harmonic_sums(in_phase, ex["harmonics"], sym["r"]),
        state_rhs=_body(ex["g"]),
        state_jacobian=_body(ex["jac"]),  # row-major
        state_dOmega=_body(ex["dg_dOmega"]),
        augmented_rhs_args=_arguments("augmented_rhs", ex["augmented_args"]),
        augmented_rhs=_body(ex["augmented"], labels),
        augmented_rhs_load_args=_arguments("augmented_rhs_load", ex["augmented_load_args"]),
        augmented_rhs_load=_body(ex["augmented_load"], labels),
    )
    source = string.Template(TEMPLATE_PATH.read_text()).substitute(slots)
    _check_closed(source)
    return source


# ----------------------------------------------------------------------------------------
# The Runge–Kutta stages: the tableau of rk_tableau unrolled into _rk_stages.py
# ----------------------------------------------------------------------------------------
RK_STAGES_PATH = Path(__file__).parent.parent / "engine" / "_rk_stages.py"
RK_TEMPLATE_PATH = Path(__file__).parent.parent / "engine" / "_rk_stages.py.tmpl"


def _float_tuple(values, indent) -> str:
    """A tuple literal of the doubles of ``values``, wrapped to 88 columns after ``indent``
    characters."""
    import textwrap
    body = textwrap.fill(", ".join(_float(x) for x in values), 88 - indent,
                         subsequent_indent=" " * indent, break_long_words=False)
    return "(" + body + ")"


def _float(a) -> str:
    """A rational tableau entry as the literal of its nearest double (p/q in Python)."""
    a = sp.Rational(a)
    return repr(int(a.p) / int(a.q))


def _terms(row):
    """The non-zero (stage j, coefficient literal) of a tableau row."""
    return [(j, _float(a)) for j, a in enumerate(row) if a != 0]


def _wrapped(text, indent, width=92):
    """``text`` (one statement) broken at its commas, continuing under the first parenthesis."""
    hang = " " * (len(indent) + text.index("(") + 1)
    return textwrap.fill(text, width=width, initial_indent=indent, subsequent_indent=hang,
                         break_on_hyphens=False, break_long_words=False)


def _sum_lines(lead, y, terms, end, width=92):
    """The lines of ``lead`` + y + h * (a * k + …) + ``end`` for [(a, k)], broken before a
    + or −, continued under the first term.  A negative literal a after the first term is
    printed as a subtraction (x − a·k and x + (−a)·k are the same double)."""
    head = f"{lead}{y} + h * ("
    pieces = [f"{terms[0][0]} * {terms[0][1]}"]
    pieces += [f" - {a[1:]} * {k}" if a.startswith("-") else f" + {a} * {k}"
               for a, k in terms[1:]]
    lines, line = [], head + pieces[0]
    for n, piece in enumerate(pieces[1:], 2):
        tail = 1 + len(end) if n == len(pieces) else 0
        if len(line) + len(piece) + tail > width:
            lines.append(line)
            line = " " * len(head) + piece[1:]
        else:
            line += piece
    return lines + [line + ")" + end]


def _combination(n, size):
    """Source of ``_ax{n}``: y + h Σ_j a_j k_j over n stage slopes, componentwise on
    ``size``-tuples (the coefficients are arguments, inlined as constants)."""
    args = ", ".join(f"a{j}, k{j}" for j in range(n))
    lines = [f'@numba.njit(cache=True, inline="always")', f"def _ax{n}(y, h, {args}):",
             f'    """y + h Σ a_j k_j over {n} stage slope(s) ({size}-tuples)."""']
    for i in range(size):
        lead = "    return (" if i == 0 else " " * 12
        lines += _sum_lines(lead, f"y[{i}]", [(f"a{j}", f"k{j}[{i}]") for j in range(n)],
                            ")" if i == size - 1 else ",")
    return "\n".join(lines)


def _rk8_body(A, b, stage_node, switching, indent="    "):
    """Stages of ``rk8`` (region ``reg``) or, ``switching``, of ``rk8_switching`` (the
    region of each stage value): k_i = g8(y + h Σ_j a_ij k_j, …), by ``_ax{n}``."""
    def slope(i, z):
        reg = f"region_of({z}[0], 0.0)" if switching else "reg"
        q = stage_node[i]
        return f"{indent}k{i} = g8({z}, {reg}, K[{q}], F[{q}], D[{q}], P)"

    def combination(row):
        terms = _terms(row)
        args = ", ".join(f"{a}, k{j}" for j, a in terms)
        return f"_ax{len(terms)}(y, h, {args})"

    lines = [slope(0, "y")]
    for i in range(1, A.rows):
        lines.append(_wrapped(f"z = {combination(A.row(i))}", indent))
        lines.append(slope(i, "z"))
    lines.append(_wrapped(f"return {combination(b)}", indent))
    return "\n".join(lines)


def _rk2_sum(lead, y, k, row, end):
    """Lines of y + h Σ_j a_j k_j for one scalar state component, as it was written by hand
    before generation (so that every result stays the same to the bit): one term as
    h * a * k, several as h * (a * k + …)."""
    terms = [(a, f"{k}{j}") for j, a in _terms(row)]
    if len(terms) == 1:
        return [f"{lead}{y} + h * {terms[0][0]} * {terms[0][1]}{end}"]
    return _sum_lines(lead, y, terms, end)


def _rk2_body(A, b, stage_node, indent="    "):
    """Stages of ``rk2``: (a_i, b_i) = g2(u + h Σ_j a_ij a_j, v + h Σ_j a_ij b_j, …)."""
    lines = [f"{indent}a0, b0 = g2(u, v, reg, K[0], F[0], P)"]
    for i in range(1, A.rows):
        q = stage_node[i]
        lead = f"{indent}a{i}, b{i} = g2("
        hang = " " * len(lead)
        lines += _rk2_sum(lead, "u", "a", A.row(i), ",")
        lines += _rk2_sum(hang, "v", "b", A.row(i), ",")
        lines.append(f"{hang}reg, K[{q}], F[{q}], P)")
    lead = f"{indent}return ("
    lines += _rk2_sum(lead, "u", "a", b, ",")
    lines += _rk2_sum(" " * len(lead), "v", "b", b, ")")
    return "\n".join(lines)


def _tableau_text(A, b, c):
    """The tableau c | A over b, in rationals (for the generated module's docstring)."""
    rows = [[str(ci), *[str(a) for a in A.row(i)[:i]]] for i, ci in enumerate(c)]
    rows.append(["", *[str(x) for x in b]])
    width = max(len(x) for r in rows for x in r)
    lines = [f"    {r[0]:>{width}} | " + "  ".join(f"{x:>{width}}" for x in r[1:])
             for r in rows]
    lines.insert(len(c), "    " + "-" * (width + 1) + "+" + "-" * ((width + 2) * len(b)))
    return "\n".join(line.rstrip() for line in lines)


def _rk_input_hash(tableau) -> str:
    """SHA-256 of the tableau (A, b, c) and the template the stages are generated from."""
    parts = [sp.srepr(x) for x in (tableau.A, tableau.B, tableau.C)]
    parts.append(RK_TEMPLATE_PATH.read_text())
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def generate_rk_source() -> str:
    """Return the text of ``_rk_stages.py``: the template with the unrolled stages of the
    tableau in ``rk_tableau`` (after checking it: explicit, c = A·1 and its order)."""
    A, b, c = rk_tableau.A, rk_tableau.B, rk_tableau.C
    assert A.is_lower and all(A[i, i] == 0 for i in range(A.rows)), "not explicit"
    assert A * sp.ones(A.cols, 1) == c, "the nodes are not the row sums of A"
    order = rk_tableau.ORDER
    assert rk_tableau.order_of(A, b, order) == order, "order conditions fail"
    nodes, stage_node = rk_tableau.distinct_nodes(c)
    counts = sorted({len(_terms(A.row(i))) for i in range(1, A.rows)} | {len(_terms(b))})
    slots = dict(
        tableau=_tableau_text(A, b, c),
        input_hash=_rk_input_hash(rk_tableau),
        nodes="(" + ", ".join(_float(x) for x in nodes) + ")",
        stage_node=repr(stage_node),
        tableau_a="(" + ",\n             ".join(
            _float_tuple([A[i, j] for j in range(A.cols)], 14) for i in range(A.rows)) + ")",
        tableau_b=_float_tuple(b, 13),
        tableau_c=_float_tuple(c, 13),
        combinations="\n\n\n".join(_combination(n, 8) for n in counts),
        rk8=_rk8_body(A, b, stage_node, switching=False),
        rk2=_rk2_body(A, b, stage_node),
        rk8_switching=_rk8_body(A, b, stage_node, switching=True),
    )
    source = string.Template(RK_TEMPLATE_PATH.read_text()).substitute(slots)
    _check_closed(source)
    return source


# the generated files and how each is generated
GENERATORS = {GENERATED_PATH.name: generate_source, RK_STAGES_PATH.name: generate_rk_source}


def write(paths=(GENERATED_PATH, RK_STAGES_PATH)) -> None:
    for path in map(Path, paths):
        path.write_text(GENERATORS[path.name]())


def check(path=None) -> bool:
    """True when ``path`` (default: every generated file) equals what the derivation
    generates now; a file is known by its name."""
    if path is None:
        return all(check(p) for p in (GENERATED_PATH, RK_STAGES_PATH))
    path = Path(path)
    return path.exists() and path.read_text() == GENERATORS[path.name]()


def preset_systems() -> dict:
    """{name: GearSystem} of the systems shipped in ``presets``: the seed driveline (with
    constant and with time-varying radii) and the seed pair's two-body system."""
    from . import presets
    from .system import GearSystem
    return {"seed_driveline": presets.seed_driveline(),
            "seed_driveline (time-varying radii)":
                presets.seed_driveline(time_varying_radii=True),
            "seed_hypoid (two bodies)": GearSystem.from_pair(presets.seed_hypoid())}


def check_presets() -> list:
    """Re-derive every preset system (``preset_systems``): Lagrange's equations, their edge
    form checked term by term and the reduced, nondimensional equations
    (``lagrange.reduced_equations``, which raises ArithmeticError on a mismatch).  Returns
    one line per system; raises on the first that fails."""
    from .lagrange import reduced_equations
    lines = []
    for name, system in preset_systems().items():
        red = reduced_equations(system)
        lines.append(f"preset {name}: derived, edge form = Lagrange equations, "
                     f"{2 * len(red.coordinates)} states, F = {red.load:.6g}")
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true",
                   help="exit 1 if regenerating would change a generated file")
    p.add_argument("--path", type=Path, action="append",
                   help=f"a file named {' or '.join(GENERATORS)} (default: both)")
    a = p.parse_args(argv)
    paths = a.path or [GENERATED_PATH, RK_STAGES_PATH]
    if a.check:
        stale = [path for path in paths if not check(path)]
        for path in paths:
            state = "STALE: run python -m hypoidlib.model.derivation" if path in stale \
                else "up to date"
            print(f"{path}: {state}")
        try:
            print("\n".join(check_presets()))
        except (ArithmeticError, ValueError) as exc:
            print(f"a preset system does not derive: {exc}")
            return 1
        return 1 if stale else 0
    write(paths)
    for path in paths:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
