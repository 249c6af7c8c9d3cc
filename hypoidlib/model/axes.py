"""Parameter axes: one scalar of the model as an object that can read it, set it, say
which values it may take, and convert it to engineering units through a gear pair.

    axis("zeta").get(model)          -> ζ
    axis("te[0]").set(model, 0.2)    -> the model with ε₁ = 0.2
    axis("load").domain(model)       -> (0, inf)
    axis("load").label(gp)           -> "pinion torque [N m]"; .to_units(F, gp) -> T_p
    pair_axis("backlash").set(gp, 2e-5)  -> the GearPair with 2b = 20 µm

``MODEL_AXES`` are the Model's scalars (the load F, ζ, κ_c, te[r], stiffness[r]) that the
curves and operating maps move; ``OMEGA`` is the frequency ratio (the continuation axis of
a frequency response; not a field of the model).  ``PAIR_AXES`` are the GearPair's
scalars a tolerance study scatters (TE, backlash, stiffness variation, torque, ζ), in SI
units.  Notebook 10 maps the response over them.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import validation as check
from .mesh import GearPair, Model

__all__ = ["Axis", "PairAxis", "SystemAxis", "axis", "pair_axis", "system_axis", "OMEGA",
           "MODEL_AXES", "PAIR_AXES", "SYSTEM_AXES", "model_fields", "model_differs"]

MODEL_AXES = ("load", "zeta", "coast_ratio", "te[r]", "stiffness[r]")
_NAMES = {"load": "mean load F [-]", "zeta": "damping ratio ζ [-]",
          "coast_ratio": "coast stiffness ratio κ_c [-]", "omega": "frequency ratio Ω [-]"}


@dataclass(frozen=True)
class Axis:
    """A scalar of a ``Model``: field ``field`` (element ``index`` of a harmonic list),
    named ``name`` ("load", "zeta", "coast_ratio", "te[0]", "stiffness[1]"); ``OMEGA``
    (field None) is the frequency ratio."""

    name: str
    field: str | None
    index: int | None = None

    def get(self, model) -> float:
        """The axis value in ``model``."""
        if self.field is None:
            raise ValueError("Ω is the frequency ratio, not a field of the model")
        v = getattr(model, self.field)
        return float(v if self.index is None else v[self.index])

    def set(self, model, value) -> Model:
        """``model`` with the axis at ``value`` (validated by ``Model``: a value outside
        the domain is a ValueError naming the field)."""
        if self.field is None:
            raise ValueError("Ω is the frequency ratio, not a field of the model")
        if self.index is None:
            return model.replace(**{self.field: float(value)})
        vals = list(getattr(model, self.field))
        vals[self.index] = float(value)
        return model.replace(**{self.field: vals})

    def domain(self, model) -> tuple:
        """(low, high) of the values the axis may take in ``model`` (open at an end where
        the model refuses the end value itself): Ω > 0, load ≥ 0, 0 ≤ ζ < 1,
        1e-3 ≤ κ_c ≤ 1e3, any TE amplitude, |α_r| < 1 − Σ of the other |α|."""
        if self.field in (None, "load"):  # Ω, F
            return 0.0, math.inf
        if self.field == "zeta":
            return 0.0, 1.0
        if self.field == "coast_ratio":
            return check.COAST_MIN, check.COAST_MAX
        if self.field == "stiffness":
            rest = 1.0 - sum(abs(a) for i, a in enumerate(model.stiffness) if i != self.index)
            return -rest, rest
        return -math.inf, math.inf

    def label(self, gear_pair=None) -> str:
        """The axis label: nondimensional, or in engineering units with a gear pair (the
        load as pinion torque [N m], a TE amplitude in µm, Ω as pinion speed [rpm])."""
        _check_pair(gear_pair)
        if gear_pair is not None:
            if self.field == "load":  # a system's torque axis names its torque
                return getattr(gear_pair, "torque_label", "pinion torque [N m]")
            if self.field == "te":
                harmonic = "" if self.index == 0 else f", mesh harmonic {self.index + 1}"
                return f"TE amplitude{harmonic} [µm]"
            if self.field is None:
                return "pinion speed [rpm]"
        return _NAMES.get(self.name, f"{self.name} [-]")

    def to_units(self, values, gear_pair=None) -> np.ndarray:
        """``values`` of the axis in the units of ``label(gear_pair)``."""
        _check_pair(gear_pair)
        values = np.asarray(values, dtype=float)
        if gear_pair is None:
            return values
        if self.field == "load":
            return gear_pair.torque_from_load(values)
        if self.field == "te":
            return gear_pair.dte_um(values)
        if self.field is None:
            return gear_pair.pinion_rpm(values)
        return values


OMEGA = Axis("omega", None)


def axis(name) -> Axis:
    """The ``Axis`` of a Model scalar by name (an Axis is returned as it is): "load",
    "zeta", "coast_ratio", "te[r]", "stiffness[r]" (r a harmonic index) or "omega"."""
    if isinstance(name, Axis):
        return name
    if not isinstance(name, str):
        raise ValueError(f"parameter must be one of {', '.join(MODEL_AXES)}, got {name!r}")
    if name == "omega":
        return OMEGA
    if name in ("load", "zeta", "coast_ratio"):
        return Axis(name, name)
    for f in ("te", "stiffness"):
        if name.startswith(f + "[") and name.endswith("]"):
            index = name[len(f) + 1:-1]
            if index.isascii() and index.isdigit() and index == str(int(index)):
                return Axis(name, f, int(index))
    raise ValueError(f"parameter must be one of {', '.join(MODEL_AXES)} (r a harmonic "
                     f"index), got {name!r}")


def model_axis(model, name) -> Axis:
    """``axis(name)`` checked against ``model``: a harmonic index must exist in it."""
    try:
        a = axis(name)
    except ValueError:
        if isinstance(model, Model):
            raise
        raise ValueError(f"parameter {name!r} is not an axis of a {type(model).__name__}: "
                         "it moves only Ω and the common load (parameter='load')") from None
    if not isinstance(model, Model) and a.field not in (None, "load"):
        raise ValueError(f"parameter {a.name!r} is not an axis of a "
                         f"{type(model).__name__}: it moves only Ω and the common load")
    if a.index is not None:
        check.count(f"{a.field} harmonic index", a.index, 0, len(getattr(model, a.field)) - 1)
    return a


# ---------------------------------------------------------------------------------------
# Axes of a GearPair (SI units): what a tolerance study scatters
# ---------------------------------------------------------------------------------------

PAIR_AXES = {
    "te": "first static-TE harmonic amplitude [m]",
    "backlash": "total backlash 2b [m]",
    "stiffness_variation": "first mesh-stiffness harmonic α_1 [-]",
    "torque_pinion": "pinion torque [N m]",
    "damping_ratio": "mesh damping ratio ζ [-]",
}


@dataclass(frozen=True)
class PairAxis:
    """A scalar of a ``GearPair`` in SI units (``PAIR_AXES``): the first harmonic of a
    harmonic list ("te", "stiffness_variation"), or a field; setting ``damping_ratio``
    drops a damping coefficient given instead."""

    name: str

    def get(self, gear_pair) -> float:
        v = getattr(gear_pair, self.name)
        if self.name in ("te", "stiffness_variation"):
            return float(v[0]) if len(v) else 0.0
        return float(v)

    def set(self, gear_pair, value) -> GearPair:
        """``gear_pair`` with the axis at ``value`` (validated by ``GearPair``)."""
        if self.name in ("te", "stiffness_variation"):
            seq = list(getattr(gear_pair, self.name)) or [0.0]
            seq[0] = float(value)
            return dataclasses.replace(gear_pair, **{self.name: seq})
        if self.name == "damping_ratio":
            return dataclasses.replace(gear_pair, damping_ratio=float(value), damping=None)
        return dataclasses.replace(gear_pair, **{self.name: float(value)})


# ---------------------------------------------------------------------------------------
# Axes of a GearSystem (SI units): a field of one of its parts, or the torques
# ---------------------------------------------------------------------------------------

SYSTEM_AXES = {
    "torque": "the first torque [N m] (every torque scaled alike, so the load's direction "
              "stays)",
    "<part>.<field>": "a number field of the body, shaft or mesh named <part> [SI], e.g. "
                      "'input shaft.stiffness', 'mesh.backlash'",
    "<part>.<field>[r]": "harmonic r of a mesh's te, stiffness_variation or "
                         "radius_variation ([0] if omitted)",
}
_HARMONIC_FIELDS = ("te", "stiffness_variation", "radius_variation")


@dataclass(frozen=True)
class SystemAxis:
    """A scalar of a ``GearSystem`` in SI units (``SYSTEM_AXES``): ``field`` of the part
    named ``part`` (harmonic ``index`` of a harmonic list), or ``part`` None for the
    torques (the first torque's value; every torque scaled by the same factor).  ``name``
    is canonical ("mesh.te[0]" for "mesh.te"), so two names of one scalar are equal."""

    name: str
    part: str | None
    field: str | None = None
    index: int | None = None

    def _find(self, system):
        """(group, index, part) of the part, its field checked: a number, or a harmonic
        list with ``index``; a ValueError naming what is wrong and what is allowed."""
        for group in ("bodies", "shafts", "meshes"):
            for k, p in enumerate(getattr(system, group)):
                if p.name == self.part:
                    numbers = [f.name for f in dataclasses.fields(p)
                               if isinstance(getattr(p, f.name), (int, float))
                               and not isinstance(getattr(p, f.name), bool)]
                    harmonic = [f for f in _HARMONIC_FIELDS if hasattr(p, f)]
                    if self.field not in numbers + harmonic:
                        raise ValueError(
                            f"parameter {self.name!r}: {type(p).__name__} {self.part!r} has "
                            f"no number field {self.field!r}; its fields: "
                            f"{', '.join(numbers + [h + '[r]' for h in harmonic])}")
                    return group, k, p
        names = [p.name for g in ("bodies", "shafts", "meshes") for p in getattr(system, g)]
        raise ValueError(f"parameter {self.name!r}: no part named {self.part!r} in the "
                         f"system (parts: {', '.join(map(repr, names))})")

    def get(self, system) -> float:
        if self.part is None:
            return float(system.torques[0].value)
        _, _, p = self._find(system)
        v = getattr(p, self.field)
        return float(v[self.index] if len(v) > self.index else 0.0) \
            if self.index is not None else float(v)

    def set(self, system, value):
        """``system`` with the axis at ``value`` (validated by the part: a ValueError
        naming the part and the field)."""
        value = float(value)
        if self.part is None:
            first = system.torques[0].value
            if first == 0:
                raise ValueError(f"parameter {self.name!r}: the first torque is 0, so the "
                                 "torques cannot be scaled to a value")
            k = value / first
            torques = tuple(dataclasses.replace(t, value=t.value * k) for t in system.torques)
            return dataclasses.replace(system, torques=torques)
        group, k, p = self._find(system)
        if self.index is not None:
            seq = list(getattr(p, self.field))
            seq += [0.0] * (self.index + 1 - len(seq))
            seq[self.index] = value
            changes = {self.field: tuple(seq)}
            phase = {"te": "te_phase", "stiffness_variation": "stiffness_phase",
                     "radius_variation": "radius_phase"}[self.field]
            old = tuple(getattr(p, phase))
            changes[phase] = old + (0.0,) * (len(seq) - len(old))
        else:
            current = getattr(p, self.field)
            if isinstance(current, int) and value != int(value):
                raise ValueError(f"parameter {self.name!r}: {self.field} is a whole number, "
                                 f"got {value!r}")
            changes = {self.field: int(value) if isinstance(current, int) else value}
        parts = list(getattr(system, group))
        parts[k] = dataclasses.replace(p, **changes)
        return dataclasses.replace(system, **{group: tuple(parts)})


SYSTEM_HARMONICS_MAX = 64  # harmonic indices 0 … 63 (each harmonic costs steps)


def system_axis(name) -> SystemAxis:
    """The ``SystemAxis`` named ``name``: "torque", "<part>.<field>" or
    "<part>.<field>[r]" (``SYSTEM_AXES``; r = 0 … 63); a ValueError for another form."""
    if isinstance(name, SystemAxis):
        return name
    if not isinstance(name, str):
        raise ValueError(f"parameter must be a name of the form {', '.join(SYSTEM_AXES)}, "
                         f"got {name!r}")
    if name == "torque":
        return SystemAxis(name, None)
    part, dot, field = name.rpartition(".")
    index = None
    if field.endswith("]") and "[" in field:
        field, _, idx = field[:-1].partition("[")
        if not (idx.isascii() and idx.isdigit() and idx == str(int(idx))):
            raise ValueError(f"parameter {name!r}: the harmonic index must be a whole number "
                             "without leading zeros")
        index = int(idx)
        if index >= SYSTEM_HARMONICS_MAX:
            raise ValueError(f"parameter {name!r}: the harmonic index must be below "
                             f"{SYSTEM_HARMONICS_MAX}")
    if not dot or not part or not field or "[" in field or "]" in field:
        raise ValueError(f"parameter {name!r} must be 'torque' or '<part>.<field>' (e.g. "
                         "'input shaft.stiffness', 'mesh.te[0]')")
    if field in _HARMONIC_FIELDS:
        index = 0 if index is None else index
        return SystemAxis(f"{part}.{field}[{index}]", part, field, index)
    if index is not None:
        raise ValueError(f"parameter {name!r}: only {', '.join(_HARMONIC_FIELDS)} take a "
                         "harmonic index")
    return SystemAxis(name, part, field, index)


def pair_axis(name) -> PairAxis:
    """The ``PairAxis`` of a GearPair scalar by name (one of ``PAIR_AXES``)."""
    if isinstance(name, PairAxis):
        return name
    if name not in PAIR_AXES:
        raise ValueError(f"parameter must be one of {', '.join(PAIR_AXES)}, got {name!r}")
    return PairAxis(name)


# ---------------------------------------------------------------------------------------
# The model's fields, read from the dataclass itself
# ---------------------------------------------------------------------------------------

def model_fields(model) -> dict:
    """{field: value} of every field of ``model`` (lists for the harmonic sequences; a
    system's models as nested records), from ``dataclasses.fields``: a JSON-ready record
    of the model."""
    out = {}
    for f in dataclasses.fields(model):
        if not f.init:  # derived from the others (a SystemModel's reduced equations)
            continue
        v = getattr(model, f.name)
        out[f.name] = model_fields(v) if dataclasses.is_dataclass(v) else \
            [model_fields(x) if dataclasses.is_dataclass(x) else x for x in v] \
            if isinstance(v, (tuple, list, np.ndarray)) else v
    return out


def model_differs(a, b, except_axis=None):
    """The name of the first field (``dataclasses.fields``) in which models a and b differ
    beyond round-off (1e-12 relative), ``except_axis``'s field excepted, or None; in a
    system of models the dotted path to it (``"b.zeta"``)."""
    if type(a) is not type(b):
        return "type"
    skip = axis(except_axis).field if except_axis is not None else None
    for f in dataclasses.fields(a):
        if f.name == skip or not f.compare:
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(va):
            inner = model_differs(va, vb, except_axis)
            if inner:
                return f"{f.name}.{inner}"
            continue
        if isinstance(va, (tuple, list)) and any(dataclasses.is_dataclass(x) for x in va):
            # parts of a system (bodies, shafts, meshes, torques): one by one
            if len(va) != len(vb):
                return f.name
            for k, (pa, pb) in enumerate(zip(va, vb)):
                inner = model_differs(pa, pb, except_axis)
                if inner:
                    return f"{f.name}[{k}].{inner}"
            continue
        if isinstance(va, str) or va is None or vb is None:
            if va != vb:
                return f.name
            continue
        x, y = np.atleast_1d(va), np.atleast_1d(vb)
        if x.shape != y.shape or not np.allclose(x, y, rtol=1e-12, atol=1e-15):
            return f.name
    return None


def _check_pair(gear_pair):
    """A GearPair, or what gives a system the same units (``studies.units.SystemUnits``)."""
    try:
        check.gear_pair(gear_pair)
    except TypeError:
        raise ValueError(f"gear_pair must be a GearPair, got {type(gear_pair).__name__}") \
            from None
