"""Results of continuation: ``Branch`` (arrays along a solution branch) and
``SpecialPoint`` (located folds and period-doubling points), with a summary table,
CSV/JSON export and a plot (stable solid, unstable dashed, special points marked)."""
from __future__ import annotations

import csv
import enum
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..model.axes import model_fields
from ..solvers.continuation import Status
from ..engine.integrator import flow, orbit_forces, orbit_forces_unchecked, steps_for
from ..model.mesh import Model, regime_of
from .plotting import plot_branch
from ..solvers.shooting import NEUTRAL

__all__ = ["Branch", "BranchOrbit", "PointKind", "SpecialPoint", "Divergence",
           "orbit_mesh_force"]


class Divergence(NamedTuple):
    """An end of a branch that grows without bound: cut at ``omega_cut`` where the half
    peak-to-peak was ``amplitude_cut``, on its way to the asymptote ``omega_star`` (an edge
    of the unbounded band: Ω → Ω* as (u_max − u_min)/2 → ∞)."""

    omega_star: float
    omega_cut: float
    amplitude_cut: float


class PointKind(str, enum.Enum):
    """The kind of a special point, as data: it equals, prints and exports as its name
    ("fold", "period-doubling", "grazing", "peak", "neimark-sacker")."""

    FOLD = "fold"                        # a multiplier passes +1 (a turning point in Ω)
    PERIOD_DOUBLING = "period-doubling"  # a multiplier passes −1
    GRAZING = "grazing"                  # an extreme of u crosses a flank boundary ±1
    PEAK = "peak"                        # a local maximum of u_max along the branch
    NEIMARK_SACKER = "neimark-sacker"    # a complex pair of multipliers crosses |μ| = 1

    __str__ = str.__str__
    __format__ = str.__format__

    def __repr__(self):
        return repr(self.value)


class BranchOrbit(NamedTuple):
    """An orbit of a branch at Ω, interpolated linearly between the branch points
    ``index`` and ``index + 1`` (one segment) at ``t`` ∈ [0, 1]; ``stable`` when both are."""

    index: int
    t: float
    omega: float
    state: np.ndarray
    u_max: float
    u_min: float
    stable: bool


@dataclass
class SpecialPoint:
    """A located special point on a branch.

    ``kind``: "fold" (a multiplier passes +1), "period-doubling" (−1), "grazing" (u_min or
    u_max of the orbit crosses ±1; ``note`` says which) or "peak" (a local maximum of u_max
    along the branch: the resonance peak).  ``branch``: its branch number in a
    ``Diagram`` (None on a lone Branch).  ``model`` (at the point's load) and
    ``monodromy`` are what branch switching needs (``switch``)."""

    kind: str
    omega: float
    load: float
    u_max: float
    u_min: float
    multipliers: np.ndarray
    state: np.ndarray
    period: int = 1
    index: int = 0  # position in the branch arrays (the point after it)
    note: str = ""
    branch: int | None = None
    model: object = field(default=None, repr=False)
    monodromy: np.ndarray | None = field(default=None, repr=False)

    @property
    def regime(self) -> str:
        """The impact regime of the orbit; "grazing" at a grazing point, which lies on a
        flank (u_min or u_max = ±1) by construction, so that no sign of round-off decides
        between the regimes on either side (``note`` says which flank)."""
        if self.kind == "grazing":
            return "grazing"
        return regime_of(self.u_min, self.u_max)

    @property
    def omega_text(self) -> str:
        """Ω for a table, 13 characters, with the digits the location guarantees: 8 decimals
        for a root of a test function (located to 1e-12 in arclength), 6 for a resonance
        peak (a maximum of u_max is flat: its Ω is located to about 1e-6 of the bracket)."""
        return f"{self.omega:>11.6f}  " if self.kind == "peak" else f"{self.omega:>13.8f}"

    @property
    def critical_vector(self) -> np.ndarray:
        """Unit eigenvector of M for the critical multiplier (−1 at a period doubling, +1
        at a fold; the one nearest the unit circle otherwise)."""
        if self.monodromy is None:
            raise ValueError("this special point carries no monodromy")
        mu, vecs = np.linalg.eig(self.monodromy)
        target = {"period-doubling": -1.0, "fold": 1.0}.get(self.kind)
        i = int(np.argmin(np.abs(mu - target)) if target is not None
                else np.argmin(np.abs(np.abs(mu) - 1.0)))
        v = np.real(vecs[:, i])
        return v / np.linalg.norm(v)

    def mesh_force(self, model=None):
        """(max, min) of the dynamic mesh force over this orbit (units of k_mean b),
        computed once (one integration of the orbit) and kept."""
        cached = self.__dict__.get("_force")
        if cached is None:
            m = model.replace(load=self.load) if model is not None else self.model
            if m is None:
                raise ValueError("mesh_force needs the model (this point carries none)")
            cached = orbit_mesh_force(m, self.omega, self.state, self.period)
            self.__dict__["_force"] = cached
        return cached

    @property
    def mesh_force_known(self):
        """The cached (max, min) mesh force, or None when not computed."""
        return self.__dict__.get("_force")

    def as_dict(self, gear_pair=None, model=None):
        d = dict(kind=self.kind, period=self.period, omega=self.omega, load=self.load,
                 u_max=self.u_max, u_min=self.u_min, regime=self.regime,
                 mu1=str(complex(self.multipliers[0])), mu2=str(complex(self.multipliers[1])),
                 note=self.note)
        if self.branch is not None:
            d["branch"] = self.branch
        if gear_pair is not None:
            d.update(_engineering(gear_pair, self.omega, self.u_max, self.u_min,
                                  self.mesh_force_known))
        return d


def _engineering(gp, omega, u_max, u_min, force=None):
    """Engineering units; ``force`` = (max, min) of the nondimensional dynamic mesh force."""
    d = dict(pinion_rpm=float(gp.pinion_rpm(omega)), mesh_hz=float(gp.mesh_hz(omega)),
             dte_pp_um=float(gp.dte_um(u_max - u_min)))
    if force is not None:
        d.update(mesh_force_max_n=float(gp.force_scale * force[0]),
                 mesh_force_min_n=float(gp.force_scale * force[1]))
    return d


def engineering_columns(gp, p, mesh_hz=False) -> str:
    """A special point's table columns in engineering units: rpm, (mesh Hz,) p-p DTE [µm]
    and the largest mesh force [N] ("-" until ``mesh_force_extremes`` has run)."""
    e = _engineering(gp, p.omega, p.u_max, p.u_min, p.mesh_force_known)
    w = e.get("mesh_force_max_n")
    return (f"{e['pinion_rpm']:>9.0f}" + (f"{e['mesh_hz']:>10.1f}" if mesh_hz else "")
            + f"{e['dte_pp_um']:>12.3f}" + (f"{w:>10.0f}" if w is not None else f"{'-':>10}"))


def orbit_mesh_force(model, omega, state, period):
    """(max, min) over a periodic orbit of the dynamic mesh force w = k(τ) f(u) + 2ζ u'
    (units of k_mean b), sampled on the integration grid of the default step policy; of
    a system of several states, the force of its response mesh (``response_mesh``)."""
    if isinstance(model, Model):  # the kernel itself: flow's argument checks cost 2.6×
        w = orbit_forces_unchecked(model, np.array([float(omega)]),
                                   np.asarray(state, dtype=float).reshape(1, 2), period,
                                   np.array([steps_for(model, omega)], dtype=np.int64))[0]
        return float(w[0]), float(w[1])
    hist = flow(model, omega, state, periods=period, history=True,
                steps_per_period=steps_for(model, omega)).history
    tau, u, du = hist.T
    mesh = getattr(model, "response_mesh", model)
    w = mesh.mesh_force(u, du, mesh.stiffness_at(tau, omega))
    return float(w.max()), float(w.min())


def orbit_mesh_forces(model, omega, states, period) -> np.ndarray:
    """(n, 2): ``orbit_mesh_force`` of the orbits through each of ``states`` (rows) at
    ``omega`` (one per state), the same numbers, in one parallel compiled call for a
    ``Model``."""
    states = np.asarray(states, dtype=float).reshape(len(omega), -1)
    if not len(states):
        return np.empty((0, 2))
    if isinstance(model, Model):
        return orbit_forces(model, np.asarray(omega, dtype=float), states, period)
    return np.array([orbit_mesh_force(model, w, s, period) for w, s in zip(omega, states)])


class TableExport:
    """``to_csv`` (one row per point) and ``to_json`` (the whole result) of a result with
    ``rows(gear_pair)`` and ``_document(gear_pair)``."""

    def to_csv(self, path, gear_pair=None) -> Path:
        return write_rows_csv(path, self.rows(gear_pair))

    def to_json(self, path, gear_pair=None) -> Path:
        return write_json(path, self._document(gear_pair))


@dataclass
class Branch(TableExport):
    """Points along a branch of period-``period`` orbits.

    Arrays (one entry per point): ``omega``, ``load``, ``state`` (n, 2) at phase 0,
    ``u_max``, ``u_min`` (located), ``multipliers`` (n, 2) complex, ``stable``;
    ``parameter`` names the continuation parameter ("omega" or "load"); ``notes``: the
    special points that were detected but not located, or dropped (outside their bracket
    or the range, not finite), and why."""

    model: object
    period: int
    parameter: str
    omega: np.ndarray
    load: np.ndarray
    state: np.ndarray
    u_max: np.ndarray
    u_min: np.ndarray
    multipliers: np.ndarray
    special_points: list = field(default_factory=list)
    newton_iterations: np.ndarray = None
    steps: np.ndarray = None
    segment: np.ndarray = None  # separately traced pieces (see frequency_response)
    end_reason: str = ""  # why the continuation ended (bound, merge, stall, max_points)
    status: Status | None = None  # why it ended, as data (BOUND, CLOSED_LOOP, MERGED, …)
    origin: str = ""  # how the branch was found ("period-1", "period doubling of …", …)
    divergences: tuple = ()  # a Divergence per end that grows without bound (status UNBOUNDED)
    ends: tuple = ()  # the Status that ended each traced end (one per direction or segment)
    amplitude_cuts: tuple = ()  # Ω of each end cut by max_amplitude (Status.AMPLITUDE_BOUND)
    notes: list = field(default_factory=list)  # special points dropped or not located, why
    settings: object = None  # the ContinuationSettings the branch was traced with
    parent: tuple | None = None  # in a Diagram: (branch, special-point index) it was born at

    def __post_init__(self):
        if self.segment is None:
            self.segment = np.zeros(len(self.omega), dtype=int)

    @property
    def stable(self) -> np.ndarray:
        """max |μ| < 1 − NEUTRAL at each point (bifurcation points are not stable)."""
        return np.max(np.abs(self.multipliers), axis=1) < 1.0 - NEUTRAL

    @property
    def half_peak_to_peak(self) -> np.ndarray:
        return 0.5 * (self.u_max - self.u_min)

    @property
    def peak_to_peak(self) -> np.ndarray:
        """u_max − u_min, the peak-to-peak DTE over b (as the envelope's ``dte_pp``)."""
        return self.u_max - self.u_min

    @property
    def regime(self) -> np.ndarray:
        return np.array([regime_of(a, b) for a, b in zip(self.u_min, self.u_max)])

    @property
    def values(self) -> np.ndarray:
        """The continuation parameter along the branch."""
        return self.omega if self.parameter == "omega" else self.load

    def __len__(self):
        return len(self.omega)

    @property
    def unbounded(self) -> bool:
        """An end of the branch grows without bound (towards ``asymptotes``: edges of the
        unbounded band, where the engaged mesh is parametrically unstable)."""
        return bool(self.divergences)

    def at(self, omega) -> list:
        """The branch's orbits at Ω (``BranchOrbit``): one per pair of consecutive points
        of one segment whose Ω bracket it, state and extremes interpolated linearly (a
        branch that folds passes Ω several times)."""
        om, seg, st = self.omega, self.segment, self.stable
        out = []
        hits = ((om[:-1] - omega) * (om[1:] - omega) <= 0) & (seg[:-1] == seg[1:])
        for i in np.flatnonzero(hits):
            t = 0.0 if om[i + 1] == om[i] else (omega - om[i]) / (om[i + 1] - om[i])
            out.append(BranchOrbit(
                int(i), float(t), float(omega), self.state[i] + t * (self.state[i + 1]
                                                                    - self.state[i]),
                float(self.u_max[i] + t * (self.u_max[i + 1] - self.u_max[i])),
                float(self.u_min[i] + t * (self.u_min[i + 1] - self.u_min[i])),
                bool(st[i] and st[i + 1])))
        return out

    def stable_runs(self) -> list:
        """(first, last) point indices of each run of consecutive stable points within one
        segment (a stretch of the branch that an attractor follows)."""
        runs = []
        for i in np.flatnonzero(self.stable):
            if runs and runs[-1][1] == i - 1 and self.segment[i] == self.segment[i - 1]:
                runs[-1][1] = int(i)
            else:
                runs.append([int(i), int(i)])
        return [tuple(r) for r in runs]

    @property
    def closed(self) -> bool:
        """An isolated branch traced once round: it ends back at its start point."""
        return self.status is Status.CLOSED_LOOP

    @property
    def asymptotes(self) -> tuple:
        """Ω* of each end that grows without bound (an edge of ``hl.unbounded_band``)."""
        return tuple(d.omega_star for d in self.divergences)

    def divergence_point(self, d) -> int:
        """Index of the branch point where the diverging end ``d`` was cut."""
        half = 0.5 * (self.u_max - self.u_min)
        return int(np.flatnonzero((self.omega == d.omega_cut) & (half == d.amplitude_cut))[0])

    def mesh_force_extremes(self) -> np.ndarray:
        """(n, 2) max and min over each orbit of the dynamic mesh force
        w = k(τ) f(u) + 2ζ u' (in units of k_mean b), sampled on the orbit's integration
        grid of N steps per period (relative error ≤ π²/(2N²), about 4e-4).  Computed
        once (one integration per point), then kept (``mesh_force``); the special points'
        forces are filled too."""
        cached = self.__dict__.get("_force")
        if cached is not None:
            return cached
        if self.parameter == "omega":
            out = orbit_mesh_forces(self.model, self.omega, self.state, self.period)
        else:
            out = np.empty((len(self), 2))
            for i in range(len(self)):
                out[i] = orbit_mesh_force(self.model_at(i), self.omega[i], self.state[i],
                                          self.period)
        self.__dict__["_force"] = out
        for p in self.special_points:
            p.mesh_force(self.model)
        return out

    @property
    def mesh_force(self) -> np.ndarray | None:
        """The (n, 2) mesh-force extremes if ``mesh_force_extremes()`` has run, else None
        (results and plots never integrate behind the caller's back)."""
        return self.__dict__.get("_force")

    def model_at(self, i):
        """The model at point i (the load varies along a load branch)."""
        if self.parameter == "omega":
            return self.model
        return self.model.replace(load=float(self.load[i]))

    def folds(self):
        return [p for p in self.special_points if p.kind == "fold"]

    def period_doublings(self):
        return [p for p in self.special_points if p.kind == "period-doubling"]

    def grazings(self):
        return [p for p in self.special_points if p.kind == "grazing"]

    def peaks(self):
        return [p for p in self.special_points if p.kind == "peak"]

    def __repr__(self):
        st = self.stable
        return (f"Branch(period={self.period}, {len(self)} points, {self.parameter} in "
                f"[{self.values.min():.6g}, {self.values.max():.6g}], "
                f"{int(st.sum())} stable, {len(self.special_points)} special points, "
                f"origin={self.origin!r}, end_reason={self.end_reason!r})")

    # -- reporting -----------------------------------------------------------------------
    def summary(self, gear_pair=None) -> str:
        """A table of the special points (and engineering units if ``gear_pair`` given)."""
        head = (f"{'kind':<16}{'period':>6}{'Omega':>13}{'load':>10}{'u_max':>11}"
                f"{'u_min':>11}  {'regime':<13}{'|mu|max':>9}")
        if gear_pair is not None:
            head += f"{'rpm':>9}{'mesh Hz':>10}{'DTE p-p um':>12}{'W max N':>10}"
        lines = [f"{len(self)} points, period {self.period}, "
                 f"{self.parameter} in [{self.values.min():.6g}, {self.values.max():.6g}], "
                 f"{len(self.special_points)} special points", head, "-" * len(head)]
        for p in self.special_points:
            row = (f"{p.kind:<16}{p.period:>6}{p.omega_text}{p.load:>10.5g}{p.u_max:>11.6f}"
                   f"{p.u_min:>11.6f}  {p.regime:<13}{np.max(np.abs(p.multipliers)):>9.5f}")
            if gear_pair is not None:
                row += engineering_columns(gear_pair, p, mesh_hz=True)
            lines.append(row)
        if not self.special_points:
            lines.append("(none)")
        return "\n".join(lines)

    def rows(self, gear_pair=None):
        out = []
        force = self.mesh_force if gear_pair is not None else None
        for i in range(len(self)):
            d = dict(omega=float(self.omega[i]), load=float(self.load[i])) | orbit_columns(
                self, i)
            if gear_pair is not None:
                d.update(_engineering(gear_pair, self.omega[i], self.u_max[i], self.u_min[i],
                                      None if force is None else force[i]))
            out.append(d)
        return out

    def _document(self, gear_pair=None) -> dict:
        return dict(period=self.period, parameter=self.parameter,
                    model=model_fields(self.model), points=self.rows(gear_pair),
                    special_points=[p.as_dict(gear_pair, self.model)
                                    for p in self.special_points])

    def plot(self, ax=None, quantity="u_max", x="omega", gear_pair=None, label=None,
             color=None, mark_special=True):
        """Plot ``quantity`` (an array name, e.g. "u_max", "u_min", "half_peak_to_peak")
        against ``x`` ("omega", "load", or with a gear pair "rpm"/"hz"); stable solid,
        unstable dashed, folds (o) and period doublings (s) marked."""
        return plot_branch(self, ax=ax, quantity=quantity, x=x, gear_pair=gear_pair,
                           label=label, color=color, mark_special=mark_special)


def orbit_columns(result, i) -> dict:
    """The table columns of orbit ``i`` of a result with ``state``, ``u_max``, ``u_min``,
    ``stable`` and ``multipliers`` arrays (a Branch or a Curve)."""
    mu = result.multipliers[i]
    return dict(u0=float(result.state[i, 0]), du0=float(result.state[i, 1]),
                u_max=float(result.u_max[i]), u_min=float(result.u_min[i]),
                stable=bool(result.stable[i]),
                regime=regime_of(result.u_min[i], result.u_max[i]),
                mu1_re=mu[0].real, mu1_im=mu[0].imag, mu2_re=mu[1].real, mu2_im=mu[1].imag)


def write_json(path, doc) -> Path:
    path = Path(path)
    path.write_text(json.dumps(doc, indent=1))
    return path


def write_rows_csv(path, rows) -> Path:
    """Write a list of equal-keyed dicts as a CSV table with a header line."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


