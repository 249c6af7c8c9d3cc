"""Sourced parameter sets.

``seed_hypoid()`` is the numerical example of the source document (inertias, mean mesh
stiffness, ζ, backlash, TE and stiffness variation), completed where it is silent:

* geometry: ISO 23509:2016 Annex F example F.3 (Gleason face-milled hypoid, z = 13/42,
  d_m1 = 53.383 mm, β_m1 = 50°), as transcribed in a public ISO 23509 calculator's self-test;
* effective (directional) radius of the pinion λ_p = r_m1 cos α_n cos β_m1 with α_n = 20°:
  only the tangential part of the normal mesh force makes torque.  The gear's is set to
  λ_g = λ_p z_g/z_p so that the pair is kinematically consistent (the ISO gear data give
  λ_g/λ_p = 3.2314 against 42/13 = 3.2308);
* Δk/k_mean = 0.3 is read as the cosine amplitude α_1 of the first mesh harmonic;
* pinion torque 50 N·m (F ≈ 1.24): a light final-drive load at which the teeth separate
  near the primary resonance (docs/validation.md §8; §6.4(c): no contact loss needs
  0.2 F < ε < 0.4 F when k and TE are in phase).
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from . import validation as check
from .kinematics import directional_radii, fit_radii
from .mesh import GearPair, Model
from .system import Body, GearSystem, Shaft, Torque

__all__ = ["seed_hypoid", "seed_driveline", "seed_contact_path", "kahraman_singh_1991",
           "iso_f3_effective_radii", "ContactPath"]

ISO_F3 = dict(teeth_pinion=13, teeth_gear=42, d_m1=53.383e-3, d_m2=141.877e-3,
              beta_m1=50.0, beta_m2=38.6, pressure_angle=20.0)


def iso_f3_effective_radii(pressure_angle_deg: float = ISO_F3["pressure_angle"]):
    """(λ_p, λ_g) [m] for ISO 23509 Annex F.3: λ = r_m cos α_n cos β_m (pinion),
    λ_g = λ_p z_g/z_p (kinematic consistency)."""
    an = math.radians(pressure_angle_deg)
    lam_p = 0.5 * ISO_F3["d_m1"] * math.cos(an) * math.cos(math.radians(ISO_F3["beta_m1"]))
    return lam_p, lam_p * ISO_F3["teeth_gear"] / ISO_F3["teeth_pinion"]


def seed_hypoid(torque_pinion: float = 50.0) -> GearPair:
    """The seed's hypoid final drive, completed with ISO 23509 F.3 geometry (see module doc)."""
    lam_p, lam_g = iso_f3_effective_radii()
    return GearPair(
        inertia_pinion=5.0e-4, inertia_gear=5.0e-3,
        radius_pinion=lam_p, radius_gear=lam_g,
        mesh_stiffness=2.5e8, damping_ratio=0.05, backlash=2.0e-5,
        te=[1.0e-6], stiffness_variation=[0.3],
        torque_pinion=torque_pinion,
        teeth_pinion=ISO_F3["teeth_pinion"], teeth_gear=ISO_F3["teeth_gear"],
        name="seed hypoid example (ISO 23509 F.3 geometry, 13/42)",
        notes="Seed table + ISO 23509 F.3 effective radii; Δk/k read as α_1.",
    )


# The seed driveline's input and output inertias and shafts: I₁ (flange and propshaft end)
# and I₄ (differential and axle, at the gear) chosen, k₁ and k₂ solved (4 digits) so that
# the first two torsional modes lie at 0.30 and 0.70 of the mesh natural frequency
# (2594 Hz); each shaft damped at 2 % of critical on its own two-body mode.
DRIVELINE = dict(inertia_input=1.0e-3, inertia_output=2.0e-2, stiffness_input=4.879e4,
                 stiffness_output=4.458e5, shaft_damping_ratio=0.02)


class ContactPath(NamedTuple):
    """One mesh cycle of a contact path as a tooth-contact-analysis tool exports it:
    ``position`` ∈ [0, 1), the mesh point [m] and the unit line of action per sample, the
    unit axis directions and a point on each axis [m] (``kinematics.directional_radii``)."""

    position: np.ndarray
    mesh_point: np.ndarray
    line_of_action: np.ndarray
    axis_pinion: np.ndarray
    axis_gear: np.ndarray
    origin_pinion: np.ndarray
    origin_gear: np.ndarray

    def radii(self):
        """(λ_p, λ_g) [m] at the samples."""
        return directional_radii(self.mesh_point, self.line_of_action, self.axis_pinion,
                                 self.axis_gear, self.origin_pinion, self.origin_gear)


def seed_contact_path(samples: int = 64) -> ContactPath:
    """An illustrative contact path for the seed pair (not a measured one: replace it by a
    TCA export).  Pinion axis z, gear axis x (90° shaft angle), the gear axis 60 mm
    (before scaling) below the pinion's; the load-weighted mesh point circles over the
    face once per mesh cycle, and the line of action is the direction nearest a nominal
    one that keeps the action conjugate (n·w = 0, w = a_g × (r − o_g) − (z_g/z_p)
    a_p × (r − o_p), so λ_g/λ_p = z_g/z_p at every sample).  Scaled so that the mean
    radii are the seed pair's; the radii then vary by about 4.6 % (first harmonic) and
    2 % (second)."""
    samples = check.count("samples", samples, 7, 100_000, what="per mesh cycle, enough "
                          "for three harmonics")
    gp = seed_hypoid()
    ratio = gp.teeth_gear / gp.teeth_pinion
    x = np.arange(samples) / samples
    th = 2.0 * np.pi * x
    a_p, a_g = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    o_p, o_g = np.zeros(3), np.array([0.0, 0.0, -0.06])
    r = np.column_stack([0.004 * np.cos(th), 0.016 + 0.0015 * np.sin(th),
                         -0.004 + 0.003 * np.cos(th + 0.5)])
    n0 = np.array([-0.8, 0.2, 0.5]) / math.sqrt(0.93)
    w = np.cross(a_g, r - o_g) - ratio * np.cross(a_p, r - o_p)
    n = n0 - (w @ n0)[:, None] * w / np.sum(w * w, axis=1)[:, None]
    n /= np.linalg.norm(n, axis=1)[:, None]
    lam_p = directional_radii(r, n, a_p, a_g, o_p, o_g)[0]
    scale = gp.radius_pinion / float(np.mean(lam_p))
    return ContactPath(x, scale * r, n, a_p, a_g, scale * o_p, scale * o_g)


def seed_driveline(torque_pinion: float = 50.0, time_varying_radii: bool = False
                   ) -> GearSystem:
    """The seed pair in a torsional driveline: input inertia I₁ — shaft (k₁, c₁) — pinion
    — mesh — gear — shaft (k₂, c₂) — output inertia I₄, the torque T₁ on I₁ and the load
    T₄ = T₁ λ_g/λ_p against it on I₄ (``DRIVELINE``: modes 1 and 2 at 0.30 and 0.70 of
    the mesh natural frequency).  ``time_varying_radii``: the mesh's directional radii
    vary over the mesh cycle as those of ``seed_contact_path()`` (three harmonics fitted
    by ``kinematics.fit_radii``; their means are the seed pair's)."""
    gp = seed_hypoid(torque_pinion)
    mesh = GearSystem.from_pair(gp).meshes[0]
    if check.flag("time_varying_radii", time_varying_radii):
        path = seed_contact_path()
        fit = fit_radii(path.position, *path.radii(), harmonics=3)
        mesh = dataclasses.replace(mesh, radius_variation=fit.variation,
                                   radius_phase=fit.phase)
    d = DRIVELINE

    def damping(k, ia, ib):  # ζ_s of the two-body mode of a shaft between ia and ib
        return 2.0 * d["shaft_damping_ratio"] * math.sqrt(k * ia * ib / (ia + ib))

    k1, k2 = d["stiffness_input"], d["stiffness_output"]
    return GearSystem(
        (Body("input", d["inertia_input"]), Body("pinion", gp.inertia_pinion),
         Body("gear", gp.inertia_gear), Body("output", d["inertia_output"])),
        (Shaft("input shaft", "input", "pinion", k1,
               damping(k1, d["inertia_input"], gp.inertia_pinion)),
         Shaft("output shaft", "gear", "output", k2,
               damping(k2, gp.inertia_gear, d["inertia_output"]))),
        (mesh,),
        (Torque("input", torque_pinion), Torque("output", -gp.gear_torque)),
        name="seed hypoid driveline (4 bodies" +
             (", time-varying radii)" if time_varying_radii else ")"))


def kahraman_singh_1991() -> GearPair:
    """Kahraman & Singh (1991) spur pair, as in a public reimplementation
    (docs/validation.md §1.1): unity ratio, 16 teeth, base radius 50 mm,
    I = 0.00115 kg m², k_m = 3.8e8 N/m, b = 0.1 mm (half backlash), ζ = 0.05, F = 0.1,
    k = 1 − 0.2 cos Ωτ − 0.1 cos 2Ωτ − 0.05 cos 3Ωτ (phases π), TE/b = 0.01, 0.004, 0.002.
    """
    b = 1.0e-4
    k = 3.8e8
    r = 0.05
    return GearPair(
        inertia_pinion=0.00115, inertia_gear=0.00115, radius_pinion=r, radius_gear=r,
        mesh_stiffness=k, damping_ratio=0.05, backlash=2 * b,
        te=[0.01 * b, 0.004 * b, 0.002 * b], stiffness_variation=[0.2, 0.1, 0.05],
        stiffness_phase=[math.pi] * 3,
        torque_pinion=0.1 * k * b * r, teeth_pinion=16, teeth_gear=16,
        name="Kahraman & Singh 1991 spur pair",
    )


def seed_model() -> Model:
    """Shortcut: the nondimensional model of ``seed_hypoid()``."""
    return seed_hypoid().model()
