"""Hypoid mesh kinematics: the directional rotation radii along the path of contact
(notebook 11; docs/validation.md §10.2).

A tooth-contact-analysis tool exports, over one mesh cycle, the mesh point r(τ) and the
unit line-of-action n(τ).  The moment arm of the mesh force about each axis is the
directional rotation radius (Cheng & Lim 2001, J. Sound Vib. 240)

    λ_p(τ) = ((r(τ) − o_p) × n(τ)) · a_p,   λ_g(τ) = ((r(τ) − o_g) × n(τ)) · a_g,

with o, a a point on and the unit direction of each axis.  Small rotations θ_p, θ_g move
the mesh point along n by λ_p θ_p and λ_g θ_g, so the mesh deflection is
δ = λ_p(t) θ_p − λ_g(t) θ_g − e(t).

Conjugate action: the mesh point's velocities along n agree on both members,
ω_p λ_p = ω_g λ_g, so λ_p(τ)/λ_g(τ) = z_p/z_g at every instant and the two radii vary by
one common factor,

    λ_p(τ) = λ̄_p s(τ),   λ_g(τ) = λ̄_g s(τ),   s(τ) = 1 + Σ β_r cos(2π r τ + ψ_r).

Then δ = s(t) (λ̄_p θ_p − λ̄_g θ_g) − e(t): the rigid rotation (which leaves λ̄_p θ_p −
λ̄_g θ_g unchanged) still separates, and Lagrange's equations give the mesh force with the
moment arms λ(t) and a damping force on the rate δ̇ = s q̇ + ṡ q − ė, ṡ the λ̇ term
(``model.lagrange``).  What departs from a common factor is the transmission error's
rate, (ω_p λ_p − ω_g λ_g)/(ω_g λ_g) = ė/(λ_g ω_g): it belongs in the TE input, and
``fit_radii`` refuses radii whose ratio spreads more than ``CONJUGATE_TOL``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fourier import fit_mesh_series

__all__ = ["directional_radii", "fit_radii", "RadiusFit", "CONJUGATE_TOL", "RADIUS_SUM_MAX",
           "RADIUS_HARMONICS_MAX"]

CONJUGATE_TOL = 5e-3   # the largest |s_p − s_g| accepted (a TE rate of 0.5 % of the speed)
RADIUS_SUM_MAX = 0.5   # Σ|β_r| below this: the moment arms stay positive and gear-like
RADIUS_HARMONICS_MAX = 64  # harmonics of s(τ) a mesh takes (each one costs steps)


def _vectors(name, v, m=None):
    a = np.asarray(v, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must be 3-vectors [m] (shape (3,) or (samples, 3)), got "
                         f"shape {np.shape(v)}")
    if m is not None and a.shape[0] not in (1, m):
        raise ValueError(f"{name} must give one 3-vector or one per sample ({m}), got "
                         f"{a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _unit(name, v, m=None):
    a = _vectors(name, v, m)
    norm = np.linalg.norm(a, axis=1)
    if np.any(np.abs(norm - 1.0) > 1e-6):
        raise ValueError(f"{name} must be unit vectors (|v| = 1 within 1e-6), got norms in "
                         f"[{norm.min():.6g}, {norm.max():.6g}]")
    return a / norm[:, None]


def directional_radii(mesh_point, line_of_action, axis_pinion, axis_gear,
                      origin_pinion=(0.0, 0.0, 0.0), origin_gear=(0.0, 0.0, 0.0)):
    """(λ_p, λ_g) [m] at each sample: ((r − o) × n)·a for the pinion and the gear, with
    ``mesh_point`` r (samples, 3) [m], ``line_of_action`` n (samples, 3) unit vectors,
    the unit axis directions ``axis_*`` and a point ``origin_*`` [m] on each axis (n, a and
    o: one 3-vector for all samples, or one per sample)."""
    r = _vectors("mesh_point", mesh_point)
    m = r.shape[0]
    if m == 0:
        raise ValueError("mesh_point must hold at least one sample (shape (samples, 3))")
    n = np.broadcast_to(_unit("line_of_action", line_of_action, m), r.shape)
    out = []
    for axis, origin, member in ((axis_pinion, origin_pinion, "pinion"),
                                 (axis_gear, origin_gear, "gear")):
        a = _unit(f"axis_{member}", axis, m)
        o = _vectors(f"origin_{member}", origin, m)
        out.append(np.einsum("ij,ij->i", np.cross(r - o, n), np.broadcast_to(a, r.shape)))
    return out[0], out[1]


FIT_CONDITION_MAX = 1e4  # the fit's design matrix: beyond this, samples too sparse


def _well_posed(x, harmonics):
    """A ValueError when the positions ``x`` cannot resolve ``harmonics`` harmonics: the
    least-squares design matrix [1, cos 2πrx, sin 2πrx] is ill-conditioned (gaps too wide
    for the highest harmonic), so the fitted amplitudes would be noise amplified."""
    th = 2 * np.pi * x
    cols = [np.ones_like(th)]
    for r in range(1, harmonics + 1):
        cols += [np.cos(r * th), np.sin(r * th)]
    cond = float(np.linalg.cond(np.column_stack(cols)))
    if not cond <= FIT_CONDITION_MAX:
        raise ValueError(f"harmonics = {harmonics}: the positions cannot resolve that many "
                         f"harmonics (the fit's condition number is {cond:.3g}, more than "
                         f"{FIT_CONDITION_MAX:g}: the samples leave gaps too wide); sample "
                         "the whole cycle more densely or fit fewer harmonics")


@dataclass(frozen=True)
class RadiusFit:
    """The directional radii of one mesh cycle as the model takes them: the means
    ``radius_pinion``, ``radius_gear`` [m], the common factor's harmonics ``variation``
    (β_r) and ``phase`` (ψ_r [rad]); ``ratio_spread`` max |s_p − s_g| of the samples (the
    departure from conjugate action), ``max_error`` the largest residual of the fit of s."""

    radius_pinion: float
    radius_gear: float
    variation: tuple
    phase: tuple
    ratio_spread: float
    max_error: float

    def mesh_fields(self) -> dict:
        """The ``Mesh`` fields: radius_pinion, radius_gear, radius_variation, radius_phase."""
        return dict(radius_pinion=self.radius_pinion, radius_gear=self.radius_gear,
                    radius_variation=self.variation, radius_phase=self.phase)


def fit_radii(position, radius_pinion, radius_gear, harmonics=3) -> RadiusFit:
    """Fit the radii sampled at ``position`` ∈ [0, 1] of one mesh cycle (``radius_*`` [m],
    e.g. from ``directional_radii``) to their means and the common factor s(τ) = λ/λ̄
    (the mean of s_p and s_g) with ``harmonics`` harmonics (``fit_mesh_series``).  A
    ValueError when the samples are not one per position, not positive, or not conjugate
    (|s_p − s_g| > ``CONJUGATE_TOL``)."""
    x = np.asarray(position, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"position must be a 1-D sequence of positions in [0, 1] of one mesh "
                         f"cycle, got shape {x.shape}")
    lam = {}
    for name, v in (("radius_pinion", radius_pinion), ("radius_gear", radius_gear)):
        a = np.asarray(v, dtype=float)
        if a.ndim != 1 or a.size != x.size:
            raise ValueError(f"{name} must be 1-D with one radius per position ({x.size}), "
                             f"got shape {a.shape}")
        if not np.all(np.isfinite(a)) or not np.all(a > 0):
            raise ValueError(f"{name} must be positive and finite [m] (orient the axis so "
                             "that the mesh force drives the pinion and brakes the gear)")
        lam[name] = a
    means = {k: fit_mesh_series(x, v, 1).mean for k, v in lam.items()}
    sp_, sg = lam["radius_pinion"] / means["radius_pinion"], \
        lam["radius_gear"] / means["radius_gear"]
    spread = float(np.max(np.abs(sp_ - sg)))
    if spread > CONJUGATE_TOL:
        raise ValueError(f"radius_pinion, radius_gear: λ_p/λ̄_p and λ_g/λ̄_g differ by up to "
                         f"{spread:.3g} (more than {CONJUGATE_TOL:g}): conjugate action keeps "
                         "λ_p/λ_g at the tooth ratio, and what departs from it is the TE's rate "
                         "(give it as te); check the axes, origins and line of action")
    fit = fit_mesh_series(x, 0.5 * (sp_ + sg), harmonics)
    _well_posed(x, len(fit.amplitudes))
    if not fit.mean > 0:
        raise ValueError(f"radius_pinion, radius_gear: the fitted mean of s is {fit.mean:.6g} "
                         "(must be near 1): too many harmonics for these samples")
    beta = fit.amplitudes / fit.mean
    if float(np.sum(np.abs(beta))) >= RADIUS_SUM_MAX:
        raise ValueError(f"radius_pinion, radius_gear: the radii vary by Σβ_r = "
                         f"{np.sum(beta):.3g} of their mean (at most {RADIUS_SUM_MAX:g})")
    return RadiusFit(radius_pinion=float(means["radius_pinion"] * fit.mean),
                     radius_gear=float(means["radius_gear"] * fit.mean),
                     variation=tuple(float(b) for b in beta),
                     phase=tuple(float(p) for p in fit.phases), ratio_spread=spread,
                     max_error=float(fit.max_error))
