"""The nondimensional mesh model (``Model``) and the dimensional gear pair (``GearPair``).

Canonical equation (derived in notebook 01, ``hypoidlib.derivation``)::

    u'' + 2 ζ u' + k(τ) f(u) = F − e''(τ) + Σ_r Fa_r cos(rΩτ + χ_r)
    k(τ) = 1 + Σ_r α_r cos(rΩτ + φ_r),    e(τ) = Σ_r ε_r cos(rΩτ + ψ_r)
    f(u) = u − 1 (u > 1), 0 (|u| ≤ 1), κ_c (u + 1) (u < −1)

``u`` is the dynamic transmission error over the half backlash ``b``, ``τ = ω_n t``,
``Ω = ω_mesh/ω_n``.  The TE enters as the Ω²-scaled force −e''; the optional
``external_force`` harmonics are the constant-amplitude convention of many follow-up papers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

import numba

from . import _generated as gen
from . import validation as check
__all__ = ["Model", "GearPair", "regime_of", "REGIMES"]

REGIMES = ("no-impact", "single-sided", "double-sided", "floating")


def regime_of(u_min: float, u_max: float | None = None) -> str:
    """Impact regime of a motion from the located extremes of its DTE: no-impact (u > 1
    throughout: drive contact kept), single-sided (tooth separation, −1 ≤ u_min ≤ 1),
    double-sided (back-flank impacts, u_min < −1); with ``u_max`` also "floating" (the
    teeth touch neither flank, −1 < u < 1 throughout: possible only without mean load)."""
    if u_min > 1.0:
        return "no-impact"
    if u_max is not None and u_max < 1.0 and u_min > -1.0:
        return "floating"
    if u_min >= -1.0:
        return "single-sided"
    return "double-sided"


@numba.njit(cache=True)
def _excitation_array(tau, omega, H):
    """The generated ``excitation`` at every τ of an array: (n, 6)."""
    out = np.empty((tau.shape[0], 6))
    for i in range(tau.shape[0]):
        k, e, med, dmed, dk, ext = gen.excitation(omega * tau[i], omega, H)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = \
            k, e, med, dmed, dk, ext
    return out


@numba.njit(cache=True)
def _backlash_array(u, kappa_c):
    """The generated dead-zone ``backlash`` at every u of an array."""
    out = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        out[i] = gen.backlash(u[i], kappa_c)
    return out


@numba.njit(cache=True)
def mesh_force_value(k, u, du, zeta, kappa_c):
    """The dynamic mesh force w = k(τ) f(u) + 2ζ u' in units of k_mean b, from k = k(τ),
    u and u' (the one definition: ``Model.mesh_force`` and the compiled kernels call it;
    notebook 01 derives it)."""
    return k * gen.backlash(u, kappa_c) + 2.0 * zeta * du


@numba.njit(cache=True)
def _mesh_force_array(k, u, du, zeta, kappa_c):
    out = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        out[i] = mesh_force_value(k[i], u[i], du[i], zeta, kappa_c)
    return out


def _finite(name: str, value) -> float:
    return check.real(name, value)


def harmonic_series(name: str, values) -> tuple:
    """The amplitudes of a harmonic list as a tuple of floats (a scalar is one harmonic);
    a string, a set or a dict is refused (their order is not the harmonics')."""
    if values is None:
        return ()
    if isinstance(values, (str, bytes)):
        raise ValueError(f"{name} must be a sequence of real numbers, got {values!r}")
    if isinstance(values, (dict, set, frozenset)):
        raise TypeError(f"{name} must be a sequence of real numbers (one per mesh harmonic), "
                        f"got a {type(values).__name__}: {values!r}")
    if np.isscalar(values) or (isinstance(values, np.ndarray) and values.ndim == 0):
        values = [values.item() if isinstance(values, np.ndarray) else values]
    if isinstance(values, np.ndarray) and values.ndim > 1:
        raise ValueError(f"{name} must be a 1-D sequence of real numbers (one per mesh "
                         f"harmonic), got an array of shape {values.shape}")
    return tuple(_finite(f"{name}[{i}]", v) for i, v in enumerate(values))


def _nonnegative(name: str, values):
    """``values`` as a float array, refusing negative or infinite entries (NaN passes)."""
    a = np.asarray(values, dtype=float)
    if np.any(a < 0) or np.any(np.isinf(a)):
        raise ValueError(f"{name} must be ≥ 0 and finite (a speed or frequency), got {values!r}")
    return a


def harmonic_phases(name: str, values, n: int, amp_name: str) -> tuple:
    """The phases of the n harmonics of ``amp_name`` (default all 0), one per harmonic."""
    if values is None:
        return (0.0,) * n
    out = harmonic_series(name, values)
    if len(out) != n:
        raise ValueError(f"{name} must have one phase per harmonic of {amp_name} "
                         f"(length {n}), got length {len(out)} (None: zero phases, e.g. "
                         f"with dataclasses.replace when the amplitudes change)")
    return out


def _positive(name: str, value, allow_zero=False) -> float:
    x = _finite(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        rng = "≥ 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {rng}, got {x!r}")
    return x


@dataclass(frozen=True)
class Model:
    """Nondimensional single-DOF mesh model (immutable, validated).

    Parameters
    ----------
    zeta : damping ratio ζ, 0 ≤ ζ < 1.
    load : mean load F = F_mean/(k_mean b) ≥ 0.
    stiffness : α_r, cosine amplitudes of k(τ)/k_mean per mesh harmonic r = 1, 2, …;
        Σ|α_r| < 1 so that the stiffness stays positive.
    te : ε_r, static-TE amplitudes over the half backlash b.
    stiffness_phase, te_phase : φ_r, ψ_r [rad] (default 0: k and TE in phase).
    coast_ratio : κ_c in [1e-3, 1e3], coast-side over drive-side mesh stiffness.
    external_force, external_force_phase : optional constant-amplitude force harmonics.
    """

    zeta: float
    load: float
    stiffness: Sequence[float] = ()
    te: Sequence[float] = ()
    stiffness_phase: Sequence[float] | None = None
    te_phase: Sequence[float] | None = None
    coast_ratio: float = 1.0
    external_force: Sequence[float] = ()
    external_force_phase: Sequence[float] | None = None
    n_states = 2  # (u, u'): the engine's state; the layers above ask, never assume

    def __post_init__(self):
        zeta = _finite("zeta", self.zeta)
        if not 0.0 <= zeta < 1.0:
            raise ValueError(f"zeta (damping ratio) must be in [0, 1), got {zeta!r}")
        load = _finite("load", self.load)
        if load < 0:
            raise ValueError(f"load (mean load F_mean/(k_mean b)) must be ≥ 0, got {load!r}")
        alpha = harmonic_series("stiffness", self.stiffness)
        if sum(abs(a) for a in alpha) >= 1.0:
            raise ValueError("stiffness: the sum of |alpha_r| must be < 1 so that the mesh "
                             f"stiffness stays positive, got sum {sum(abs(a) for a in alpha)!r}")
        eps = harmonic_series("te", self.te)
        fa = harmonic_series("external_force", self.external_force)
        kc = _finite("coast_ratio", self.coast_ratio)
        if not check.COAST_MIN <= kc <= check.COAST_MAX:
            raise ValueError(f"coast_ratio (coast/drive stiffness) must be in "
                             f"[{check.COAST_MIN:g}, {check.COAST_MAX:g}], got {kc!r} (above, "
                             "the coast flank is too stiff for the integration step; below, "
                             "it is no flank)")
        s = object.__setattr__
        s(self, "zeta", zeta)
        s(self, "load", load)
        s(self, "stiffness", alpha)
        s(self, "te", eps)
        s(self, "external_force", fa)
        s(self, "coast_ratio", kc)
        s(self, "stiffness_phase", harmonic_phases("stiffness_phase", self.stiffness_phase,
                                           len(alpha), "stiffness"))
        s(self, "te_phase", harmonic_phases("te_phase", self.te_phase, len(eps), "te"))
        s(self, "external_force_phase", harmonic_phases("external_force_phase",
                                                self.external_force_phase, len(fa),
                                                "external_force"))

    # -- convenience ---------------------------------------------------------------------
    def replace(self, **changes) -> "Model":
        """A copy with some parameters changed (validated again).  When a harmonic list
        changes length and its phases are not given, the phases are kept for the harmonics
        that remain and new harmonics get phase 0."""
        for amp, ph in (("stiffness", "stiffness_phase"), ("te", "te_phase"),
                        ("external_force", "external_force_phase")):
            if amp in changes and ph not in changes:
                n = len(harmonic_series(amp, changes[amp]))
                old = tuple(getattr(self, ph))
                changes[ph] = (old + (0.0,) * n)[:n]
        return replace(self, **changes)

    def harmonic_table(self) -> np.ndarray:
        """(6, R) array for the compiled kernels, rows α, φ, ε, ψ, Fa, χ, zero-padded to
        the highest harmonic R (computed once per model; do not modify)."""
        H = self.__dict__.get("_harmonic_table")
        if H is None:
            rows = (self.stiffness, self.stiffness_phase, self.te, self.te_phase,
                    self.external_force, self.external_force_phase)
            H = np.zeros((6, self.harmonics))
            for i, row in enumerate(rows):
                H[i, :len(row)] = row
            H.setflags(write=False)
            self.__dict__["_harmonic_table"] = H
        return H

    @property
    def harmonics(self) -> int:
        """Highest mesh harmonic present in the excitation."""
        return max(len(self.stiffness), len(self.te), len(self.external_force), 1)

    def stiffness_at(self, tau, omega):
        """k(τ) = 1 + Σ α_r cos(rΩτ + φ_r)."""
        return self._exc(tau, omega)[0]

    def te_at(self, tau, omega):
        """e(τ) = Σ ε_r cos(rΩτ + ψ_r)."""
        return self._exc(tau, omega)[1]

    def te_force_at(self, tau, omega):
        """−e''(τ) = Σ ε_r (rΩ)² cos(rΩτ + ψ_r)."""
        return self._exc(tau, omega)[2]

    def _exc(self, tau, omega):
        omega = _positive("omega", omega)
        tau = np.asarray(tau, dtype=float)
        out = _excitation_array(np.ascontiguousarray(tau.reshape(-1)), omega,
                                self.harmonic_table())
        return [out[:, j].reshape(tau.shape) for j in range(6)]

    def backlash(self, u):
        """f(u), the dead-zone of half-width 1 (vectorised)."""
        u = np.asarray(u, dtype=float)
        return _backlash_array(np.ascontiguousarray(u.reshape(-1)),
                               self.coast_ratio).reshape(u.shape)

    def mesh_force(self, u, du, k):
        """The dynamic mesh force w = k(τ) f(u) + 2ζ u' in units of k_mean b
        (``mesh_force_value``), from u, u' and k = k(τ) (broadcast)."""
        arrays = np.broadcast_arrays(np.asarray(k, float), np.asarray(u, float),
                                     np.asarray(du, float))
        shape = arrays[0].shape
        k, u, du = (np.ascontiguousarray(a).reshape(-1) for a in arrays)
        return _mesh_force_array(k, u, du, float(self.zeta),
                                 float(self.coast_ratio)).reshape(shape)


# field -> (kind of validation.PLAUSIBLE, the hint a refusal gives); GearPair's fields and
# a GearSystem's parts (system.py) are checked by the same table
MAGNITUDES = {
    "inertia_pinion": ("inertia", "inertias are in kg m²"),
    "inertia_gear": ("inertia", "inertias are in kg m²"),
    "radius_pinion": ("radius", "radii are in metres: 16 mm is 0.016"),
    "radius_gear": ("radius", "radii are in metres: 16 mm is 0.016"),
    "mesh_stiffness": ("mesh_stiffness", "mesh_stiffness is in N/m: 250 N/µm is 2.5e8"),
    "backlash": ("backlash", "backlash is the total backlash 2b in metres: 20 µm is 2e-05"),
}


def te_amplitudes(name, values, backlash) -> tuple:
    """The static-TE amplitudes [m] of ``values`` (``harmonic_series``), each checked
    against the plausible range, with an ``ImplausibleInputWarning`` when together they
    exceed the total ``backlash`` 2b [m]."""
    te = harmonic_series(name, values)
    for i, e in enumerate(te):
        if e != 0.0:
            check.magnitude(f"{name}[{i}]", e, "te", "te amplitudes are in metres: 1 µm is "
                            "1e-06")
    if sum(abs(e) for e in te) > backlash:
        import warnings
        warnings.warn(f"{name}: the TE amplitudes (sum {sum(abs(e) for e in te) * 1e6:g} µm) "
                      f"exceed the total backlash 2b = {backlash * 1e6:g} µm: the teeth hit "
                      "the back flank at almost every speed (both are in metres)",
                      check.ImplausibleInputWarning, stacklevel=4)
    return te


@dataclass(frozen=True)
class GearPair:
    """Dimensional gear pair in SI units; ``.model()`` gives the nondimensional ``Model``.

    Radii are the effective (directional) rotation radii λ of the mesh force about each
    axis; for a hypoid pair at the mean point λ ≈ r_m cos α_n cos β_m (notebook 01).
    Give exactly one of ``damping_ratio`` and ``damping`` (c_m [N s/m]).
    ``backlash`` is the total backlash 2b [m]; ``te`` the static-TE harmonic amplitudes [m];
    ``stiffness_variation`` the α_r of k(t)/k_mean.

    Magnitudes are checked (``validation.PLAUSIBLE``, docs/validation.md): refused outside
    inertia 1e-8–1e4 kg m², radius 0.1 mm–10 m, mesh stiffness 1e4–1e12 N/m, backlash
    0.1 µm–10 mm, |TE| ≤ 1 mm, torque ≤ 1e8 N m, teeth 1–10 000 (integers); an
    ``ImplausibleInputWarning`` outside inertia 1e-6–1e2 kg m², radius 1 mm–1 m, stiffness
    1e6–1e10 N/m, backlash 1 µm–2 mm, |TE| ≤ 100 µm or Σ|TE| > backlash, torque > 1e5 N m,
    more than 1000 teeth.  ``name`` and ``notes`` are strings.
    """

    inertia_pinion: float
    inertia_gear: float
    radius_pinion: float
    radius_gear: float
    mesh_stiffness: float
    backlash: float
    torque_pinion: float
    teeth_pinion: int
    teeth_gear: int
    damping_ratio: float | None = None
    damping: float | None = None
    te: Sequence[float] = ()
    stiffness_variation: Sequence[float] = ()
    te_phase: Sequence[float] | None = None
    stiffness_phase: Sequence[float] | None = None
    coast_ratio: float = 1.0
    name: str = "gear pair"
    notes: str = field(default="", compare=False)

    def __post_init__(self):
        s = object.__setattr__
        for n in ("name", "notes"):
            if not isinstance(getattr(self, n), str):
                raise TypeError(f"{n} must be a str, got {getattr(self, n)!r} "
                                f"({type(getattr(self, n)).__name__})")
        for n, (kind, hint) in MAGNITUDES.items():
            s(self, n, check.magnitude(n, _positive(n, getattr(self, n)), kind, hint))
        s(self, "torque_pinion", check.magnitude(
            "torque_pinion", _positive("torque_pinion", self.torque_pinion, allow_zero=True),
            "torque_pinion", "torque_pinion is in N m"))
        for n in ("teeth_pinion", "teeth_gear"):
            lo, _, _, hi = check.PLAUSIBLE["teeth"][:4]
            s(self, n, check.magnitude(n, check.count(n, getattr(self, n), lo, hi,
                                                      what="number of teeth"), "teeth"))
        if (self.damping_ratio is None) == (self.damping is None):
            raise ValueError("give exactly one of damping_ratio (ζ in [0, 1)) and "
                             "damping (c_m ≥ 0 [N s/m])")
        if self.damping_ratio is not None:
            z = _finite("damping_ratio", self.damping_ratio)
            if not 0 <= z < 1:
                raise ValueError(f"damping_ratio must be in [0, 1), got {z!r}")
            s(self, "damping_ratio", z)
        else:
            s(self, "damping", _positive("damping", self.damping, allow_zero=True))
        s(self, "te", te_amplitudes("te", self.te, self.backlash))
        s(self, "stiffness_variation", harmonic_series("stiffness_variation",
                                               self.stiffness_variation))
        self.model()  # validates the nondimensional groups (e.g. Σ|α| < 1, ζ < 1)

    # -- derived quantities ----------------------------------------------------------------
    @property
    def equivalent_mass(self) -> float:
        """m_eq = I_p I_g / (I_g r_p² + I_p r_g²) [kg]."""
        return gen.equivalent_mass(self.inertia_pinion, self.inertia_gear,
                                   self.radius_pinion, self.radius_gear)

    @property
    def half_backlash(self) -> float:
        """b [m], half the total backlash."""
        return 0.5 * self.backlash

    @property
    def omega_n(self) -> float:
        """ω_n = √(k_mean/m_eq) [rad/s]."""
        return math.sqrt(self.mesh_stiffness / self.equivalent_mass)

    @property
    def natural_frequency_hz(self) -> float:
        return self.omega_n / (2 * math.pi)

    @property
    def zeta(self) -> float:
        if self.damping_ratio is not None:
            return self.damping_ratio
        return self.damping / (2 * math.sqrt(self.mesh_stiffness * self.equivalent_mass))

    @property
    def damping_coefficient(self) -> float:
        """c_m = 2 ζ √(k_mean m_eq) [N s/m]."""
        return 2 * self.zeta * math.sqrt(self.mesh_stiffness * self.equivalent_mass)

    @property
    def gear_torque(self) -> float:
        """Gear torque in steady state, T_g = T_p r_g/r_p [N m]."""
        return self.torque_pinion * self.radius_gear / self.radius_pinion

    @property
    def mean_force(self) -> float:
        """F_eq [N]: the derived equivalent force with balanced torques (= T_p/r_p)."""
        return gen.equivalent_force(self.torque_pinion, self.gear_torque, self.inertia_pinion,
                                    self.inertia_gear, self.radius_pinion, self.radius_gear)

    @property
    def force_scale(self) -> float:
        """k_mean b [N]: the mesh force of unit nondimensional deflection."""
        return self.mesh_stiffness * self.half_backlash

    @property
    def ratio(self) -> float:
        return self.teeth_gear / self.teeth_pinion

    def model(self) -> Model:
        """The nondimensional ``Model``: ζ, F = F_eq/(k b), α_r, ε_r = e_r/b, κ_c."""
        b = self.half_backlash
        return Model(zeta=self.zeta, load=self.mean_force / self.force_scale,
                     stiffness=self.stiffness_variation,
                     te=[e / b for e in self.te], stiffness_phase=self.stiffness_phase,
                     te_phase=self.te_phase, coast_ratio=self.coast_ratio)

    # -- unit conversions ------------------------------------------------------------------
    def mesh_hz(self, omega):
        """Mesh frequency [Hz] of the frequency ratio Ω (Ω ≥ 0; NaN stays NaN)."""
        return _nonnegative("omega", omega) * self.omega_n / (2 * math.pi)

    def omega_from_mesh_hz(self, hz):
        return _nonnegative("hz", hz) * 2 * math.pi / self.omega_n

    def pinion_rpm(self, omega):
        """Pinion speed [rpm] at Ω: ω_mesh = z_p · 2π n/60."""
        return self.mesh_hz(omega) * 60.0 / self.teeth_pinion

    def omega_from_rpm(self, rpm):
        return self.omega_from_mesh_hz(_nonnegative("rpm", rpm) * self.teeth_pinion / 60.0)

    def dte_um(self, u):
        """Dynamic transmission error b·u [µm]."""
        return np.asarray(u) * self.half_backlash * 1e6

    def u_from_dte_um(self, dte_um):
        return np.asarray(dte_um) * 1e-6 / self.half_backlash

    def load_from_torque(self, torque_pinion):
        """F = F_eq(T_p)/(k_mean b) with balanced torques (T_g = T_p r_g/r_p); F_eq is
        linear in T_p."""
        per_nm = gen.equivalent_force(1.0, self.radius_gear / self.radius_pinion,
                                      self.inertia_pinion, self.inertia_gear,
                                      self.radius_pinion, self.radius_gear)
        return np.asarray(torque_pinion) * per_nm / self.force_scale

    def torque_from_load(self, load):
        """The pinion torque T_p [N m] of the nondimensional mean load F."""
        return np.asarray(load) / self.load_from_torque(1.0)

    def mesh_force_n(self, u, du=0.0, k=1.0):
        """Dynamic mesh force W = k_mean b [k(τ) f(u) + 2ζ u'] [N] (finite inputs)."""
        for n, v in (("u", u), ("du", du), ("k", k)):
            a = np.asarray(v, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"mesh_force_n: {n} must be finite, got {v!r}")
        return self.force_scale * self.model().mesh_force(u, du, k)

    def summary(self) -> str:
        """A readable table of the dimensional data and the nondimensional groups."""
        m = self.model()
        rows = [
            ("pinion / gear inertia", f"{self.inertia_pinion:.4g} / {self.inertia_gear:.4g}",
             "kg m²"),
            ("effective radii λ_p / λ_g", f"{self.radius_pinion*1e3:.3f} / "
             f"{self.radius_gear*1e3:.3f}", "mm"),
            ("teeth z_p / z_g", f"{self.teeth_pinion} / {self.teeth_gear}", ""),
            ("mean mesh stiffness k_mean", f"{self.mesh_stiffness:.4g}", "N/m"),
            ("total backlash 2b", f"{self.backlash*1e6:.4g}", "µm"),
            ("pinion torque T_p", f"{self.torque_pinion:.4g}", "N m"),
            ("equivalent mass m_eq", f"{self.equivalent_mass:.4f}", "kg"),
            ("natural frequency f_n", f"{self.natural_frequency_hz:.1f}", "Hz"),
            ("damping c_m", f"{self.damping_coefficient:.1f}", "N s/m"),
            ("mean mesh force F_eq = T_p/λ_p", f"{self.mean_force:.1f}", "N"),
            ("pinion speed at Ω = 1", f"{float(self.pinion_rpm(1.0)):.0f}", "rpm"),
            ("ζ", f"{m.zeta:.4g}", "-"),
            ("F = F_eq/(k_mean b)", f"{m.load:.4g}", "-"),
            ("α_r (stiffness)", ", ".join(f"{a:.4g}" for a in m.stiffness) or "-", "-"),
            ("ε_r = e_r/b (TE)", ", ".join(f"{e:.4g}" for e in m.te) or "-", "-"),
            ("κ_c (coast/drive)", f"{m.coast_ratio:.4g}", "-"),
        ]
        w = max(len(r[0]) for r in rows)
        return "\n".join([self.name] + [f"  {a:<{w}}  {b:>18}  {c}" for a, b, c in rows])
