"""What a motion settles on, for any model with a flow (the mesh ``Model`` or a system of
several states such as ``SystemModel``; notebook 11): periodic, quasi-periodic, chaotic or
unbounded.

From ``state`` at Ω the motion is settled, then its stroboscopic samples (one per forcing
period) are recorded and its Lyapunov exponents of the stroboscopic map are averaged over
``periods`` periods (Benettin: the monodromy of each chunk of periods applied to an
orthonormal frame, re-orthonormalised by QR), with the error of λ₁ estimated as
|λ₁(n) − λ₁(n/2)|.  The verdict:

* **periodic** (period p ≤ ``record // 2``): the samples repeat after p periods, or they
  contract (λ₁ < −2·error) onto a stable orbit that Newton finds from the last sample;
* **quasi-periodic**: no period, |λ₁| ≤ ``ZERO_SHARE``·|λ₂| (λ₁ is the torus' zero exponent,
  ten times closer to 0 than the next), λ₂ < 0,
  and a discrete spectrum of the samples: at least ``LINE_POWER`` of the power of u lies in
  the lines k·ν (k = 1 … 4, folded into [0, ½]) of one frequency ν, the rotation number
  (a second frequency ν·Ω besides the forcing Ω, incommensurate with it: it is no p/q
  with q ≤ record/2, or the samples would repeat);
* **chaotic**: λ₁ > 0 and λ₁ > 2·error, on a settled motion (a growing one, e.g. leaving
  an unstable orbit along its unstable pair, has λ₁ > 0 too);
* **unbounded**: |state| passed ``escape`` (default ``ESCAPE`` static deflections);
* **not settled**: none of these, or the peak-to-peak u still changing after
  ``max_settle`` periods (a slow transient, e.g. near a bifurcation, or a slow escape).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..engine.integrator import flow
from ..model import validation as check
from ..solvers.shooting import ShootingError, periodic_orbit
from .sweep import detect_period
from .unbounded import escape_threshold

__all__ = ["Motion", "classify_motion", "MOTION_KINDS"]

MOTION_KINDS = ("periodic", "quasi-periodic", "chaotic", "unbounded", "not settled")
LINE_POWER = 0.9   # share of the samples' spectral power in the lines k ν: a discrete spectrum
ZERO_SHARE = 0.1   # |λ₁| below this share of |λ₂|: λ₁ is the torus' zero exponent
SETTLED_RTOL = 1e-6
SETTLED_SPREAD = 1e-2  # spread of the stroboscopic u over two settling runs' second halves
SPREAD_FLOOR = 1e-9    # … or both spreads below this (relative): settled on a periodic orbit
CHUNK = 4          # periods per monodromy product between re-orthonormalisations
MAX_RUN = 200_000  # periods of one settling run or of the exponents' average (work)


@dataclass
class Motion:
    """The verdict ``kind`` (``MOTION_KINDS``) on the motion at ``omega``: its ``period``
    (periodic; else 0), its Lyapunov exponents per unit τ ``lyapunov`` (descending) and the
    error of λ₁ ``error``, the rotation number ``rotation`` (ν: the second frequency over
    the forcing frequency, quasi-periodic; else NaN) with the share ``line_power`` of the
    spectrum in its lines, the stroboscopic ``samples``, the extremes of u over the recorded
    periods and the last state ``state``."""

    omega: float
    kind: str
    period: int
    lyapunov: np.ndarray
    error: float
    rotation: float
    line_power: float
    samples: np.ndarray
    u_max: float
    u_min: float
    state: np.ndarray

    @property
    def second_frequency(self) -> float:
        """ν·Ω: the second frequency of a quasi-periodic motion (units of ω_n)."""
        return self.rotation * self.omega


def _lines(u):
    """(ν, share): the dominant frequency of the samples u (cycles per sample, in (0, ½])
    and the share of the power (mean removed) within 3 bins of its first four harmonics."""
    u = np.asarray(u, dtype=float) - np.mean(u)
    p = np.abs(np.fft.rfft(u * np.hanning(len(u)))) ** 2
    f = np.fft.rfftfreq(len(u))
    total = p[1:].sum()
    if not total > 0:
        return math.nan, 0.0
    i = int(np.argmax(p[1:])) + 1
    nu = f[i]
    near = np.zeros(len(p), bool)
    for k in range(1, 5):
        fk = (k * nu) % 1.0
        fk = min(fk, 1.0 - fk)
        near |= np.abs(f - fk) <= 3.0 * (f[1] - f[0])
    near[0] = False
    return float(nu), float(p[near].sum() / total)


def classify_motion(model, omega, state, settle=1000, max_settle=20_000, periods=2000,
                    record=64, escape=None) -> Motion:
    """The ``Motion`` from ``state`` at ``omega`` (see the module docstring).  It settles
    in runs of ``settle`` periods until the spread of the stroboscopic u over the second
    half of a run changes by less than ``SETTLED_SPREAD`` (relative) from the run before (at most
    ``max_settle`` periods: then the verdict is "not settled" unless it escaped); then
    ``record`` stroboscopic samples for the period and ``periods`` for the exponents and
    the spectrum."""
    check.model(model, systems=True)
    omega = check.omega(omega)
    n = model.n_states
    state = check.state("state", state, n=n)
    settle = check.count("settle", settle, 1, MAX_RUN)
    max_settle = check.count("max_settle", max_settle, settle, 50 * MAX_RUN)
    periods = check.count("periods", periods, 2 * CHUNK, MAX_RUN)
    record = check.count("record", record, 2, 4096)
    limit = escape_threshold(model) if escape is None else check.real(
        "escape", escape, 0.0, None, lo_open=True, what="|state| beyond which a run escaped")
    T = 2.0 * math.pi / omega

    def out(kind, s, samples, le=None, err=math.nan, period=0, nu=math.nan, share=0.0,
            um=math.nan, un=math.nan):
        return Motion(omega, kind, period, np.full(n, np.nan) if le is None else le, err,
                      nu, share, samples, um, un, s)

    s, spread, done, settled = np.asarray(state, dtype=float), math.nan, 0, False
    while done < max_settle:
        fl = flow(model, omega, s, periods=settle, record_from=settle // 2)
        s, done = fl.state, done + settle
        if not (np.all(np.isfinite(s)) and np.max(np.abs(s)) < limit):
            return out("unbounded", s, fl.poincare[-1:])
        half = fl.poincare[settle // 2:, 0]
        new = float(np.ptp(half))  # the spread of the stroboscopic u: 0 on an orbit
        if abs(new - spread) <= SETTLED_SPREAD * new + SPREAD_FLOOR * max(1.0, abs(half[-1])):
            settled = True
            break
        spread = new
    fl = flow(model, omega, s, periods=record)
    samples = fl.poincare[1:]
    if not np.max(np.abs(samples)) < limit:
        return out("unbounded", fl.state, samples)
    p = detect_period(samples, SETTLED_RTOL, max_period=record // 2)
    if p:
        return out("periodic", fl.state, samples, period=p, um=fl.u_max, un=fl.u_min)
    s, Q = fl.state, np.eye(n)
    acc, half, strobe = np.zeros(n), None, [s]
    umax, umin = -math.inf, math.inf
    chunks = max(2, periods // CHUNK)
    for k in range(chunks):
        fl = flow(model, omega, s, periods=CHUNK, variational=True)
        s = fl.state
        if not (np.all(np.isfinite(s)) and np.max(np.abs(s)) < limit):
            return out("unbounded", s, np.array(strobe))
        strobe += list(fl.poincare[1:])
        umax, umin = max(umax, fl.u_max), min(umin, fl.u_min)
        Q, R = np.linalg.qr(fl.monodromy @ Q)
        acc += np.log(np.abs(np.diag(R)))
        if k == chunks // 2 - 1:
            half = acc[0] / ((k + 1) * CHUNK * T)
    le = np.sort(acc / (chunks * CHUNK * T))[::-1]
    err = abs(le[0] - half)
    strobe = np.array(strobe)
    nu, share = _lines(strobe[:, 0])
    if le[0] < -2 * err:  # contracting: a periodic orbit of a longer period, or not yet
        orb = _periodic_nearby(model, omega, strobe, record)
        if orb is not None:
            return out("periodic", orb.state0, orb.stroboscopic(), period=orb.period,
                       um=orb.u_max, un=orb.u_min)
    if not settled:
        kind = "not settled"
    elif le[0] > 0 and le[0] > 2 * err:
        kind = "chaotic"
    elif n > 1 and le[1] < 0 and abs(le[0]) <= ZERO_SHARE * abs(le[1]) \
            and share >= LINE_POWER:
        kind = "quasi-periodic"
    else:
        kind = "not settled"
    return out(kind, s, strobe, le, err, nu=nu if kind == "quasi-periodic" else math.nan,
               share=share, um=umax, un=umin)


def _periodic_nearby(model, omega, strobe, record):
    """A stable periodic orbit (period ≤ record/2) that the contracting samples ``strobe``
    approach: the period where the last ``record`` samples nearly repeat (1e-3), refined by
    Newton from the last sample; None when there is none."""
    p = detect_period(strobe[-record:], 1e-3, max_period=record // 2)
    if not p:
        return None
    try:
        orb = periodic_orbit(model, omega, period=p, guess=strobe[-1])
    except (ShootingError, ValueError):
        return None
    return orb if orb.stable else None
