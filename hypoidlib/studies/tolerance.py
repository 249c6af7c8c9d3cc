"""Tolerance studies (notebook 10): Monte Carlo over manufacturing and operating scatter.

Each sample draws the varied parameters of a ``GearPair`` (TE amplitude, backlash, mesh
stiffness variation, torque, damping), or of a ``GearSystem`` (its parts' fields, notebook
11), from the given distributions and computes its
response over the speed range: by default the response diagram up to period 2 (period 1
and the period-2 branches of its period doublings, ``diagram=True``; ``search=True`` adds
every attractor the sweeps and the probe find), or the period-1 branch alone
(``diagram=False``).  It records

* the peak peak-to-peak DTE [µm] and the peak dynamic mesh force [N] over its stable orbits;
* per speed of a common rpm grid (a sample whose mesh natural frequency differs, e.g. a
  system's stiffness or inertia, is read there at its own Ω), two readings
  (``analysis.readings``): over **any stable
  attractor** (the largest DTE and force, the lowest u_min) and on the **run-up attractor**
  (what a slow up-sweep follows): DTE, mesh force, the dynamic factor (peak mesh force /
  mean mesh force), contact loss (u_min < 1), back-flank contact (u_min < −1); a jump
  (two stable orbits coexist), and an unbounded response (the unbounded band, where a run
  started large enough grows without bound, or a stable response that diverges).

Over the samples these give per speed the probabilities, the exceedance of a DTE or force
target with its confidence interval, quantile curves and the sensitivities
(``studies.population``).  All draws are made up front from
``numpy.random.default_rng(seed)``, so a study is reproducible and identical in-process or
on a Dask cluster (``client=``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import validation as check
from ..model.axes import PAIR_AXES, SYSTEM_AXES, pair_axis, system_axis
from ..solvers.continuation import Status, settings_per_level
from ..analysis.branch import write_rows_csv
from ..analysis.readings import peaks, speed_readings
from ..analysis.unbounded import unbounded_band
from ..engine.cluster import check_client, check_workers, iter_chunks
from ..model.mesh import GearPair
from ..model.system import GearSystem
from ..analysis.response import frequency_response
from . import population
from .speed_rows import FLAGS, ROWS, RowStream, flags_of, speed_columns
from .units import SystemUnits

__all__ = ["ToleranceStudy", "tolerance_study", "VARIABLE_PARAMETERS"]

VARIABLE_PARAMETERS = PAIR_AXES  # what can vary: a GearPair axis (SI units)
DISTRIBUTIONS = ("normal", "uniform", "lognormal")
SAMPLES_PER_TASK = 8
MAX_SAMPLES = 100_000
MAX_BYTES = 1 << 30  # the per-speed arrays of one study in memory
READINGS = ("any", "run-up")
def _draw(name, spec, n, rng):
    """``n`` draws of ``spec``: ("normal", mean, sd), ("uniform", low, high),
    ("lognormal", median, sigma) or an object with ``rvs(size, random_state)``."""
    if hasattr(spec, "rvs"):
        if not hasattr(spec, "dist"):  # scipy.stats.norm itself, not norm(loc, scale)
            raise ValueError(f"vary[{name!r}]: a scipy.stats distribution must be frozen "
                             f"with its parameters in SI units, e.g. scipy.stats.norm(1e-6, "
                             f"1.5e-7), got {spec!r}")
        return np.asarray(spec.rvs(size=n, random_state=rng), dtype=float)
    try:
        kind, a, b = spec
    except (TypeError, ValueError):
        raise ValueError(f"vary[{name!r}] must be (kind, a, b) with kind one of "
                         f"{', '.join(DISTRIBUTIONS)}, or a scipy.stats distribution; got "
                         f"{spec!r}") from None
    a = check.real(f"vary[{name!r}] first value", a)
    b = check.real(f"vary[{name!r}] second value", b)
    if kind == "normal":
        check.real(f"vary[{name!r}] standard deviation", b, 0.0)
        return rng.normal(a, b, n)
    if kind == "uniform":
        if not a < b:
            raise ValueError(f"vary[{name!r}]: uniform needs low < high, got ({a}, {b})")
        return rng.uniform(a, b, n)
    if kind == "lognormal":
        check.real(f"vary[{name!r}] median", a, 0.0, None, lo_open=True)
        check.real(f"vary[{name!r}] sigma", b, 0.0)
        return a * np.exp(rng.normal(0.0, b, n))
    raise ValueError(f"vary[{name!r}]: distribution must be one of {', '.join(DISTRIBUTIONS)}"
                     f", got {kind!r}")


def _axis(subject, name):
    return pair_axis(name) if isinstance(subject, GearPair) else system_axis(name)


def _sample_pair(subject, values):
    """The GearPair (or ``SystemUnits`` of the GearSystem) of one sample: ``values``
    {parameter: value} set on its axes."""
    if isinstance(subject, GearPair):
        for name, v in values.items():
            subject = pair_axis(name).set(subject, v)
        return subject
    system = subject.system
    for name, v in values.items():
        system = system_axis(name).set(system, v)
    return SystemUnits(system)


def _shaft_torque_peaks(m, branches, shafts):
    """{shaft: the largest |torque| [N m] over the stable orbits at the branch points}
    (``SystemModel.loads`` of each: its history on the integration grid)."""
    peak = {name: 0.0 for name in shafts}
    for b in branches:
        for k in np.flatnonzero(b.stable):
            loads = m.loads(float(b.omega[k]), b.state[k], period=b.period)
            for name, (hi, lo, _) in loads.shaft_torque_nm.items():
                peak[name] = max(peak[name], abs(hi), abs(lo))
    return peak


@dataclass
class ToleranceStudy:
    """Results of ``tolerance_study``; arrays have one row per sample.

    ``values`` {parameter: (n,) drawn values}; ``peak_dte_um``, ``peak_force_n`` (n,);
    ``jump``, ``contact_loss``, ``back_flank`` (n, len(rpm)) booleans on any stable
    attractor, ``covered`` where the sample's response is known (not in a gap cut by the
    amplitude bound); a peak is +inf where the response exceeded ``max_amplitude``;
    ``failed``: sample indices whose response could not be computed (NaN rows); the
    reasons in ``notes``.  ``per_speed`` (n, rows, len(rpm)): the readings of each sample
    at each speed, read by ``reading(quantity, reading)`` ("dte_pp_um", "force_max_n",
    "dynamic_factor", "u_min"; on "any" attractor or the "run-up") and
    ``unbounded_at(reading)``; ``mean_force_n`` (n,)
    the samples' mean mesh force; ``nominal`` (rows, len(rpm)) the nominal pair's.
    ``flags`` (n, len(FLAGS), len(rpm)): the events of ``speed_rows.FLAGS``, always kept;
    ``per_speed`` is None when the rows were streamed to ``rows_file`` beyond the memory
    bound (then the per-speed readings are in that file, not here).  For a GearSystem
    (``gear_pair`` its ``SystemUnits``): ``shaft_torque_nm`` {shaft: (n,)} the largest
    |torque| [N m] over each sample's stable orbits at its branch points."""

    gear_pair: object  # a GearPair, or the SystemUnits of a GearSystem
    omega: np.ndarray
    rpm: np.ndarray
    values: dict
    peak_dte_um: np.ndarray
    peak_force_n: np.ndarray
    seed: int
    failed: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    per_speed: np.ndarray = None
    mean_force_n: np.ndarray = None
    nominal: object = None
    # (sample, period, Ω, its note) of each sample whose response exceeds max_amplitude
    beyond_bound: list = field(default_factory=list)
    flags: np.ndarray = None
    rows_file: object = None  # where the per-speed rows were streamed (rows_to=)
    shaft_torque_nm: dict = None  # a GearSystem's: {shaft: (n,) peak |torque| [N m]}

    def _row(self, name):
        if self.per_speed is None:
            reader = "read_csv" if str(self.rows_file).lower().endswith(".csv") else \
                "read_parquet"
            raise ValueError(f"the per-speed readings of these {len(self)} samples were "
                             f"streamed to {self.rows_file} and not kept (beyond the "
                             f"memory bound of {MAX_BYTES / 2**30:g} GiB): read them from "
                             f"that file (e.g. pandas.{reader}), or study fewer samples or "
                             "speeds")
        return self.per_speed[:, ROWS.index(name), :]

    def _flag(self, name):
        return self.flags[:, FLAGS.index(name), :]

    @property
    def jump(self) -> np.ndarray:
        """(samples, speeds): two stable attractors or more coexist."""
        return self._flag("jump")

    @property
    def contact_loss(self) -> np.ndarray:
        """(samples, speeds): u_min < 1 on any stable attractor."""
        return self._flag("contact_loss")

    @property
    def back_flank(self) -> np.ndarray:
        """(samples, speeds): u_min < −1 on any stable attractor."""
        return self._flag("back_flank")

    @property
    def covered(self) -> np.ndarray:
        """(samples, speeds): the sample's response is known there."""
        return self._flag("covered")

    def _known(self):
        """(samples, speeds): computed samples where the response is known."""
        return self.covered & self._ok()[:, None]

    def reading(self, quantity, reading="any"):
        """(samples, speeds) of ``quantity`` ("dte_pp_um", "force_max_n",
        "dynamic_factor" or "u_min") on ``reading`` ("any" stable attractor or "run-up");
        NaN where not known or unbounded."""
        reading = check.choice("reading", reading, READINGS)
        quantity = check.choice("quantity", quantity, ("dte_pp_um", "force_max_n",
                                                       "dynamic_factor", "u_min"))
        pre = "runup_" if reading == "run-up" else ""
        if quantity == "dynamic_factor":
            return self._row(pre + "force_max_n") / self.mean_force_n[:, None]
        return self._row(pre + quantity).copy()

    def unbounded_at(self, reading="any"):
        """(samples, speeds) True where the response is unbounded: on any attractor, Ω in
        the sample's unbounded band (a run started large enough grows without bound) or
        on a stable branch that diverges; on the run-up, where the attractor it follows
        diverges."""
        reading = check.choice("reading", reading, READINGS)
        return self._flag("runup_unbounded" if reading == "run-up" else "unbounded").copy()

    def __len__(self):
        return len(self.peak_dte_um)

    def _ok(self):
        mask = np.ones(len(self), bool)
        mask[self.failed] = False
        return mask

    def probability(self, event, reading="any"):
        """Per rpm, the share of the computed samples with ``event`` ("jump",
        "contact_loss", "back_flank" or "unbounded") on ``reading`` ("any" stable
        attractor or "run-up"); NaN when no sample was computed."""
        events = ("jump", "contact_loss", "back_flank", "unbounded")
        if event not in events:
            raise ValueError(f"event must be one of {', '.join(map(repr, events))}, got "
                             f"{event!r}")
        reading = check.choice("reading", reading, READINGS)
        known = self._known()
        if event == "unbounded":
            hit = self.unbounded_at(reading)
        elif reading == "any" or event == "jump":
            hit = getattr(self, event)
        else:
            hit = self._flag("runup_" + event)
        n = known.sum(axis=0)
        hits = (hit & known).sum(axis=0)
        return np.where(n > 0, hits / np.maximum(n, 1), np.nan)

    def exceedance(self, target_dte_um=None, target_force_n=None, reading="any",
                   confidence=0.95, limit=None) -> population.Exceedance:
        """Per speed the fraction of the samples whose peak-to-peak DTE (``target_dte_um``
        [µm]) or largest dynamic mesh force (``target_force_n`` [N]) exceeds the target on
        ``reading``, with its ``confidence`` interval (Wilson score, SciPy) and the speeds
        where it exceeds ``limit`` (a fraction); an unbounded response exceeds any
        target.  Give exactly one target."""
        if (target_dte_um is None) == (target_force_n is None):
            raise ValueError("give exactly one of target_dte_um [µm] and target_force_n [N]")
        q, unit, target, name = (
            ("dte_pp_um", "µm", target_dte_um, "target_dte_um") if target_force_n is None
            else ("force_max_n", "N", target_force_n, "target_force_n"))
        ok = self._known()
        v = np.where(ok, self.reading(q, reading), np.nan)
        return population.exceedance(v, self.unbounded_at(reading) & ok, target,
                                     "peak-to-peak DTE" if unit == "µm" else
                                     "mesh force", unit, reading, self.rpm, confidence,
                                     limit, name)

    def quantile_curves(self, q=(0.05, 0.5, 0.95), reading="any") -> dict:
        """{"dte_pp_um", "dynamic_factor"}: (len(q), speeds) per speed the quantiles ``q``
        over the samples known there (an unbounded response is +∞)."""
        ok = self._known()
        unb = self.unbounded_at(reading) & ok
        return {k: population.quantile_curves(np.where(ok, self.reading(k, reading),
                                                       np.nan), unb, q)
                for k in ("dte_pp_um", "dynamic_factor")}

    def sensitivity(self, bands=4, quantity="dte_pp_um", reading="any"
                    ) -> population.Sensitivity:
        """Spearman's ρ of each varied parameter with the sample's peak ``quantity`` per
        speed band (``bands``: a count of equal bands, or the edges in rpm)."""
        ok = self._known()
        return population.sensitivity(self.values, np.where(ok, self.reading(quantity,
                                                                             reading),
                                                            np.nan),
                                      self.unbounded_at(reading) & ok, self.rpm, bands,
                                      quantity, reading)

    def quantiles(self, q=(0.05, 0.5, 0.95)):
        """{"peak_dte_um": …, "peak_force_n": …} at the quantiles ``q`` (each in [0, 1]);
        inf where unbounded peaks reach the quantile; NaN when no sample was computed."""
        q = population.check_quantiles(q)
        ok = self._ok()
        return {k: population.sample_quantiles(getattr(self, k)[ok], q)
                for k in ("peak_dte_um", "peak_force_n")}

    def rows(self):
        out = []
        for i in range(len(self)):
            d = {k: float(v[i]) for k, v in self.values.items()}
            failed = i in self.failed
            d.update(peak_dte_um=float(self.peak_dte_um[i]),
                     peak_force_n=float(self.peak_force_n[i]),
                     jump_anywhere=None if failed else bool(self.jump[i].any()),
                     contact_loss_anywhere=None if failed else bool(
                         self.contact_loss[i].any()),
                     back_flank_anywhere=None if failed else bool(self.back_flank[i].any()),
                     failed=failed)
            out.append(d)
        return out

    def speed_columns(self) -> dict:
        """The per-speed rows as columns {name: array} (``studies.speed_rows``)."""
        self._row("covered")  # raises where the readings were streamed, not kept
        return speed_columns(self.values, self.per_speed, self.mean_force_n, self.rpm,
                             self._ok(), flags=self.flags)

    def speed_rows(self):
        """One row per sample and speed: the sample's parameters, the speed [rpm] and its
        readings on any stable attractor and on the run-up (NaN: not known or unbounded),
        the dynamic factors, the events and ``unbounded`` (each reading's)."""
        cols = self.speed_columns()
        lists = {k: v.tolist() for k, v in cols.items()}
        return [dict(zip(lists, row)) for row in zip(*lists.values())]

    def to_csv(self, path, per="sample"):
        """One row per sample (``per="sample"``: its peaks and whether each event occurs
        at any speed) or per sample and speed (``per="speed"``: ``speed_rows``)."""
        per = check.choice("per", per, ("sample", "speed"))
        if per == "sample":
            return write_rows_csv(path, self.rows())
        return self._write_speed_rows(path, "csv")

    def to_parquet(self, path):
        """``speed_rows`` as a Parquet file (needs pyarrow: ``pip install
        hypoidlib[parquet]``); returns the path."""
        return self._write_speed_rows(path, "parquet")

    def _write_speed_rows(self, path, kind):
        other = {"csv": ".parquet", "parquet": ".csv"}[kind]
        if str(path).lower().endswith(other):
            instead = "to_parquet(path)" if kind == "csv" else "to_csv(path, per='speed')"
            raise ValueError(f"path {str(path)!r} ends in {other}, but this writes {kind}: "
                             f"name it .{kind}, or use {instead}")
        cols = self.speed_columns()
        with RowStream(path, kind, name="path") as out:
            out.write(cols)
        return out.path

    def summary(self) -> str:
        qs = self.quantiles()
        unbounded = int(np.isinf(self.peak_dte_um).sum())
        lines = [f"tolerance study: {len(self)} sample{'s' if len(self) > 1 else ''} "
                 f"(seed {self.seed}), "
                 f"{len(self.failed)} failed, {unbounded} beyond max_amplitude; varied: "
                 f"{', '.join(self.values)}",
                 "  peak p-p DTE [µm]      5/50/95 %: " + " / ".join(
                     f"{v:.3g}" for v in qs["peak_dte_um"]),
                 "  peak mesh force [N]    5/50/95 %: " + " / ".join(
                     f"{v:.4g}" for v in qs["peak_force_n"])]
        for ev in ("jump", "contact_loss", "back_flank", "unbounded"):
            parts = []
            for reading in (READINGS[:1] if ev == "jump" else READINGS):
                p = self.probability(ev, reading)
                if np.all(np.isnan(p)):
                    parts.append(f"{reading}: no sample computed")
                    continue
                i = int(np.nanargmax(p))
                parts.append(f"{reading}: 0 at every speed" if p[i] == 0 else
                             f"{reading}: max {p[i]:.3f} at {self.rpm[i]:.0f} rpm")
            lines.append(f"  P({ev.replace('_', ' ')}) " + "; ".join(parts))
        cut = self.beyond_bound
        if cut:
            w = np.array([c[2] for c in cut])
            periods = sorted({c[1] for c in cut})
            where = (f"Ω {w.min():.4g}" if f"{w.min():.4g}" == f"{w.max():.4g}" else
                     f"Ω {w.min():.4g}–{w.max():.4g}")
            lines.append(f"  {len(cut)} sample{'s' if len(cut) > 1 else ''}: a period-"
                         f"{'/'.join(map(str, periods))} branch exceeds max_amplitude (cut at "
                         f"{where}): the peaks count as unbounded (+inf), the speeds between "
                         "cut segments are left out")
        said = {c[3] for c in cut}
        other = [n for n in self.notes if n not in said]
        more = [f"  … and {len(other) - 5} more notes"] if len(other) > 5 else []
        return "\n".join(lines + [f"  note: {n}" for n in other[:5]] + more)

    def plot(self, axes=None):
        """Histograms of the peak DTE and mesh force; the probabilities against rpm."""
        import matplotlib.pyplot as plt
        if axes is None:
            _, axes = plt.subplots(1, 3, figsize=(13, 3.6))
        ok = self._ok() & np.isfinite(self.peak_dte_um)
        axes[0].hist(self.peak_dte_um[ok], bins=30, color="0.6")
        axes[0].set_xlabel("peak p-p DTE [µm]")
        axes[0].set_ylabel("samples")
        axes[1].hist(self.peak_force_n[ok] / 1e3, bins=30, color="0.6")
        axes[1].set_xlabel("peak dynamic mesh force [kN]")
        axes[1].set_ylabel("samples")
        for ev, c in (("jump", "k"), ("contact_loss", "tab:green"), ("back_flank", "tab:red")):
            axes[2].plot(self.rpm, self.probability(ev), color=c, label=ev.replace("_", " "))
        axes[2].set_xlabel("pinion speed [rpm]")
        axes[2].set_ylabel("probability [-]")
        axes[2].set_ylim(-0.02, 1.02)
        axes[2].legend(fontsize=8)
        return axes

    def plot_population(self, target_dte_um, limit=None, reading="run-up",
                        q=(0.05, 0.5, 0.95), axes=None):
        """The sign-off figure on ``reading``: the fraction of samples above
        ``target_dte_um`` with its 95 % interval (and ``limit``), and the quantile bands
        ``q`` (outer two shaded, the middle one drawn) of the peak-to-peak DTE and of the
        dynamic factor with the nominal pair's curve; speeds where a share of the samples
        can grow without bound (on any attractor) shaded grey."""
        import matplotlib.pyplot as plt
        if axes is None:
            _, axes = plt.subplots(3, 1, figsize=(8, 8.4), sharex=True)
        ex = self.exceedance(target_dte_um=target_dte_um, reading=reading, limit=limit)
        ex.plot(axes[0])
        qc = self.quantile_curves(q, reading)
        pre = "runup_" if reading == "run-up" else ""
        nominal = {"dte_pp_um": self.nominal[ROWS.index(pre + "dte_pp_um")],
                   "dynamic_factor": self.nominal[ROWS.index(pre + "force_max_n")]
                   / self.gear_pair.mean_force}
        labels = {"dte_pp_um": "peak-to-peak DTE [µm]", "dynamic_factor":
                  "dynamic factor [-]\n(peak / mean mesh force)"}
        # where a share of the samples can grow without bound (on any attractor: the
        # unbounded band, or a diverging stable response), whatever the run-up follows
        unb = self.probability("unbounded", "any")
        for ax, k in zip(axes[1:], ("dte_pp_um", "dynamic_factor")):
            lo, mid, hi = qc[k][0], qc[k][len(q) // 2], qc[k][-1]
            ax.fill_between(self.rpm, lo, np.where(np.isfinite(hi), hi, np.nan),
                            color="tab:blue", alpha=0.25, lw=0,
                            label=f"{100 * q[0]:g}–{100 * q[-1]:g} % of the samples")
            ax.plot(self.rpm, mid, color="tab:blue", label=f"{100 * q[len(q) // 2]:g} %")
            ax.plot(self.rpm, nominal[k], color="k", lw=1, ls="--", label="nominal pair")
            ax.set_ylabel(labels[k])
        axes[1].axhline(target_dte_um, color="tab:red", lw=1, ls=":", label="target")
        for ax in axes:
            ymin, ymax = ax.get_ylim()
            if np.any(unb > 0):
                ax.fill_between(self.rpm, ymin, ymax, where=unb > 0, color="0.88", lw=0,
                                zorder=0, label="a run started large enough can grow "
                                "without bound\n(in a share of the samples)"
                                if ax is axes[1] else None)
            ax.set_ylim(ymin, ymax)
        axes[0].set_xlabel("")
        for ax in axes[1:]:
            ax.legend(fontsize=8, loc="upper right")
        axes[-1].set_xlabel("pinion speed [rpm]")
        axes[0].set_title(f"{len(self)} samples, {reading} attractor", fontsize=10)
        return axes

    def __repr__(self):
        return (f"ToleranceStudy({len(self)} samples, {len(self.failed)} failed, varied "
                f"{list(self.values)}, {len(self.rpm)} speeds)")


def _covered(branches, omega):
    """Per Ω of the grid: False in a gap between the segments of a branch cut by the
    amplitude bound (there the response is not known)."""
    covered = np.zeros(len(omega), bool)
    for b in branches:
        seg = b.segment if b.segment is not None else np.zeros(len(b), int)
        for k in np.unique(seg):
            w = b.omega[seg == k]
            covered |= (omega >= w.min()) & (omega <= w.max())
    return covered


def _per_speed(pair, branches, readings, band):
    """The rows ``ROWS`` (len(ROWS), speeds) of one sample from its ``readings`` at the
    grid speeds: in engineering units (µm, N), the unbounded band and the coverage."""
    r, grid, scale = readings, readings.omega, pair.force_scale
    rows = dict(dte_pp_um=pair.dte_um(r.dte_pp), force_max_n=scale * r.force_max,
                u_min=r.u_min, attractors=r.attractors,
                runup_dte_pp_um=pair.dte_um(r.runup_dte_pp),
                runup_force_max_n=scale * r.runup_force_max, runup_u_min=r.runup_u_min,
                diverging=r.diverging, runup_diverging=r.runup_diverging,
                escape=band.contains(grid) | np.isin(grid, band.edges),
                covered=_covered(branches, grid))
    return np.array([rows[k] for k in ROWS], dtype=float)


class _NotComputed(Exception):
    """A sample whose response cannot be reported (the reason is the message)."""


def _branches(m, omega, diagram, search, max_amplitude, settings):
    """The branches of one sample's response (see ``tolerance_study``)."""
    from ..analysis.diagram import response_diagram
    if diagram or search:
        return response_diagram(m, omega, max_period=2, search=search, progress=False,
                                max_amplitude=max_amplitude, settings=settings).branches
    return [frequency_response(m, omega=omega, max_amplitude=max_amplitude,
                               settings=settings_per_level(settings, 1)(1))]


def _run_samples(index, gp, names, table, omega0, grid0, diagram, max_amplitude,
                 settings=None, search=False):
    """The results of samples ``index`` (one chunk; a Dask task with a client): (peak
    DTE, peak force, per-speed rows, note) each; a peak is +inf where a branch exceeded
    ``max_amplitude`` (the response is larger than the bound: unbounded as computed).
    ``omega0`` and ``grid0`` are the nominal's Ω range and grid: each sample reads the
    same pinion speeds."""
    out = []
    rpm_per_omega = float(gp.pinion_rpm(1.0))
    for i in index:
        pair = _sample_pair(gp, dict(zip(names, table[i])))
        try:
            m = pair.model()
            # the common pinion speeds: a sample whose mesh natural frequency differs (a
            # stiffness, an inertia, a radius, a tooth count) reads them at its own Ω
            scale = rpm_per_omega / float(pair.pinion_rpm(1.0))
            omega, omega_grid = (omega0[0] * scale, omega0[1] * scale), grid0 * scale
            branches = _branches(m, omega, diagram, search, max_amplitude, settings)
            if not any(b.stable.any() for b in branches):
                raise _NotComputed("no stable orbit on the computed branches (e.g. ζ = 0 "
                                   "in a parametric instability): nothing to report")
            readings = speed_readings(branches, omega_grid)
            dte, force = peaks(branches, readings)
            note = cut = None
            capped = [b for b in branches if {Status.AMPLITUDE_BOUND, Status.UNBOUNDED} &
                      set(b.ends)]
            if capped:
                dte = force = math.inf
                note = (f"sample {i}: the period-{capped[0].period} response exceeds "
                        f"max_amplitude = {max_amplitude:g} (half peak-to-peak in units of b) "
                        f"near Ω = {capped[0].omega[-1]:.4g}: peaks counted as unbounded; "
                        "speeds between the cut segments are left out of the probabilities")
                cut = (i, capped[0].period, float(capped[0].omega[-1]), note)
            rows = _per_speed(pair, branches, readings, unbounded_band(m, omega))
            shafts = None if isinstance(pair, GearPair) else \
                _shaft_torque_peaks(m, branches, pair.shafts)
            out.append((float(pair.dte_um(dte)) if math.isfinite(dte) else math.inf,
                        float(pair.force_scale * force) if math.isfinite(force) else math.inf,
                        rows, note, cut, shafts, float(pair.mean_force)))
        except _NotComputed as exc:
            out.append((math.nan, math.nan, None, f"sample {i}: {exc}", None, None,
                        math.nan))
        except (ValueError, ArithmeticError, RuntimeError) as exc:
            out.append((math.nan, math.nan, None, f"sample {i}: {type(exc).__name__}: {exc}",
                        None, None, math.nan))
    return out


def tolerance_study(gear_pair, omega=(0.3, 2.5), samples=200, vary=None, seed=0,
                    client=None, progress=True, speeds=200, diagram=True, search=False,
                    max_amplitude=10.0, settings=None, rows_to=None, workers=None
                    ) -> ToleranceStudy:
    """Monte Carlo over the scatter ``vary`` = {parameter: distribution} of ``gear_pair``
    (parameters: ``VARIABLE_PARAMETERS``; or of a ``GearSystem``, its parts' fields
    ``model.axes.SYSTEM_AXES`` such as "input shaft.stiffness", "mesh.te", "torque", with
    each sample's peak shaft torques in ``shaft_torque_nm``; distributions ("normal",
    mean, sd), ("uniform", low, high), ("lognormal", median, sigma) or a scipy.stats
    frozen distribution), in SI units.  ``samples`` responses over ``omega``, reproducible with ``seed``; the
    readings on ``speeds`` pinion speeds; a progress bar; ``client`` runs chunks of
    samples on a Dask cluster, ``workers`` in that many local processes (the cores of
    this machine, e.g. ``workers=2``; identical result either way).  Each sample's
    response: period 1 and
    the period-2 branches of its period doublings (``diagram=True``), with ``search=True``
    also the attractors the sweeps and the multi-start probe find (``response_diagram``),
    or period 1 only (``diagram=False``).  ``settings``: the ``ContinuationSettings`` of
    each sample's branches (as ``response_diagram`` takes them: one for all, or {period:
    settings}).  The per-speed readings take samples × speeds × 11 floats: at most
    ``MAX_BYTES`` (1 GiB) are kept.  ``rows_to`` (a .csv or .parquet path) streams the
    per-speed rows (``speed_rows``) to that file chunk by chunk as the samples are done;
    beyond the memory bound the study then keeps the events and peaks only."""
    if isinstance(gear_pair, GearSystem):
        gear_pair = _system_subject(gear_pair)
    elif not isinstance(gear_pair, GearPair):
        more = (" (give the GearSystem itself, not its SystemModel: tolerances are its "
                "parts' fields in SI units)" if hasattr(gear_pair, "shooting_map") else "")
        raise ValueError(f"gear_pair must be a GearPair or a GearSystem (tolerances are in SI "
                         f"units), got {type(gear_pair).__name__}{more}")
    w_lo, w_hi = check.omega_interval(omega)
    samples = check.count("samples", samples, 1, MAX_SAMPLES)
    speeds = check.count("speeds", speeds, 2, 10_000)
    keep = samples * speeds * len(ROWS) * 8 <= MAX_BYTES
    if not keep and rows_to is None:
        raise ValueError(f"samples = {samples} at speeds = {speeds} would keep "
                         f"{samples * speeds * len(ROWS) * 8 / 2**30:.2f} GiB of per-speed "
                         f"readings, more than the bound of {MAX_BYTES / 2**30:g} GiB: fewer "
                         f"samples or speeds (samples × speeds ≤ "
                         f"{MAX_BYTES // (len(ROWS) * 8)}), or stream the rows to disk "
                         "with rows_to='rows.parquet' (or .csv)")
    seed = check.count("seed", seed, 0, 2**63 - 1)
    for name, flag in (("progress", progress), ("diagram", diagram), ("search", search)):
        check.flag(name, flag)
    max_amplitude = check.real("max_amplitude", max_amplitude, 0.0, None, lo_open=True)
    settings_per_level(settings, 2 if diagram or search else 1)  # checked here, not in a task
    check_workers(workers, check_client(client))
    names, table = _draws(gear_pair, vary, samples, seed)
    stream = None if rows_to is None else RowStream(rows_to)  # checked: no sample yet
    values = {n: table[:, j] for j, n in enumerate(names)}
    # a pair's mean force is a formula; a system's comes from each sample's own run (its
    # SystemModel, derived there once)
    mean_force = np.array([_sample_pair(gear_pair, dict(zip(names, row))).mean_force
                           for row in table]) if isinstance(gear_pair, GearPair) else \
        np.full(samples, np.nan)
    grid = np.linspace(w_lo, w_hi, speeds)
    rpm = gear_pair.pinion_rpm(grid)
    chunks = np.array_split(np.arange(samples), max(1, math.ceil(samples / SAMPLES_PER_TASK)))
    per = np.full((samples, len(ROWS), speeds), np.nan) if keep else None
    shafts = getattr(gear_pair, "shafts", None)
    shaft_peaks = None if shafts is None else {n: np.full(samples, np.nan) for n in shafts}
    flags = np.zeros((samples, len(FLAGS), speeds), dtype=bool)
    peaks = np.full((samples, 2), np.nan)
    failed, notes, cut = [], [], []
    parts = iter_chunks(_run_samples, chunks, gear_pair, names, table, (w_lo, w_hi), grid,
                        diagram, max_amplitude, settings, search, client=client,
                        progress=progress, desc="tolerance study", workers=workers)
    try:
        for index, part in zip(chunks, parts):
            rows = np.full((len(index), len(ROWS), speeds), np.nan)
            for k, (i, r) in enumerate(zip(index, part)):
                peaks[i] = r[0], r[1]
                if r[2] is None:
                    failed.append(int(i))
                    rows[k, ROWS.index("covered")] = 0.0
                else:
                    rows[k] = r[2]
                notes += [r[3]] if r[3] else []
                cut += [r[4]] if r[4] is not None else []
                if not isinstance(gear_pair, GearPair):
                    mean_force[i] = r[6]
                if r[5] is not None:
                    for name, v in r[5].items():
                        shaft_peaks[name][i] = v
            flags[index] = flags_of(rows)
            if keep:
                per[index] = rows
            if stream is not None:
                stream.write(speed_columns({n: v[index] for n, v in values.items()}, rows,
                                           mean_force[index], rpm,
                                           [r[2] is not None for r in part], int(index[0]),
                                           flags[index]))
    finally:
        if stream is not None:
            stream.close()
    nominal_branches = _branches(gear_pair.model(), (w_lo, w_hi), diagram, search,
                                 max_amplitude, settings)
    nominal = _per_speed(gear_pair, nominal_branches, speed_readings(nominal_branches, grid),
                         unbounded_band(gear_pair.model(), (w_lo, w_hi)))
    return ToleranceStudy(
        gear_pair=gear_pair, omega=grid, rpm=rpm, values=values,
        peak_dte_um=peaks[:, 0], peak_force_n=peaks[:, 1], seed=seed, failed=failed,
        notes=notes, per_speed=per, beyond_bound=cut, mean_force_n=mean_force,
        nominal=nominal, flags=flags, rows_file=None if stream is None else stream.path,
        shaft_torque_nm=shaft_peaks)


def _system_subject(system):
    """``SystemUnits`` of a GearSystem a study can take (``_check_system``: its band must
    be computable, κ_c = 1 and the linear law, since the study reports where a run can
    escape)."""
    subject = SystemUnits(system)
    subject.model()  # the torques, damping and tree checked here, not in a task
    try:
        _check_system(system)
    except ValueError as exc:
        raise ValueError(f"gear_pair: a tolerance study of a GearSystem needs its mesh's "
                         f"unbounded band and a loaded drive flank: {exc}") from None
    return subject


def _draws(gear_pair, vary, samples, seed):
    """(names, table samples × parameters) of the checked draws of ``vary``."""
    allowed = VARIABLE_PARAMETERS if isinstance(gear_pair, GearPair) else SYSTEM_AXES
    if not isinstance(vary, dict) or not vary:
        raise ValueError("vary must be a non-empty dict {parameter: distribution} with "
                         f"parameters from {', '.join(allowed)}, got {vary!r}")
    for name in vary:
        if isinstance(gear_pair, GearPair) and name not in VARIABLE_PARAMETERS:
            raise ValueError(f"vary: unknown parameter {name!r}; allowed: "
                             f"{', '.join(VARIABLE_PARAMETERS)}")
        if not isinstance(gear_pair, GearPair):
            try:
                system_axis(name).get(gear_pair.system)
            except ValueError as exc:
                raise ValueError(f"vary: {exc}") from None
    if not isinstance(gear_pair, GearPair):
        canonical = {}
        for name in vary:
            c = system_axis(name).name
            if c in canonical:
                raise ValueError(f"vary: {canonical[c]!r} and {name!r} are the same parameter "
                                 f"({c}); give it once")
            canonical[c] = name
    rng = np.random.default_rng(seed)
    names = list(vary)
    table = np.column_stack([_draw(n, vary[n], samples, rng) for n in names])
    for j, n in enumerate(names):  # every draw must make a valid pair: say which does not
        why = [(i, r) for i in range(samples)
               if (r := _invalid(gear_pair, n, table[i, j])) is not None]
        if why:
            i, reason = why[0]
            raise ValueError(f"vary[{n!r}] drew {table[i, j]!r} (sample {i}, {len(why)} of "
                             f"{samples}): {reason}; choose a distribution inside the "
                             "allowed range")
    for i in range(samples):  # valid one by one, and together
        values = dict(zip(names, table[i]))
        try:
            subject = _sample_pair(gear_pair, values)
            if not isinstance(subject, GearPair):
                _check_system(subject.system, gear_pair.system)
        except ValueError as exc:
            drawn = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
            raise ValueError(f"vary: sample {i} drew {drawn}, which together give an invalid "
                             f"system: {exc}") from None
    return names, table


def _check_system(system, nominal=None):
    """What the study needs of a sample system, checked without deriving it (no SymPy per
    sample): its torques scaled from the ``nominal``'s by a positive factor (the "torque"
    axis scales them all alike, so the mean load keeps the nominal's drive flank), the mesh
    mode underdamped, κ_c = 1 and the linear law (its unbounded band)."""
    m = system.meshes[0]
    if nominal is not None:
        factor = system.torques[0].value / nominal.torques[0].value
        if not factor > 0:
            raise ValueError(f"torques: the draw scales the nominal torques by {factor:.6g} "
                             "(the mean load must stay on the drive flank: a factor > 0)")
    ip = system.bodies[system.index(m.pinion)].inertia
    ig = system.bodies[system.index(m.gear)].inertia
    a00 = m.radius_pinion ** 2 / ip + m.radius_gear ** 2 / ig
    zeta = 0.5 * m.damping * math.sqrt(a00 / m.mesh_stiffness)
    if not zeta < 1.0:
        raise ValueError(f"mesh {m.name!r}: damping gives ζ = {zeta:.4g} ≥ 1 on the mesh "
                         "mode (overdamped)")
    if m.coast_ratio != 1.0 or m.contact.kind != "linear":
        raise ValueError(f"mesh {m.name!r}: the study reads the unbounded band, built for "
                         f"coast_ratio = 1 and the linear law (got {m.coast_ratio:g}, "
                         f"{m.contact.kind})")


def _invalid(gp, name, value):
    """Why the GearPair with this one value is invalid, or None when it is valid."""
    try:
        _sample_pair(gp, {name: value})
    except ValueError as exc:
        return str(exc)
    return None
