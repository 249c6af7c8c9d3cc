"""The per-speed rows of a tolerance study (notebook 10): one row per sample and speed, with
the sample's parameters and its readings, as columns, and the CSV or Parquet file they are
written to — at once (``ToleranceStudy.to_csv(per="speed")``, ``to_parquet``) or chunk by
chunk while the study runs (``tolerance_study(rows_to=…)``), so that a population larger
than the memory bound streams to disk.

Columns: the varied parameters (SI units), ``sample``, ``rpm``, ``covered``, the readings
on any stable attractor and on the run-up (``dte_pp_um``, ``force_max_n``, ``u_min`` and
their ``runup_`` forms; NaN where not known or unbounded), ``dynamic_factor`` and
``runup_dynamic_factor`` (peak / mean mesh force), ``attractors`` (how many stable
attractors are known there: 0 where none is, whatever ``unbounded`` says), ``jump``,
``unbounded``, ``runup_unbounded`` and ``failed``.
"""
from __future__ import annotations

import csv
import importlib
from pathlib import Path

import numpy as np

__all__ = ["ROWS", "FLAGS", "flags_of", "speed_columns", "RowStream"]

# the per-speed readings of one sample (one float array, rows × speeds)
ROWS = ("dte_pp_um", "force_max_n", "u_min", "attractors", "runup_dte_pp_um",
        "runup_force_max_n", "runup_u_min", "diverging", "runup_diverging", "escape",
        "covered")
# the events per sample and speed, kept in memory whatever the study's size
FLAGS = ("jump", "contact_loss", "back_flank", "runup_contact_loss", "runup_back_flank",
         "unbounded", "runup_unbounded", "covered")
_READINGS = ("dte_pp_um", "force_max_n", "u_min", "runup_dte_pp_um", "runup_force_max_n",
             "runup_u_min")


def _rows(per, name):
    return per[:, ROWS.index(name), :]


def flags_of(per) -> np.ndarray:
    """(samples, len(FLAGS), speeds) booleans from the readings ``per`` (samples, ROWS,
    speeds): a jump where two stable attractors coexist, contact loss where u_min < 1,
    back-flank contact where u_min < −1 (on any attractor and on the run-up), unbounded
    on any attractor (the unbounded band or a diverging stable branch) and on the run-up
    (the attractor it follows diverges), and where the response is known."""
    u, ru = _rows(per, "u_min"), _rows(per, "runup_u_min")
    out = np.stack([_rows(per, "attractors") >= 2, u < 1.0, u < -1.0, ru < 1.0, ru < -1.0,
                    (_rows(per, "escape") > 0) | (_rows(per, "diverging") > 0),
                    _rows(per, "runup_diverging") > 0, _rows(per, "covered") > 0], axis=1)
    return out


def speed_columns(values, per, mean_force_n, rpm, ok, first=0, flags=None) -> dict:
    """{column: (samples × speeds,) array} of the samples ``first``, ``first`` + 1, … with
    drawn ``values`` {parameter: (samples,)}, readings ``per`` (samples, ROWS, speeds),
    mean mesh forces [N], the speeds [rpm] and ``ok`` (samples,) False where the sample
    failed (``flags``: ``flags_of(per)`` when already known); rows ordered by sample,
    then speed."""
    n, s = per.shape[0], per.shape[2]
    cols = {k: np.repeat(np.asarray(v, dtype=float), s) for k, v in values.items()}
    cols["sample"] = np.repeat(np.arange(first, first + n), s)
    cols["rpm"] = np.tile(np.asarray(rpm, dtype=float), n)
    flags = flags_of(per) if flags is None else flags
    cols["covered"] = flags[:, FLAGS.index("covered")].ravel()
    for k in _READINGS:
        cols[k] = _rows(per, k).ravel()
    mean = np.asarray(mean_force_n, dtype=float)[:, None]
    cols["dynamic_factor"] = (_rows(per, "force_max_n") / mean).ravel()
    cols["runup_dynamic_factor"] = (_rows(per, "runup_force_max_n") / mean).ravel()
    cols["attractors"] = _rows(per, "attractors").ravel()  # stable attractors there (NaN: failed)
    for k in ("jump", "unbounded", "runup_unbounded"):
        cols[k] = flags[:, FLAGS.index(k)].ravel()
    cols["failed"] = np.repeat(~np.asarray(ok, dtype=bool), s)
    return cols


class RowStream:
    """Rows appended to a CSV or Parquet (needs pyarrow) file, a block of columns at a
    time; ``close()`` (or a ``with`` block) finishes the file.  ``kind`` "csv" or
    "parquet"; by default the file's suffix (.csv or .parquet) says which."""

    KINDS = {".csv": "csv", ".parquet": "parquet"}

    def __init__(self, path, kind=None, name="rows_to"):
        if not isinstance(path, (str, Path)):
            raise ValueError(f"{name} must be a file path (str or pathlib.Path) ending in .csv "
                             f"or .parquet, got {type(path).__name__} {path!r}")
        self.path = Path(path).expanduser()
        if kind is None:
            kind = self.KINDS.get(self.path.suffix.lower())
            if kind is None:
                raise ValueError(f"{name} must name a .csv or .parquet file, got "
                                 f"{str(path)!r}")
        self.kind = kind
        if not self.path.parent.is_dir():
            raise ValueError(f"{name}: the folder {str(self.path.parent)!r} does not exist (or "
                             "is not a folder)")
        if self.path.is_dir():
            raise ValueError(f"{name}: {str(self.path)!r} is a folder, not a file")
        try:  # writable before any sample is computed (an existing file is replaced)
            with self.path.open("ab"):
                pass
        except OSError as exc:
            raise ValueError(f"{name}: cannot write {str(self.path)!r}: {exc.strerror or exc}") \
                from None
        self._csv = self._fh = self._parquet = None
        if kind == "parquet":
            try:  # checked before any sample is computed
                importlib.import_module("pyarrow.parquet")
            except ImportError:
                raise ImportError("Parquet needs pyarrow: pip install 'hypoidlib[parquet]' "
                                  "(or pyarrow); a .csv file needs nothing") from None

    def write(self, columns):
        """Append the rows of ``columns`` {name: equal-length arrays}."""
        try:
            if self.kind == "csv":
                self._write_csv(columns)
            else:
                self._write_parquet(columns)
        except OSError as exc:
            raise OSError(f"cannot write {self.path}: {exc}") from exc

    def _write_csv(self, columns):
        if self._csv is None:
            self._fh = self.path.open("w", newline="")
            self._csv = csv.writer(self._fh)
            self._csv.writerow(list(columns))
        lists = [c.tolist() for c in columns.values()]  # Python floats, ints and bools
        self._csv.writerows(zip(*lists))

    def _write_parquet(self, columns):
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.table(columns)
        if self._parquet is None:
            self._parquet = pq.ParquetWriter(self.path, table.schema)
        self._parquet.write_table(table)

    def close(self):
        if self._fh is not None:
            self._fh.close()
        if self._parquet is not None:
            self._parquet.close()
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
