"""Results of continuation: ``Branch`` (arrays along a solution branch) and
``SpecialPoint`` (located folds and period-doubling points), with a summary table,
CSV/JSON export and a plot (stable solid, unstable dashed, special points marked)."""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .shooting import NEUTRAL, regime_of

__all__ = ["Branch", "SpecialPoint"]


@dataclass
class SpecialPoint:
    """A located special point on a branch.

    ``kind``: "fold" (a multiplier passes +1), "period-doubling" (−1), "grazing" (u_min or
    u_max of the orbit crosses ±1; ``note`` says which) or "peak" (a local maximum of u_max
    along the branch: the resonance peak).  ``branch``: its branch number in a
    ``Diagram`` (None on a lone Branch)."""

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

    @property
    def regime(self) -> str:
        return regime_of(self.u_min)

    def mesh_force(self, model):
        """(max, min) of the dynamic mesh force over this orbit (units of k_mean b)."""
        return _orbit_force(model.replace(load=self.load), self.omega, self.state, self.period)

    def as_dict(self, gear_pair=None, model=None):
        d = dict(kind=self.kind, period=self.period, omega=self.omega, load=self.load,
                 u_max=self.u_max, u_min=self.u_min, regime=self.regime,
                 mu1=str(complex(self.multipliers[0])), mu2=str(complex(self.multipliers[1])),
                 note=self.note)
        if self.branch is not None:
            d["branch"] = self.branch
        if gear_pair is not None:
            force = self.mesh_force(model) if model is not None else None
            d.update(_engineering(gear_pair, self.omega, self.u_max, self.u_min, force))
        return d


def _engineering(gp, omega, u_max, u_min, force=None):
    """Engineering units; ``force`` = (max, min) of the nondimensional dynamic mesh force."""
    d = dict(pinion_rpm=float(gp.pinion_rpm(omega)), mesh_hz=float(gp.mesh_hz(omega)),
             dte_pp_um=float(gp.dte_um(u_max - u_min)))
    if force is not None:
        d.update(mesh_force_max_n=float(gp.force_scale * force[0]),
                 mesh_force_min_n=float(gp.force_scale * force[1]))
    return d


def _orbit_force(model, omega, state, period):
    """(max, min) over the orbit of w = k f(u) + 2ζ u' (units of k_mean b)."""
    from .integrate import default_steps
    from .timeresponse import time_response
    tr = time_response(model, omega, state=state, transient=0, periods=period,
                       steps_per_period=default_steps(omega, model.harmonics))
    return float(tr.mesh_force.max()), float(tr.mesh_force.min())


@dataclass
class Branch:
    """Points along a branch of period-``period`` orbits.

    Arrays (one entry per point): ``omega``, ``load``, ``state`` (n, 2) at phase 0,
    ``u_max``, ``u_min`` (located), ``multipliers`` (n, 2) complex, ``stable``;
    ``parameter`` names the continuation parameter ("omega" or "load")."""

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
    origin: str = ""  # how the branch was found ("period-1", "period doubling of …", …)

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
    def regime(self) -> np.ndarray:
        return np.array([regime_of(u) for u in self.u_min])

    @property
    def values(self) -> np.ndarray:
        """The continuation parameter along the branch."""
        return self.omega if self.parameter == "omega" else self.load

    def __len__(self):
        return len(self.omega)

    def mesh_force_extremes(self) -> np.ndarray:
        """(n, 2) max and min over each orbit of the dynamic mesh force
        w = k(τ) f(u) + 2ζ u' (in units of k_mean b), sampled on the orbit's integration
        grid of N steps per period (relative error ≤ π²/(2N²), about 4e-4)."""
        cached = self.__dict__.get("_force")
        if cached is not None:
            return cached
        out = np.empty((len(self), 2))
        for i in range(len(self)):
            m = self.model if self.parameter == "omega" else self.model.replace(
                load=self.load[i])
            out[i] = _orbit_force(m, self.omega[i], self.state[i], self.period)
        self.__dict__["_force"] = out
        return out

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
            row = (f"{p.kind:<16}{p.period:>6}{p.omega:>13.8f}{p.load:>10.5g}{p.u_max:>11.6f}"
                   f"{p.u_min:>11.6f}  {p.regime:<13}{np.max(np.abs(p.multipliers)):>9.5f}")
            if gear_pair is not None:
                e = _engineering(gear_pair, p.omega, p.u_max, p.u_min,
                                 p.mesh_force(self.model))
                row += (f"{e['pinion_rpm']:>9.0f}{e['mesh_hz']:>10.1f}{e['dte_pp_um']:>12.3f}"
                        f"{e['mesh_force_max_n']:>10.0f}")
            lines.append(row)
        if not self.special_points:
            lines.append("(none)")
        return "\n".join(lines)

    def rows(self, gear_pair=None):
        out = []
        force = self.mesh_force_extremes() if gear_pair is not None else None
        for i in range(len(self)):
            mu = self.multipliers[i]
            d = dict(omega=float(self.omega[i]), load=float(self.load[i]),
                     u0=float(self.state[i, 0]), du0=float(self.state[i, 1]),
                     u_max=float(self.u_max[i]), u_min=float(self.u_min[i]),
                     stable=bool(self.stable[i]), regime=regime_of(self.u_min[i]),
                     mu1_re=mu[0].real, mu1_im=mu[0].imag, mu2_re=mu[1].real,
                     mu2_im=mu[1].imag)
            if gear_pair is not None:
                d.update(_engineering(gear_pair, self.omega[i], self.u_max[i], self.u_min[i],
                                      force[i]))
            out.append(d)
        return out

    def to_csv(self, path, gear_pair=None) -> Path:
        return write_rows_csv(path, self.rows(gear_pair))

    def to_json(self, path, gear_pair=None) -> Path:
        path = Path(path)
        doc = dict(period=self.period, parameter=self.parameter,
                   model=_model_dict(self.model), points=self.rows(gear_pair),
                   special_points=[p.as_dict(gear_pair, self.model)
                                   for p in self.special_points])
        path.write_text(json.dumps(doc, indent=1))
        return path

    def plot(self, ax=None, quantity="u_max", x="omega", gear_pair=None, label=None,
             color=None, mark_special=True):
        """Plot ``quantity`` (an array name, e.g. "u_max", "u_min", "half_peak_to_peak")
        against ``x`` ("omega", "load", or with a gear pair "rpm"/"hz"); stable solid,
        unstable dashed, folds (o) and period doublings (s) marked."""
        from .plotting import plot_branch
        return plot_branch(self, ax=ax, quantity=quantity, x=x, gear_pair=gear_pair,
                           label=label, color=color, mark_special=mark_special)


def write_rows_csv(path, rows) -> Path:
    """Write a list of equal-keyed dicts as a CSV table with a header line."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def _model_dict(m):
    return dict(zeta=m.zeta, load=m.load, stiffness=list(m.stiffness), te=list(m.te),
                stiffness_phase=list(m.stiffness_phase), te_phase=list(m.te_phase),
                coast_ratio=m.coast_ratio, external_force=list(m.external_force))
