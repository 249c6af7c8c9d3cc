"""Checks at the public boundary: every argument is of the right kind, finite and in its
range before anything reaches a compiled kernel; a violation is a ``ValueError`` (or
``TypeError`` for the wrong kind of object) that names the parameter and its allowed range.

One helper per kind of argument, used by every public function:

    real(name, x, lo, hi)      a finite real number (not a string, not a bool) in a range
    count(name, n, lo, hi)     an integer (2.0 is accepted, 2.5 is not) in a range
    state(name, s)             two finite numbers (u, u') of bounded size
    states(name, s)            an (n, 2) array of them
    grid(name, g, lo, hi)      a non-empty 1-D array of finite values in a range
    interval(name, r, lo, hi)  a (low, high) pair with lo ≤ low < high ≤ hi
    choice(name, x, options)   one of a few strings
    omega / steps              the frequency ratio and the step grid (bounded work)
"""
from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["real", "count", "state", "states", "grid", "interval", "choice", "omega",
           "steps", "flag", "model", "finite_result", "OMEGA_MIN", "OMEGA_MAX", "STATE_MAX", "MIN_STEPS_PER_PERIOD",
           "MAX_STEPS_PER_PERIOD", "H_LIMIT", "MAX_PERIODS", "ImplausibleInputWarning",
           "magnitude", "PLAUSIBLE"]

OMEGA_MIN = 0.01      # below, a period needs > 10⁴ steps: quasi-static, use the statics
OMEGA_MAX = 100.0     # far above every mesh resonance of the model
STATE_MAX = 1e6       # |u|, |u'| of a start state (in half backlashes): beyond, overflow
MIN_STEPS_PER_PERIOD = 16
MAX_STEPS_PER_PERIOD = 100_000
H_LIMIT = 0.5         # largest step in τ that keeps RK6 within 1e-6 per period (notebook 02)
MAX_PERIODS = 10_000_000  # periods in one call (bounded work)
# coast/drive stiffness ratio κ_c: above 1e3 the coast-flank frequency √κ_c times the sweep
# step (0.1) exceeds ≈ 3, where the explicit RK6 step is no longer stable (the run
# overflows); below 1e-3 the back flank is 1000× softer than the drive flank (no real pair)
COAST_MIN, COAST_MAX = 1e-3, 1e3


class ImplausibleInputWarning(UserWarning):
    """A dimensional input that is legal but outside the usual range for gear pairs."""


# GearPair magnitudes [SI]: (error below, warn below, warn above, error above, unit, scale
# for the message, unit of the message).  Outside the outer bounds a value is refused
# (almost surely a unit slip); between outer and inner bounds it is warned about.
# Arguments for the ranges: docs/validation.md "Plausible gear-pair inputs".
PLAUSIBLE = {
    "inertia":        (1e-8, 1e-6, 1e2, 1e4, "kg m²", 1.0, "kg m²"),
    "radius":         (1e-4, 1e-3, 1.0, 10.0, "m", 1e3, "mm"),
    "mesh_stiffness": (1e4, 1e6, 1e10, 1e12, "N/m", 1.0, "N/m"),
    "backlash":       (1e-7, 1e-6, 2e-3, 1e-2, "m", 1e6, "µm"),
    "te":             (None, None, 1e-4, 1e-3, "m", 1e6, "µm"),
    "torque_pinion":  (None, None, 1e5, 1e8, "N m", 1.0, "N m"),
    "teeth":          (1, 1, 1000, 10000, "", 1.0, ""),
}


def magnitude(name, x, kind, hint=""):
    """Check a (finite) dimensional GearPair value against ``PLAUSIBLE[kind]``: a
    ValueError with the range, unit and ``hint`` outside the outer bounds, an
    ``ImplausibleInputWarning`` between outer and inner bounds.  Returns x."""
    import warnings
    e_lo, w_lo, w_hi, e_hi, unit, scale, shown = PLAUSIBLE[kind]
    ax = abs(x)
    u = f" {unit}" if unit else ""

    def txt(v):
        return f"{v:g}{u}" + (f" ({v * scale:g} {shown})" if shown != unit else "")
    lo_t = txt(e_lo) if e_lo is not None else "0"
    hint = f"; {hint}" if hint else ""
    if (e_lo is not None and ax < e_lo) or ax > e_hi:
        raise ValueError(f"{name} = {x:g}{u} is implausible: it must be in [{lo_t}, "
                         f"{txt(e_hi)}]{hint}")
    if (w_lo is not None and ax < w_lo) or ax > w_hi:
        w_lo_t = txt(w_lo) if w_lo is not None else "0"
        warnings.warn(f"{name} = {x:g}{u} is unusual for a gear pair (usual range "
                      f"[{w_lo_t}, {txt(w_hi)}]){hint}", ImplausibleInputWarning,
                      stacklevel=4)
    return x


def _fmt(x):
    return f"{x:g}" if isinstance(x, float) else str(x)


def _range_text(lo, hi, lo_open, hi_open):
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '≥'} {_fmt(lo)}"
    if hi is not None:
        return f"{'<' if hi_open else '≤'} {_fmt(hi)}"
    return ""


def real(name, value, lo=None, hi=None, lo_open=False, hi_open=False, what="") -> float:
    """``value`` as a float: a finite real number in the range (bounds inclusive unless
    ``lo_open``/``hi_open``)."""
    label = f"{name} ({what})" if what else name
    rng = _range_text(lo, hi, lo_open, hi_open)
    rng = f" {rng}" if rng else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{label} must be a finite real number{rng}, got {value!r} "
                         f"({type(value).__name__})")
    x = float(value)
    ok = math.isfinite(x)
    if ok and lo is not None:
        ok = x > lo if lo_open else x >= lo
    if ok and hi is not None:
        ok = x < hi if hi_open else x <= hi
    if not ok:
        raise ValueError(f"{label} must be a finite real number{rng}, got {value!r}")
    return x


def count(name, value, lo=0, hi=None, what="") -> int:
    """``value`` as an int: an integer (integer-valued floats accepted) in [lo, hi]."""
    label = f"{name} ({what})" if what else name
    rng = _range_text(lo, hi, False, False)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{label} must be an integer {rng}, got {value!r} "
                         f"({type(value).__name__})")
    x = float(value)
    if not math.isfinite(x) or x != math.floor(x):
        raise ValueError(f"{label} must be an integer {rng}, got {value!r}")
    n = int(x)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        raise ValueError(f"{label} must be an integer {rng}, got {value!r}")
    return n


def flag(name, value) -> bool:
    """A bool (True/False, numpy bools accepted)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _array(name, value, what):
    if isinstance(value, (str, bytes)) or value is None:
        raise ValueError(f"{name} must be {what}, got {value!r}")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {what}, got {value!r}") from None
    return a


def state(name, value, bound=STATE_MAX, n=2) -> np.ndarray:
    """A state as a float array of shape (n,) — (u, u') for the mesh model — finite, each
    |·| ≤ ``bound``."""
    a = None
    if not (isinstance(value, (str, bytes)) or value is None) and np.ndim(value) <= 2:
        try:
            a = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            a = None
    if a is None or a.shape != (n,) or not all(math.isfinite(x) and abs(x) <= bound
                                               for x in a.tolist()):
        what = (f"two finite numbers (u, u') with |u|, |u'| ≤ {bound:g}" if n == 2 else
                f"{n} finite numbers (the system's state) each of size ≤ {bound:g}")
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return a.copy()


def states(name, value, n=None, bound=STATE_MAX) -> np.ndarray:
    """An (n, 2) float array of finite states (n ≥ 1; ``n`` enforced when given)."""
    what = (f"an ({'n' if n is None else n}, 2) array of finite states (u, u') with "
            f"|u|, |u'| ≤ {bound:g}")
    a = np.atleast_2d(_array(name, value, what))
    if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 1 or (n is not None and a.shape[0] != n) \
            or not np.all(np.isfinite(a)) or np.any(np.abs(a) > bound):
        raise ValueError(f"{name} must be {what}, got shape {np.shape(value)}"
                         + ("" if a.size == 0 or np.all(np.isfinite(a)) else
                            " with non-finite entries"))
    return np.ascontiguousarray(a)


def grid(name, value, lo=None, hi=None, lo_open=False, min_size=1) -> np.ndarray:
    """A 1-D float array of at least ``min_size`` finite values in the range."""
    rng = _range_text(lo, hi, lo_open, False)
    what = f"a non-empty 1-D grid of finite values{' ' + rng if rng else ''}"
    a = _array(name, value, what)
    if a.ndim > 1:
        raise ValueError(f"{name} must be {what}, got an array of shape {a.shape} (not "
                         "flattened: pass a 1-D grid)")
    a = a.reshape(-1)
    bad = a.size < min_size or not np.all(np.isfinite(a))
    if not bad and lo is not None:
        bad = bool(np.any(a <= lo) if lo_open else np.any(a < lo))
    if not bad and hi is not None:
        bad = bool(np.any(a > hi))
    if bad:
        raise ValueError(f"{name} must be {what} (at least {min_size} value"
                         f"{'s' if min_size > 1 else ''}), got {value!r}")
    return a


def interval(name, value, lo=None, hi=None, lo_open=False) -> tuple:
    """A (low, high) pair of finite floats with low < high inside [lo, hi]."""
    rng = (f"{'(' if lo_open else '['}{_fmt(lo) if lo is not None else '-inf'}, "
           f"{_fmt(hi) if hi is not None else 'inf'}]")
    try:
        a, b = value
        a, b = real(name, a), real(name, b)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair of finite numbers in {rng} "
                         f"with low < high, got {value!r}") from None
    ok = a < b and (lo is None or (a > lo if lo_open else a >= lo)) and (hi is None or b <= hi)
    if not ok:
        raise ValueError(f"{name} must be a (low, high) pair in {rng} with low < high, "
                         f"got {value!r}")
    return a, b


def choice(name, value, options) -> str:
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be one of {', '.join(repr(o) for o in options)}, "
                         f"got {value!r}")
    return value


def model(value, name="model", systems=False):
    """A nondimensional ``Model`` (duck-typed: the kernels need its harmonic table); with
    ``systems=True`` also a system of several states that brings its own engine
    (``shooting_map``, ``flow``: e.g. ``UncoupledMeshes``).  Elsewhere such a system is a
    TypeError saying what it can be given to."""
    if hasattr(value, "harmonic_table") and hasattr(value, "zeta") \
            and hasattr(value, "coast_ratio"):
        return value
    if hasattr(value, "shooting_map") and hasattr(value, "flow"):
        if systems:
            return value
        raise TypeError(
            f"{name} is a {type(value).__name__} (a system of {value.n_states} states): this "
            f"function runs the mesh model's compiled kernels and takes a hypoidlib.Model; "
            f"a system goes through flow, periodic_orbit, frequency_response, "
            f"load_response, switch, continue_orbit, the fold/period-doubling/grazing "
            f"curves, unbounded_band and response_diagram (with search=True for a "
            f"SystemModel, search=False otherwise)")
    hint = " (a GearPair gives one with .model())" if hasattr(value, "teeth_pinion") else ""
    raise TypeError(f"{name} must be a hypoidlib.Model{hint}, got {type(value).__name__}")


def gear_pair(value, model=None, name="gear_pair"):
    """None, or a ``GearPair`` (TypeError otherwise) whose nondimensional model is ``model``
    (ValueError otherwise: its units would convert another pair's results)."""
    if value is None:
        return None
    if not (hasattr(value, "teeth_pinion") and hasattr(value, "force_scale")
            and callable(getattr(value, "model", None))):
        raise TypeError(f"{name} must be a hypoidlib.GearPair (for rpm, µm and N) or None, "
                        f"got {type(value).__name__}")
    if model is not None and value.model() != model:
        raise ValueError(f"{name} {value.name!r} does not belong to these results: its model "
                         f"{value.model()} differs from theirs, {model}; its units would "
                         "convert another pair's response (compute with "
                         "response_diagram(gear_pair) or pass that pair)")
    return value


def omega(value, name="omega") -> float:
    """The frequency ratio Ω = ω_mesh/ω_n in [OMEGA_MIN, OMEGA_MAX]."""
    return real(name, value, OMEGA_MIN, OMEGA_MAX, what="frequency ratio Ω = ω_mesh/ω_n")


def omega_interval(value, name="omega") -> tuple:
    return interval(name, value, OMEGA_MIN, OMEGA_MAX)


def min_steps(om, harmonics=1) -> int:
    """The fewest grid steps per period at Ω that keep the method accurate: 16, 8 per
    harmonic, and a step ≤ H_LIMIT."""
    return max(MIN_STEPS_PER_PERIOD, 8 * int(harmonics),
               int(math.ceil(2 * math.pi / (om * H_LIMIT))))


def steps(value, om, harmonics=1, name="steps_per_period"):
    """None (the default step policy) or an integer number of grid steps per period in
    [min_steps(Ω), MAX_STEPS_PER_PERIOD]."""
    if value is None:
        return None
    return count(name, value, min_steps(om, harmonics), MAX_STEPS_PER_PERIOD,
                 what=f"grid steps per excitation period at Ω = {om:g}")


def finite_result(what, values, omegas):
    """Raise FloatingPointError naming the frequencies where a kernel result is not finite
    (a trajectory that overflowed): a result is never silently NaN or inf."""
    v = np.asarray(values, dtype=float)
    om = np.asarray(omegas, dtype=float).reshape(-1)
    bad = ~np.all(np.isfinite(v.reshape(len(om), -1)), axis=1)
    if np.any(bad):
        where = ", ".join(f"{w:.6g}" for w in om[bad][:5])
        raise FloatingPointError(f"{what} is not finite at Ω = {where}"
                                 f"{' …' if bad.sum() > 5 else ''} (the trajectory overflowed)")
    return values
