"""What an NVH engineer asks of a production population (notebook 10): per speed, the
fraction of the samples above a target with its confidence interval, quantile curves, and
which tolerance drives the response.

* **Exceedance**: at each speed, k of the n samples whose response there is known exceed
  the target (an unbounded response there exceeds any target); the fraction k/n with the
  Wilson score interval of SciPy (``scipy.stats.binomtest(k, n).proportion_ci``), and the
  speeds where the fraction exceeds a limit.
* **Quantile curves**: per speed the empirical quantiles of a reading over the samples
  (an unbounded response counts as +∞: ``method="inverted_cdf"`` where one is present).
* **Sensitivity**: per speed band, Spearman's rank correlation (``scipy.stats.spearmanr``)
  of each varied parameter with the sample's peak of the reading in the band.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..analysis.intervals import runs
from ..model import validation as check

__all__ = ["Exceedance", "Sensitivity", "exceedance", "quantile_curves", "sample_quantiles",
           "sensitivity", "check_quantiles"]


_LABELS = {"dte_pp_um": "peak-to-peak DTE [µm]", "force_max_n": "mesh force [N]",
           "dynamic_factor": "dynamic factor [-]"}


@dataclass
class Exceedance:
    """Per pinion speed ``rpm``: ``exceeding`` of ``known`` samples above ``target`` (in
    ``unit``) for the ``quantity`` on the ``reading``; ``fraction`` = exceeding/known, its
    ``confidence`` interval [``low``, ``high``] (Wilson score); NaN where no sample is
    known.  ``over_limit``: the speeds where the fraction exceeds ``limit``."""

    quantity: str
    unit: str
    target: float
    reading: str
    rpm: np.ndarray
    known: np.ndarray
    exceeding: np.ndarray
    fraction: np.ndarray
    low: np.ndarray
    high: np.ndarray
    confidence: float
    limit: float | None
    over_limit: np.ndarray

    def ranges_over_limit(self) -> list:
        """(rpm_first, rpm_last) of each run of consecutive speeds above the limit."""
        if self.limit is None:
            return []
        return runs(self.rpm, self.fraction > self.limit)

    def plot(self, ax=None, label=None):
        """The fraction against rpm with its confidence band and the limit."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3.4))
        ax.fill_between(self.rpm, self.low, self.high, color="tab:blue", alpha=0.25,
                        lw=0, label=f"{100 * self.confidence:g} % interval (Wilson)")
        ax.plot(self.rpm, self.fraction, color="tab:blue",
                label=label or f"{self.quantity} > {self.target:g} {self.unit}")
        if self.limit is not None:
            ax.axhline(self.limit, color="tab:red", ls="--", lw=1,
                       label=f"limit {self.limit:g}")
        ax.set_xlabel("pinion speed [rpm]")
        ax.set_ylabel(f"fraction of samples ({self.reading}) [-]")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=8)
        return ax


@dataclass
class Sensitivity:
    """Spearman's ρ (and its p-value) of each varied parameter with the peak of the
    reading per speed band: ``rho[parameter]`` and ``p_value[parameter]`` have one value
    per band [``edges_rpm[i]``, ``edges_rpm[i + 1]``]; ``ranking[i]``: the parameters by
    decreasing |ρ| in band i."""

    quantity: str
    reading: str
    edges_rpm: np.ndarray
    rho: dict
    p_value: dict
    samples: np.ndarray

    @property
    def ranking(self) -> list:
        names = list(self.rho)
        out = []
        for i in range(len(self.edges_rpm) - 1):
            r = {n: self.rho[n][i] for n in names if np.isfinite(self.rho[n][i])}
            out.append(sorted(r, key=lambda n: -abs(r[n])))
        return out

    def table(self) -> str:
        """One line per band: the speeds, then ρ per parameter (largest |ρ| first)."""
        lines = [f"Spearman ρ of the varied parameters with each sample's largest "
                 f"{_LABELS.get(self.quantity, self.quantity)} ({self.reading}) per speed "
                 f"band"]
        for i, order in enumerate(self.ranking):
            lo, hi = self.edges_rpm[i], self.edges_rpm[i + 1]
            cells = ", ".join(f"{n} {self.rho[n][i]:+.2f}" for n in order)
            why = ("no sample known" if self.samples[i] == 0 else "fewer than 3 samples"
                   if self.samples[i] < 3 else "the same peak in every sample (e.g. all "
                   "unbounded): no ranking")
            lines.append(f"  {lo:7.0f}–{hi:7.0f} rpm ({self.samples[i]} samples): "
                         f"{cells or why}")
        return "\n".join(lines)


def _confidence(confidence):
    return check.real("confidence", confidence, 0.0, 1.0, lo_open=True, hi_open=True,
                      what="confidence level of the interval")


def exceedance(values, unbounded, target, quantity, unit, reading, rpm, confidence=0.95,
               limit=None, target_name="target") -> Exceedance:
    """The ``Exceedance`` of ``values`` (samples × speeds; NaN: not known) above
    ``target`` (> 0; ``target_name`` in messages), an unbounded response (``unbounded``)
    counting as above."""
    target = check.real(target_name, target, 0.0, None, lo_open=True,
                        what=f"target {quantity} [{unit}]")
    confidence = _confidence(confidence)
    if limit is not None:
        limit = check.real("limit", limit, 0.0, 1.0, what="fraction of the population")
    above = (values > target) | unbounded
    known = np.isfinite(values) | unbounded
    n = known.sum(axis=0)
    k = (above & known).sum(axis=0)
    low, high = np.full(len(n), np.nan), np.full(len(n), np.nan)
    for j in np.flatnonzero(n):
        ci = stats.binomtest(int(k[j]), int(n[j])).proportion_ci(confidence, "wilson")
        low[j], high[j] = ci.low, ci.high
    frac = np.where(n > 0, k / np.maximum(n, 1), np.nan)
    over = rpm[frac > limit] if limit is not None else np.empty(0)
    return Exceedance(quantity, unit, target, reading, rpm, n, k, frac, low, high,
                      confidence, limit, over)


def check_quantiles(q) -> np.ndarray:
    q = np.atleast_1d(np.asarray(q, dtype=float))
    if q.ndim != 1 or q.size == 0 or not np.all((q >= 0) & (q <= 1)):
        raise ValueError(f"q must be quantiles in [0, 1], got {q!r}")
    return q


def sample_quantiles(values, q) -> np.ndarray:
    """The quantiles ``q`` (checked) of the values that are not NaN: interpolated, or —
    with an unbounded (+∞) value among them — the empirical quantile; NaN for none."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if not v.size:
        return np.full(len(q), np.nan)
    return np.quantile(v, q, method="linear" if np.all(np.isfinite(v)) else "inverted_cdf")


def quantile_curves(values, unbounded, q) -> np.ndarray:
    """(len(q), speeds): per speed the quantiles ``q`` of ``values`` over the samples
    known there (unbounded: +∞); NaN where none is known."""
    q = check_quantiles(q)
    v = np.where(unbounded, np.inf, values)
    return np.array([sample_quantiles(v[:, j], q) for j in range(v.shape[1])]).T.reshape(
        len(q), v.shape[1])


def sensitivity(parameters, values, unbounded, rpm, bands, quantity, reading) -> Sensitivity:
    """The ``Sensitivity`` of the peak of ``values`` per speed band: ``bands`` an integer
    (that many equal bands over the speeds) or the band edges in rpm (ascending)."""
    if isinstance(bands, (int, np.integer)) and not isinstance(bands, bool):
        edges = np.linspace(rpm[0], rpm[-1], check.count("bands", bands, 1, len(rpm)) + 1)
    else:
        edges = check.grid("bands", bands, rpm[0], rpm[-1], min_size=2)
        if np.any(np.diff(edges) <= 0):
            raise ValueError(f"bands must be ascending band edges in rpm, got {bands!r}")
    v = np.where(unbounded, np.inf, values)
    rho = {n: np.full(len(edges) - 1, np.nan) for n in parameters}
    pv = {n: np.full(len(edges) - 1, np.nan) for n in parameters}
    counts = np.zeros(len(edges) - 1, dtype=int)
    for i in range(len(edges) - 1):
        sel = (rpm >= edges[i]) & (rpm <= edges[i + 1])
        peak = np.array([np.nanmax(row) if np.any(~np.isnan(row)) else math.nan
                         for row in v[:, sel]])
        ok = ~np.isnan(peak)
        counts[i] = int(ok.sum())
        rank = stats.rankdata(peak[ok])  # an unbounded peak (+∞) ranks highest
        if counts[i] < 3 or np.ptp(rank) == 0:
            continue
        for n, x in parameters.items():
            if np.ptp(x[ok]) == 0:
                continue
            res = stats.spearmanr(x[ok], rank)
            rho[n][i], pv[n][i] = float(res.statistic), float(res.pvalue)
    return Sensitivity(quantity, reading, edges, rho, pv, counts)
