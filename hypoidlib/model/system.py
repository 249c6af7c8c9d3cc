"""A gear system described as data: bodies, shafts, meshes and applied torques (notebook 11).

    pinion = hl.Body("pinion", 5e-4)                     # inertia [kg m²]
    shaft = hl.Shaft("input shaft", "input", "pinion", stiffness=2e4, damping=0.5)
    mesh = hl.Mesh("final drive", "pinion", "gear", radius_pinion=…, radius_gear=…,
                   mesh_stiffness=2.5e8, damping=1534, backlash=2e-5, te=[1e-6],
                   stiffness_variation=[0.3], teeth_pinion=13, teeth_gear=42)
    system = hl.GearSystem([input_, pinion, gear, output], [shaft_1, shaft_2], [mesh],
                           [hl.Torque("input", 50.0), hl.Torque("output", -161.5)])

Each body i turns by θ_i.  A shaft between bodies a and b stores ½ k (θ_a − θ_b)² and
dissipates ½ c (θ̇_a − θ̇_b)²; a mesh has the dynamic transmission error
δ = λ_p θ_p − λ_g θ_g − e(t) (λ the directional rotation radii, e the static TE) and
carries the force F_m = c_m δ̇ + k_m(t) b f(δ/b), f the dead zone of half-width 1 (b the half
backlash, coast flank κ_c); a torque acts on its body, positive in the sense of θ.  The
equations of motion follow by Lagrange's equations (``model.lagrange``, SymPy):
M θ̈ + (shaft and mesh forces) = Q.  Engaged (drive contact, mean stiffness, no TE) the
system is linear, M θ̈ + C θ̇ + K θ = Q − k_m b λ; K has one zero eigenvalue per free
rigid-body motion (one for a connected chain), the others are the torsional modes.

Validation: every part is checked when the system is built; bad input is a ValueError
naming the part and the field (docs/validation.md §10).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .contact import ContactLaw
from .kinematics import RADIUS_HARMONICS_MAX, RADIUS_SUM_MAX
from . import validation as check
from ._generated import equivalent_mass
from .mesh import MAGNITUDES, harmonic_phases, harmonic_series, te_amplitudes

__all__ = ["Body", "Shaft", "Mesh", "Torque", "GearSystem", "Modes", "Campbell"]


def _name(kind, value):
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{kind}: name must be a non-empty string, got {value!r}")
    return value


@dataclass(frozen=True)
class Body:
    """A rigid rotating body: ``inertia`` [kg m²] about its axis."""

    name: str
    inertia: float

    def __post_init__(self):
        _name("body", self.name)
        label = f"body {self.name!r}: inertia"
        object.__setattr__(self, "inertia", check.magnitude(label, check.real(
            label, self.inertia, 0.0, None, lo_open=True, what="kg m²"),
            *MAGNITUDES["inertia_pinion"]))


@dataclass(frozen=True)
class Shaft:
    """A torsional spring and damper between bodies ``a`` and ``b``: ``stiffness``
    [N m/rad] > 0, ``damping`` [N m s/rad] ≥ 0."""

    name: str
    a: str
    b: str
    stiffness: float
    damping: float = 0.0

    def __post_init__(self):
        _name("shaft", self.name)
        part = f"shaft {self.name!r}"
        for end in ("a", "b"):
            _name(f"{part}: {end}", getattr(self, end))
        if self.a == self.b:
            raise ValueError(f"{part}: a and b must be two bodies, got {self.a!r} to itself")
        object.__setattr__(self, "stiffness", check.real(
            f"{part}: stiffness", self.stiffness, 0.0, None, lo_open=True, what="N m/rad"))
        object.__setattr__(self, "damping", check.real(
            f"{part}: damping", self.damping, 0.0, what="N m s/rad"))


@dataclass(frozen=True)
class Mesh:
    """A gear mesh between bodies ``pinion`` and ``gear``: directional rotation radii
    λ_p, λ_g [m], mean stiffness k_m [N/m], damping c_m [N s/m], total backlash 2b [m],
    the harmonics α_r of k(t)/k_m (``stiffness_variation``) and e_r [m] of the static TE
    (``te``) with their phases, the coast/drive stiffness ratio κ_c and the tooth counts
    (the mesh frequency is z_p times the pinion's speed).  Time-varying directional radii
    (a hypoid's moving mesh point, ``model.kinematics``): λ_p(t) = λ_p s(t), λ_g(t) =
    λ_g s(t) with s(t) = 1 + Σ β_r cos(r ω_m t + ψ_r), β_r ``radius_variation`` and ψ_r
    ``radius_phase`` (``fit_radii(...).mesh_fields()`` gives all four radius fields)."""

    name: str
    pinion: str
    gear: str
    radius_pinion: float
    radius_gear: float
    mesh_stiffness: float
    damping: float
    backlash: float
    teeth_pinion: int
    teeth_gear: int
    te: tuple = ()
    stiffness_variation: tuple = ()
    te_phase: tuple | None = None
    stiffness_phase: tuple | None = None
    coast_ratio: float = 1.0
    contact: ContactLaw = ContactLaw()  # the flanks' force–deflection law (model.contact)
    radius_variation: tuple = ()
    radius_phase: tuple | None = None

    def __post_init__(self):
        _name("mesh", self.name)
        part = f"mesh {self.name!r}"
        s = object.__setattr__
        for end in ("pinion", "gear"):
            _name(f"{part}: {end}", getattr(self, end))
        if self.pinion == self.gear:
            raise ValueError(f"{part}: pinion and gear must be two bodies, got "
                             f"{self.pinion!r} for both")
        for f, unit in (("radius_pinion", "m"), ("radius_gear", "m"),
                        ("mesh_stiffness", "N/m"), ("backlash", "m, the total 2b")):
            label = f"{part}: {f}"
            s(self, f, check.magnitude(label, check.real(label, getattr(self, f), 0.0, None,
                                                         lo_open=True, what=unit),
                                       *MAGNITUDES[f]))
        s(self, "damping", check.real(f"{part}: damping", self.damping, 0.0, what="N s/m"))
        for f in ("teeth_pinion", "teeth_gear"):
            s(self, f, check.count(f"{part}: {f}", getattr(self, f), 1, 10_000))
        s(self, "te", te_amplitudes(f"{part}: te", self.te, self.backlash))
        s(self, "stiffness_variation", harmonic_series(f"{part}: stiffness_variation",
                                                       self.stiffness_variation))
        if sum(abs(a) for a in self.stiffness_variation) >= 1.0:
            raise ValueError(f"{part}: stiffness_variation must have Σ|α_r| < 1 (the mesh "
                             f"stiffness must stay positive), got {self.stiffness_variation}")
        s(self, "radius_variation", harmonic_series(f"{part}: radius_variation",
                                                    self.radius_variation))
        if len(self.radius_variation) > RADIUS_HARMONICS_MAX:
            raise ValueError(f"{part}: radius_variation has {len(self.radius_variation)} "
                             f"harmonics, more than {RADIUS_HARMONICS_MAX} (each harmonic costs "
                             "integration steps; a contact path needs a few)")
        if sum(abs(a) for a in self.radius_variation) >= RADIUS_SUM_MAX:
            raise ValueError(f"{part}: radius_variation must have Σ|β_r| < {RADIUS_SUM_MAX:g} "
                             f"(the moment arms must stay positive and gear-like), got "
                             f"{self.radius_variation}")
        for f, ref in (("te_phase", "te"), ("stiffness_phase", "stiffness_variation"),
                       ("radius_phase", "radius_variation")):
            v = harmonic_phases(f"{part}: {f}", getattr(self, f), len(getattr(self, ref)), ref)
            s(self, f, tuple(check.real(f"{part}: {f}[{i}]", x, -1e3, 1e3, what="rad")
                             for i, x in enumerate(v)))
        s(self, "coast_ratio", check.real(f"{part}: coast_ratio", self.coast_ratio,
                                          check.COAST_MIN, check.COAST_MAX))
        if not isinstance(self.contact, ContactLaw):
            raise ValueError(f"{part}: contact must be a ContactLaw (ContactLaw.linear(), "
                             f".power(p) or .table(deflection_m, force_n)), got "
                             f"{type(self.contact).__name__}")

    @property
    def half_backlash(self) -> float:
        return 0.5 * self.backlash

    @property
    def time_varying_radii(self) -> bool:
        """True when the mesh has a radius table (``radius_variation`` given, even all
        zero): its radii are λ̄ s(t), and the model carries s(t) and its derivatives."""
        return len(self.radius_variation) > 0

    def model(self, zeta, load):
        """The nondimensional mesh ``Model`` of this mesh at damping ratio ζ and mean load
        F (units of b and k_m b): its stiffness and TE series (ε_r = e_r/b), phases, κ_c."""
        from .mesh import Model
        b = self.half_backlash
        return Model(zeta=float(zeta), load=float(load), stiffness=self.stiffness_variation,
                     te=[e / b for e in self.te], stiffness_phase=self.stiffness_phase,
                     te_phase=self.te_phase, coast_ratio=self.coast_ratio)


@dataclass(frozen=True)
class Torque:
    """An applied torque ``value`` [N m] on ``body``, positive in the sense of its θ."""

    body: str
    value: float

    def __post_init__(self):
        _name("torque: body", self.body)
        label = f"torque on {self.body!r}: value"
        object.__setattr__(self, "value", check.magnitude(label, check.real(
            label, self.value, what="N m"), "torque_pinion", "torques are in N m"))


@dataclass(frozen=True, eq=False)  # results with arrays: compared by identity
class Modes:
    """The torsional modes of the engaged system: natural frequencies ``frequencies_hz``
    (ascending, the rigid-body motions left out) and mass-normalised ``shapes`` (bodies ×
    modes), ``bodies`` naming the rows."""

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    bodies: tuple
    flanks: tuple = ()  # per mesh: "drive" or "coast", the flank its mean force loads

    @property
    def omega(self) -> np.ndarray:
        """Angular natural frequencies [rad/s]."""
        return 2 * np.pi * self.frequencies_hz


@dataclass(frozen=True, eq=False)
class Campbell:
    """The natural frequencies against the pinion speed with the mesh orders: ``rpm``
    (grid), ``frequencies_hz`` (modes), ``orders`` (mesh harmonics r: the excitation at r
    times the mesh frequency z_p n/60), ``crossings`` [(mode index, order, rpm)] where an
    order line meets a natural frequency (a resonance speed)."""

    rpm: np.ndarray
    frequencies_hz: np.ndarray
    orders: tuple
    teeth_pinion: int
    crossings: list = field(default_factory=list)

    def order_hz(self, r) -> np.ndarray:
        """The r-th mesh order [Hz] on the rpm grid."""
        return r * self.teeth_pinion * self.rpm / 60.0

    def plot(self, ax=None):
        """Natural frequencies (horizontal lines), mesh orders (rays) and their
        crossings, against the pinion speed."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 4))
        for i, f in enumerate(self.frequencies_hz):
            ax.axhline(f, color="k", lw=1, ls="--")
            ax.text(self.rpm[-1], f, f" mode {i + 1}: {f:.0f} Hz", va="bottom", ha="right",
                    fontsize=8)
        for r in self.orders:
            ax.plot(self.rpm, self.order_hz(r), lw=1.2, label=f"mesh order {r}")
        for _, r, n in self.crossings:
            ax.plot(n, r * self.teeth_pinion * n / 60.0, "o", color="tab:red", ms=5)
        top = max(self.frequencies_hz.max() * 1.25, 1.0)
        ax.set_ylim(0, top)
        ax.set_xlim(self.rpm[0], self.rpm[-1])
        ax.set_xlabel("pinion speed [rpm]")
        ax.set_ylabel("frequency [Hz]")
        ax.legend(fontsize=8, loc="upper left")
        return ax


@dataclass(frozen=True)
class GearSystem:
    """A torsional gear system from parts: ``bodies``, ``shafts``, ``meshes`` (at least
    one) and applied ``torques``; checked when built (a ValueError names the part and the
    field).  ``equations()`` gives the Lagrange equations (SymPy), ``modes()`` the
    torsional modes of the engaged system, ``campbell()`` the Campbell diagram."""

    bodies: tuple
    shafts: tuple = ()
    meshes: tuple = ()
    torques: tuple = ()
    name: str = "gear system"

    def __post_init__(self):
        s = object.__setattr__
        _name("gear system", self.name)
        for f, kind in (("bodies", Body), ("shafts", Shaft), ("meshes", Mesh),
                        ("torques", Torque)):
            items = getattr(self, f)
            if isinstance(items, (str, bytes)) or not hasattr(items, "__iter__"):
                raise ValueError(f"{f} must be a sequence of {kind.__name__}, got {items!r}")
            items = tuple(items)
            for x in items:
                if not isinstance(x, kind):
                    raise ValueError(f"{f}: every item must be a {kind.__name__}, got "
                                     f"{type(x).__name__} {x!r}")
            s(self, f, items)
        if len(self.bodies) < 2:
            raise ValueError(f"bodies: a gear system needs at least two bodies, got "
                             f"{len(self.bodies)}")
        if not self.meshes:
            raise ValueError("meshes: a gear system needs at least one Mesh (without one it "
                             "is a shaft line, not a gear system)")
        names = [b.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise ValueError(f"bodies: names must be unique, got {names}")
        for f in ("shafts", "meshes"):
            parts = [p.name for p in getattr(self, f)]
            if len(set(parts)) != len(parts):
                raise ValueError(f"{f}: names must be unique, got {parts}")
        known = set(names)
        for p in self.shafts:
            for end in ("a", "b"):
                if getattr(p, end) not in known:
                    raise ValueError(f"shaft {p.name!r}: {end} = {getattr(p, end)!r} is not "
                                     f"a body of the system ({', '.join(names)})")
        for m in self.meshes:
            for end in ("pinion", "gear"):
                if getattr(m, end) not in known:
                    raise ValueError(f"mesh {m.name!r}: {end} = {getattr(m, end)!r} is not "
                                     f"a body of the system ({', '.join(names)})")
        for t in self.torques:
            if t.body not in known:
                raise ValueError(f"torque on {t.body!r}: not a body of the system "
                                 f"({', '.join(names)})")
        self.rigid_rotation()  # refuses a system that falls apart or a locked loop

    def rigid_rotation(self) -> np.ndarray:
        """The rotation of each body when the whole system turns rigidly (the first body by
        1 rad): a shaft turns both its ends alike, a mesh its gear by λ_p/λ_g of its
        pinion.  A ValueError where no part joins some bodies to the first (the system
        falls apart) or a loop of shafts and meshes whose ratios disagree locks it (naming
        the part that closes the loop)."""
        ratio = {self.bodies[0].name: 1.0}
        links = [(p.a, p.b, 1.0, f"shaft {p.name!r}") for p in self.shafts] + \
            [(m.pinion, m.gear, m.radius_pinion / m.radius_gear, f"mesh {m.name!r}")
             for m in self.meshes]
        changed = True
        while changed:
            changed = False
            for a, b, r, part in links:
                for x, y, q in ((a, b, r), (b, a, 1.0 / r)):
                    if x in ratio and y not in ratio:
                        ratio[y] = ratio[x] * q
                        changed = True
                    elif x in ratio and abs(ratio[y] - ratio[x] * q) > 1e-9 * abs(ratio[y]):
                        raise ValueError(
                            f"{part} closes a loop whose ratios disagree: turning the system "
                            f"as a whole needs {y!r} at {ratio[x] * q:.6g} rad and at "
                            f"{ratio[y]:.6g} rad at once, so the loop locks (every motion "
                            "would strain it); remove a part of the loop or match its ratios")
        loose = sorted(b.name for b in self.bodies if b.name not in ratio)
        if loose:
            raise ValueError(f"the system falls apart: no shaft or mesh joins "
                             f"{{{', '.join(sorted(ratio))}}} to {{{', '.join(loose)}}}")
        return np.array([ratio[b.name] for b in self.bodies])

    def mean_mesh_forces(self) -> np.ndarray:
        """The mean force [N] of each mesh under the applied torques, in steady rotation
        (the system's rigid acceleration a = rᵀQ/(rᵀMr) taken out, r the rigid rotation):
        positive on the drive flank, negative on the coast flank.  From the engaged
        equations, K θ = Q − M r a, the force k_m (λ_p θ_p − λ_g θ_g)."""
        M, _, K = self.linear_matrices()
        r = self.rigid_rotation()
        Q = np.zeros(len(self.bodies))
        for t in self.torques:
            Q[self.index(t.body)] += t.value
        rhs = Q - M @ r * (r @ Q) / (r @ M @ r)
        theta = np.linalg.lstsq(K, rhs, rcond=None)[0]
        return np.array([m.mesh_stiffness * (m.radius_pinion * theta[self.index(m.pinion)]
                                             - m.radius_gear * theta[self.index(m.gear)])
                         for m in self.meshes])

    def index(self, body) -> int:
        """The row of ``body`` (a name) in the state and the matrices."""
        for i, b in enumerate(self.bodies):
            if b.name == body:
                return i
        raise ValueError(f"body {body!r} is not in the system "
                         f"({', '.join(b.name for b in self.bodies)})")

    def equations(self):
        """The Lagrange equations of motion (``model.lagrange.LagrangeEquations``; derived
        once per system and kept: treat the result as read-only)."""
        from .lagrange import equations_of_motion
        return equations_of_motion(self)

    def linear_matrices(self, flanks=None):
        """(M, C, K) [SI] of the engaged system (each mesh in contact on its flank of
        ``flanks``, default the drive flank of every mesh; mean mesh stiffness, no TE),
        from the Lagrange equations: M θ̈ + C θ̇ + K θ = const (copies)."""
        return tuple(a.copy() for a in self.equations().linear_matrices(flanks))

    def modes(self) -> Modes:
        """The torsional modes of the engaged system: K v = ω² M v, the rigid-body
        motion (ω = 0) left out; each mesh on the flank its mean force loads
        (``mean_mesh_forces``: the coast flank, stiffness κ_c k_m, where it is negative;
        the drive flank where it is positive or zero), named in ``Modes.flanks``."""
        flanks = tuple("coast" if force < -1e-12 * m.mesh_stiffness * m.half_backlash
                       else "drive" for m, force in zip(self.meshes, self.mean_mesh_forces()))
        M, _, K = self.linear_matrices(flanks)
        # symmetric form: M^(-1/2) K M^(-1/2) (M is diagonal: body inertias)
        m = np.sqrt(np.diag(M))
        lam, vec = np.linalg.eigh(K / np.outer(m, m))
        scale = max(float(np.max(np.abs(lam))), 1.0)
        elastic = lam > 1e-9 * scale
        rigid = int((~elastic).sum())
        if rigid != 1:  # a connected system without a locked loop has exactly one
            raise ValueError(f"the engaged system has {rigid} rigid-body motions, expected 1: "
                             "its stiffnesses and inertias span too many orders of magnitude "
                             f"for the eigen-solve (K/M eigenvalues {lam.min():.3g} to "
                             f"{lam.max():.3g} 1/s²)")
        return Modes(np.sqrt(lam[elastic]) / (2 * np.pi), vec[:, elastic] / m[:, None],
                     tuple(b.name for b in self.bodies), flanks)

    def campbell(self, rpm=(0.0, 30_000.0), orders=(1, 2, 3), mesh=None, n=301) -> Campbell:
        """The Campbell diagram: the torsional natural frequencies against the pinion
        speed [rpm] of ``mesh`` (default the first) with its mesh orders ``orders``, and the
        resonance speeds where an order meets a mode (n_r,i = 60 f_i / (r z_p))."""
        if isinstance(rpm, (str, bytes)) or np.ndim(rpm) != 1 or len(rpm) != 2:
            raise ValueError(f"rpm must be (low, high) [rpm], two numbers with high > low ≥ 0, "
                             f"got {rpm!r}")
        lo, hi = (check.real("rpm[0]", rpm[0], 0.0), check.real("rpm[1]", rpm[1], 0.0))
        if not hi > lo:
            raise ValueError(f"rpm must be (low, high) with high > low ≥ 0, got {rpm!r}")
        if isinstance(orders, (str, bytes)) or np.ndim(orders) != 1:
            raise ValueError(f"orders must be a sequence of mesh orders (integers 1–100), e.g. "
                             f"(1, 2, 3), got {orders!r}")
        orders = tuple(dict.fromkeys(check.count("orders", r, 1, 100) for r in orders))
        if not orders:
            raise ValueError("orders: give at least one mesh order (1, 2, …)")
        n = check.count("n", n, 2, 100_000, what="points of the rpm grid")
        m = self.meshes[0] if mesh is None else self._mesh(mesh)
        f = self.modes().frequencies_hz
        cross = [(i, r, float(60.0 * fi / (r * m.teeth_pinion))) for i, fi in enumerate(f)
                 for r in orders if lo <= 60.0 * fi / (r * m.teeth_pinion) <= hi]
        return Campbell(np.linspace(lo, hi, n), f, orders, m.teeth_pinion,
                        sorted(cross, key=lambda c: c[2]))

    def _mesh(self, name):
        for m in self.meshes:
            if m.name == name:
                return m
        raise ValueError(f"mesh {name!r} is not in the system "
                         f"({', '.join(m.name for m in self.meshes)})")

    def mesh_model(self):
        """The nondimensional single-mesh ``Model`` of a two-body system (one mesh,
        torques on the pinion and the gear), reduced from the Lagrange equations
        (``LagrangeEquations.mesh_equation``): the SDOF mesh model of the workbook."""
        if len(self.bodies) != 2 or self.shafts or len(self.meshes) != 1:
            raise ValueError("mesh_model: only a system of two bodies joined by one mesh "
                             "(no shafts) reduces to the single-mesh Model; this one has "
                             f"{len(self.bodies)} bodies, {len(self.shafts)} shafts and "
                             f"{len(self.meshes)} meshes")
        return self.equations().mesh_model()

    @classmethod
    def from_pair(cls, gear_pair, name=None) -> "GearSystem":
        """The two-body system of a ``GearPair``: pinion and gear joined by its mesh, the
        pinion torque on the pinion and the balancing load −T_p λ_g/λ_p on the gear."""
        from .mesh import GearPair
        if not isinstance(gear_pair, GearPair):
            raise ValueError(f"gear_pair must be a GearPair (SI units), got "
                             f"{type(gear_pair).__name__}")
        gp = gear_pair
        mesh = Mesh("mesh", "pinion", "gear", gp.radius_pinion, gp.radius_gear,
                    gp.mesh_stiffness, gp.damping_coefficient, gp.backlash, gp.teeth_pinion,
                    gp.teeth_gear, te=tuple(gp.te),
                    stiffness_variation=tuple(gp.stiffness_variation),
                    te_phase=None if gp.te_phase is None else tuple(gp.te_phase),
                    stiffness_phase=None if gp.stiffness_phase is None else
                    tuple(gp.stiffness_phase), coast_ratio=gp.coast_ratio)
        return cls((Body("pinion", gp.inertia_pinion), Body("gear", gp.inertia_gear)),
                   (), (mesh,), (Torque("pinion", gp.torque_pinion),
                                 Torque("gear", -gp.gear_torque)), name or gp.name)

    def mesh_natural_frequency_hz(self, mesh=None) -> float:
        """f_n = √(k_m/m_eq)/2π of the mesh between its two bodies alone,
        m_eq = 1/(λ_p²/I_p + λ_g²/I_g): the frequency the mesh model is scaled by."""
        m = self.meshes[0] if mesh is None else self._mesh(mesh)
        m_eq = equivalent_mass(self.bodies[self.index(m.pinion)].inertia,
                               self.bodies[self.index(m.gear)].inertia, m.radius_pinion,
                               m.radius_gear)
        return math.sqrt(m.mesh_stiffness / m_eq) / (2 * math.pi)
