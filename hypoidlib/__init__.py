"""hypoidlib: nonlinear dynamics of hypoid (and other) gear pairs with backlash.

Single-DOF torsional mesh model with time-varying mesh stiffness, static transmission
error and backlash; see notebooks/01_model_derivation.ipynb for the derivation.
"""
from .model import GearPair, Model
from . import presets

__all__ = ["Model", "GearPair", "presets"]
__version__ = "0.1.0"
