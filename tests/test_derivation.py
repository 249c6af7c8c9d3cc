"""The SymPy derivation and the kernels it generates."""
import math
import subprocess
import sys

import numpy as np
import pytest

from hypoidlib import _generated as gen
from hypoidlib import derivation


def hand_rhs(u, v, theta, omega, zeta, load, kc, H):
    """Independent hand-written evaluation of the canonical equation (DESIGN.md)."""
    r = np.arange(1, H.shape[1] + 1)
    k = 1 + np.sum(H[0] * np.cos(r * theta + H[1]))
    med = np.sum(H[2] * (r * omega) ** 2 * np.cos(r * theta + H[3]))
    ext = np.sum(H[4] * np.cos(r * theta + H[5]))
    f = u - 1 if u > 1 else (kc * (u + 1) if u < -1 else 0.0)
    return v, load + med + ext - 2 * zeta * v - k * f


def test_generated_rhs_equals_hand_written_evaluation():
    # random states (all three regions), phases and parameters; tolerance 1e-12
    rng = np.random.default_rng(1)
    for _ in range(300):
        R = rng.integers(1, 4)
        H = np.zeros((6, R))
        H[0] = rng.uniform(-0.3, 0.3, R) / R
        H[1:4:2] = rng.uniform(-np.pi, np.pi, (2, R))
        H[2] = rng.uniform(-0.2, 0.2, R)
        H[4] = rng.uniform(-0.1, 0.1, R)
        H[5] = rng.uniform(-np.pi, np.pi, R)
        u, v, th = rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(0, 20)
        om, z, F, kc = rng.uniform(0.2, 3), rng.uniform(0, 0.3), rng.uniform(0, 2), \
            rng.uniform(0.2, 3)
        k, e, med, dmed, dk, ext = gen.excitation(th, om, H)
        fu = gen.backlash(u, kc)
        got = gen.state_rhs(u, v, z, k, F + med + ext, fu)
        want = hand_rhs(u, v, th, om, z, F, kc, H)
        assert got == pytest.approx(want, abs=1e-12, rel=1e-12)
        reg = 1 if u > 1 else (-1 if u < -1 else 0)
        assert gen.backlash_piece(u, reg, kc) == pytest.approx(fu, abs=1e-15)


def test_generated_jacobian_and_omega_derivative_match_finite_differences():
    # central differences, 1e-6 relative
    rng = np.random.default_rng(2)
    H = np.array([[0.2, 0.05], [0.3, -1.0], [0.1, 0.03], [0.5, 1.2], [0.0, 0.0], [0, 0]])
    for _ in range(50):
        u = rng.choice([rng.uniform(1.2, 3), rng.uniform(-0.8, 0.8), rng.uniform(-3, -1.2)])
        v, th, om, z, F, kc = rng.uniform(-1, 1), rng.uniform(0, 10), rng.uniform(0.3, 2.5), \
            0.05, 0.3, 1.7

        def g(u_, v_, om_):
            k, e, med, dmed, dk, ext = gen.excitation(th, om_, H)
            return np.array(gen.state_rhs(u_, v_, z, k, F + med + ext, gen.backlash(u_, kc)))

        d = 1e-6
        k, e, med, dmed, dk, ext = gen.excitation(th, om, H)
        J = np.array(gen.state_jacobian(z, k, gen.backlash_slope(u, kc))).reshape(2, 2)
        J_fd = np.column_stack([(g(u + d, v, om) - g(u - d, v, om)) / (2 * d),
                                (g(u, v + d, om) - g(u, v - d, om)) / (2 * d)])
        np.testing.assert_allclose(J, J_fd, rtol=1e-6, atol=1e-8)
        dg = np.array(gen.state_dOmega(dk, dmed, gen.backlash(u, kc)))
        dg_fd = (g(u, v, om + d) - g(u, v, om - d)) / (2 * d)
        np.testing.assert_allclose(dg, dg_fd, rtol=1e-6, atol=1e-8)


def test_equivalent_mass_and_force_from_elimination():
    Ip, Ig, rp, rg, Tp = 5e-4, 5e-3, 0.016, 0.052, 50.0
    # m_eq closed form of the seed (derived, not typed in: derivation asserts equality)
    assert gen.equivalent_mass(Ip, Ig, rp, rg) == pytest.approx(
        Ip * Ig / (Ig * rp**2 + Ip * rg**2), rel=1e-14)
    # with balanced torques (T_g = T_p r_g/r_p) the equivalent force is T_p/r_p, not the
    # seed's T_p/r_p + T_g/r_g (which doubles it)
    Tg = Tp * rg / rp
    assert gen.equivalent_force(Tp, Tg, Ip, Ig, rp, rg) == pytest.approx(Tp / rp, rel=1e-14)
    d = derivation.dimensional_model()
    import sympy as sp
    assert sp.simplify(d["F_eq_balanced"] - d["T_p"] / d["r_p"]) == 0
    assert sp.simplify(d["seed_F_eq_balanced"] - 2 * d["T_p"] / d["r_p"]) == 0


def test_regeneration_check_passes_and_detects_edits(tmp_path):
    assert derivation.check(), "_generated.py is stale: run python -m hypoidlib.derivation"
    r = subprocess.run([sys.executable, "-m", "hypoidlib.derivation", "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    edited = tmp_path / "_generated.py"
    edited.write_text(derivation.GENERATED_PATH.read_text().replace("2*zeta", "3*zeta"))
    r = subprocess.run([sys.executable, "-m", "hypoidlib.derivation", "--check", "--path",
                        str(edited)], capture_output=True, text=True)
    assert r.returncode == 1
    assert "STALE" in r.stdout


def test_generated_header_and_hash():
    text = derivation.GENERATED_PATH.read_text()
    assert "generated, do not edit" in text.splitlines()[0]
    assert gen.INPUT_HASH == derivation._input_hash(derivation._derived_expressions())


def test_import_does_not_import_sympy():
    code = "import sys, hypoidlib; print('sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "False", out.stderr


def test_nondimensional_te_force_is_omega_squared_scaled():
    nd = derivation.nondimensional_model()
    import sympy as sp
    r, Om, th = nd["r"], nd["Om"], nd["theta"]
    expr = nd["minus_e_dd_phase"].subs({r: 2, Om: sp.Rational(3, 2), th: 0.4,
                                        nd["eps_r"]: 0.1, nd["psi_r"]: 0.2})
    assert float(expr) == pytest.approx(0.1 * 9 * math.cos(0.8 + 0.2), rel=1e-14)
