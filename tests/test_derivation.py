"""The SymPy derivation and the kernels it generates."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from hypoidlib.model import _generated as gen
from hypoidlib.model import derivation


def hand_rhs(u, v, theta, omega, zeta, load, kc, H):
    """Independent hand-written evaluation of the canonical equation (docs/validation.md, top)."""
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
    assert derivation.check(), "a generated file is stale: run python -m hypoidlib.model.derivation"
    r = subprocess.run([sys.executable, "-m", "hypoidlib.model.derivation", "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count("up to date") == 2  # _generated.py and _rk_stages.py
    # an edited kernel, an edited stage coefficient (27/40 one double off)
    for path, old, new in ((derivation.GENERATED_PATH, "2*zeta", "3*zeta"),
                           (derivation.RK_STAGES_PATH, "0.675,", "0.6750000000000001,")):
        text = path.read_text()
        assert old in text
        edited = tmp_path / path.name
        edited.write_text(text.replace(old, new, 1))
        r = subprocess.run([sys.executable, "-m", "hypoidlib.model.derivation", "--check",
                            "--path", str(edited)], capture_output=True, text=True)
        assert r.returncode == 1
        assert "STALE" in r.stdout
        assert not derivation.check(edited)


def test_generated_header_and_hash():
    from hypoidlib.engine import _rk_stages
    from hypoidlib.model import rk_tableau
    for path in (derivation.GENERATED_PATH, derivation.RK_STAGES_PATH):
        assert "generated, do not edit" in path.read_text().splitlines()[0]
    assert gen.INPUT_HASH == derivation._input_hash(derivation._derived_expressions())
    assert _rk_stages.INPUT_HASH == derivation._rk_input_hash(rk_tableau)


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


def _random_table(rng, R):
    """A random harmonic table H (6, R) with some zero amplitudes (skipped columns)."""
    H = np.zeros((6, R))
    for row in (0, 2, 4):
        H[row] = rng.uniform(-0.3, 0.3, R) * (rng.uniform(size=R) > 0.25)
        H[row + 1] = rng.uniform(-np.pi, np.pi, R)
    return H


def _hand_augmented(y, P, S, z, k, force, fu, dfu):
    """Independent hand-written g, J, Φ' = J Φ and J S."""
    g = np.array([y[1], force - k * fu - 2 * z * y[1]])
    J = np.array([[0.0, 1.0], [-k * dfu, -2 * z]])
    return g, J, J @ P, J @ S


def test_augmented_rhs_equals_hand_product_and_finite_differences():
    rng = np.random.default_rng(3)
    for _ in range(200):
        u, v = rng.uniform(-3, 3), rng.uniform(-2, 2)
        P, S = rng.normal(size=(2, 2)), rng.normal(size=2)
        z, k, force = rng.uniform(0, 0.3), rng.uniform(0.5, 1.5), rng.uniform(-2, 2)
        dforce, dk, fu, dfu = rng.normal(size=4)
        om = rng.uniform(0.2, 3)
        got = np.array(gen.augmented_rhs(u, v, *P.ravel(), *S, z, k, force, dforce, dk, fu,
                                         dfu, om))
        g, J, JP, JS = _hand_augmented((u, v), P, S, z, k, force, fu, dfu)
        want = np.concatenate([g, JP.ravel(),
                               JS + np.array([0.0, dforce - dk * fu]) - g / om])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        # first blocks agree with the state and Jacobian kernels
        assert tuple(got[:2]) == pytest.approx(gen.state_rhs(u, v, z, k, force, fu),
                                               rel=1e-14, abs=1e-14)

    # finite differences on a real excitation: Φ' = (dg/dy) Φ column by column and
    # S' = (dg/dy) S + dg/dΩ|_θ − g/Ω, with f on a fixed contact region
    H = _random_table(rng, 3)
    z, F, kc, d = 0.05, 0.4, 1.6, 1e-6
    for _ in range(50):
        reg = int(rng.choice([-1, 0, 1]))
        u = {1: rng.uniform(1.2, 3), 0: rng.uniform(-0.8, 0.8), -1: rng.uniform(-3, -1.2)}[reg]
        v, th, om = rng.uniform(-1, 1), rng.uniform(0, 10), rng.uniform(0.3, 2.5)
        P, S = rng.normal(size=(2, 2)), rng.normal(size=2)

        def g(y, om_=om):
            k, e, med, dmed, dk, ext = gen.excitation(th, om_, H)
            return np.array(gen.state_rhs(y[0], y[1], z, k, F + med + ext,
                                          gen.backlash_piece(y[0], reg, kc)))

        y = np.array([u, v])
        k, e, med, dmed, dk, ext = gen.excitation(th, om, H)
        got = np.array(gen.augmented_rhs(u, v, *P.ravel(), *S, z, k, F + med + ext, dmed,
                                         dk, gen.backlash_piece(u, reg, kc),
                                         gen.backlash_piece_slope(reg, kc), om))
        JP_fd = np.column_stack([(g(y + d * P[:, j]) - g(y - d * P[:, j])) / (2 * d)
                                 for j in range(2)])
        S_fd = ((g(y + d * S) - g(y - d * S)) / (2 * d)
                + (g(y, om + d) - g(y, om - d)) / (2 * d) - g(y) / om)
        np.testing.assert_allclose(got[:2], g(y), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(got[2:6], JP_fd.ravel(), rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(got[6:], S_fd, rtol=1e-6, atol=1e-8)


def test_augmented_rhs_load_sensitivity_is_JS_plus_unit_force():
    rng = np.random.default_rng(4)
    for _ in range(200):
        u, v = rng.uniform(-3, 3), rng.uniform(-2, 2)
        P, S = rng.normal(size=(2, 2)), rng.normal(size=2)
        z, k, force, fu, dfu = rng.uniform(0, 0.3), rng.uniform(0.5, 1.5), *rng.normal(size=3)
        got = np.array(gen.augmented_rhs_load(u, v, *P.ravel(), *S, z, k, force, fu, dfu))
        g, J, JP, JS = _hand_augmented((u, v), P, S, z, k, force, fu, dfu)
        want = np.concatenate([g, JP.ravel(), JS + np.array([0.0, 1.0])])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        om_version = gen.augmented_rhs(u, v, *P.ravel(), *S, z, k, force, 0.0, 0.0, fu, dfu,
                                       1.0)
        assert tuple(got[:6]) == pytest.approx(om_version[:6], rel=1e-15, abs=1e-15)


def test_excitation_in_phase_matches_excitation():
    rng = np.random.default_rng(5)
    for _ in range(200):
        H = _random_table(rng, int(rng.integers(1, 6)))
        th, om = rng.uniform(-20, 20), rng.uniform(0.1, 4)
        k, e, med, dmed, dk, ext = gen.excitation(th, om, H)
        k2, e2, te_accel, ext2 = gen.excitation_in_phase(th, H)
        assert (k2, e2, om**2 * te_accel, ext2) == pytest.approx((k, e, med, ext),
                                                                 rel=1e-12, abs=1e-14)
        assert dk == 0.0
        r = np.arange(1, H.shape[1] + 1)
        assert te_accel == pytest.approx(np.sum(H[2] * r**2 * np.cos(r * th + H[3])),
                                         rel=1e-12, abs=1e-14)


def test_generated_source_is_clean():
    text = derivation.GENERATED_PATH.read_text()
    assert "+= 0" not in text
    exc = text.split("def excitation(")[1].split("\n\n\n")[0]
    assert exc.count("dk = 0.0") == 1 and "dk +=" not in exc
    for name in ("excitation_in_phase", "augmented_rhs", "augmented_rhs_load"):
        assert f"@numba.njit(cache=True)\ndef {name}(" in text
    assert "def augmented_rhs(u, v, p00, p01, p10, p11, s0, s1, zeta, k, force, " \
           "dforce_dOmega,\n        dk_dOmega, fu, dfu, Omega):" in text


def test_regeneration_is_deterministic():
    for name in ("generate_source", "generate_rk_source"):
        text = getattr(derivation, name)()
        assert getattr(derivation, name)() == text
        code = "import sys; from hypoidlib.model import derivation; " \
               f"sys.stdout.write(derivation.{name}())"
        for seed in ("0", "4242"):
            env = dict(os.environ, PYTHONHASHSEED=seed)
            out = subprocess.run([sys.executable, "-c", code], capture_output=True,
                                 text=True, env=env)
            assert out.returncode == 0, out.stderr
            assert out.stdout == text


def test_generated_stages_skip_zero_coefficients():
    # b_1 = 0 and a_50 = a_64 = 0 (hypoidlib/model/rk_tableau.py): those slopes never enter
    text = derivation.RK_STAGES_PATH.read_text()
    rk8 = text.split("def rk8(")[1].split("\n\n\n")[0]
    assert rk8.count("= g8(") == 7
    last = rk8.split("return")[1]
    assert "k0," in last and "k1," not in last and "k6)" in last
    assert "z = _ax4(y, h, 1.125, k1," in rk8  # stage 5 starts at k1 (a_50 = 0)
    assert " * a4" not in text.split("a6, b6 = g2(")[1].split("reg,")[0]  # a_64 = 0
    assert "0.0 *" not in text and "* 0.0" not in text
    for name in ("rk8", "rk2"):
        assert f"@numba.njit(cache=True)\ndef {name}(" in text
    assert '@numba.njit(cache=True, inline="always")\ndef rk8_switching(' in text
    assert max(len(line) for line in text.splitlines()) <= 92


def test_generation_refuses_a_tableau_below_its_order(monkeypatch):
    from hypoidlib.model import rk_tableau
    A = rk_tableau.A.copy()
    A[6, 5] += sp.Rational(1, 1000)  # row sum off as well
    monkeypatch.setattr(rk_tableau, "A", A)
    with pytest.raises(AssertionError, match="row sums"):
        derivation.generate_rk_source()
    A[6, 0] -= sp.Rational(1, 1000)  # row sum restored, order conditions broken
    with pytest.raises(AssertionError, match="order conditions"):
        derivation.generate_rk_source()


def test_first_order_system_takes_more_degrees_of_freedom():
    # two coupled oscillators: the same path gives y (4), g and a 4x4 Jacobian
    import sympy as sp
    tau = sp.Symbol("tau", real=True)
    q1, q2 = sp.Function("q1")(tau), sp.Function("q2")(tau)
    a, b = sp.symbols("a b", real=True)
    eqs = [sp.Eq(q1.diff(tau, 2) + a * (q1 - q2), 0), sp.Eq(2 * q2.diff(tau, 2) + b * q2, a)]
    x1, x2, v1, v2 = sp.symbols("x1 x2 v1 v2", real=True)
    y, g = derivation.first_order_system(eqs, [(q1, x1), (q2, x2)], [v1, v2], tau)
    assert list(y) == [x1, x2, v1, v2]
    assert sp.simplify(g - sp.Matrix([v1, v2, -a * (x1 - x2), (a - b * x2) / 2])) == \
        sp.zeros(4, 1)
    assert g.jacobian(y).shape == (4, 4)


def test_state_space_keys_used_by_notebook_01():
    ss = derivation.state_space()
    for key in ("g", "jac", "sensitivity", "trace", "variational", "dg_dOmega",
                "augmented", "augmented_load"):
        assert key in ss
    import sympy as sp
    n = ss["y"].rows
    assert ss["augmented"].shape == (n + n * n + n, 1)
    assert sp.simplify(ss["dg_dF"] - sp.Matrix([0, 1])) == sp.zeros(2, 1)


def test_preset_systems_derive():
    # python -m hypoidlib.model.derivation --check re-derives every shipped GearSystem
    lines = derivation.check_presets()
    assert len(lines) == len(derivation.preset_systems()) == 3
    assert "6 states" in lines[0] and "6 states" in lines[1] and "2 states" in lines[2]
    assert "time-varying radii" in lines[1]
