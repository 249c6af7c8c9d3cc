"""Layer 1 — the model: the derivation (SymPy, run by hand or by the tests, never by
``import hypoidlib``), the kernels it generates (``_generated``), the nondimensional
``Model`` and dimensional ``GearPair`` (``mesh``), a gear system described as data
(``system``: bodies, shafts, meshes, torques) with its Lagrange equations (``lagrange``,
SymPy, built when asked), presets, Fourier fits of measured mesh curves, parameter axes and
input checks (``validation``).

May import: numpy, numba, SciPy, SymPy (derivation and Lagrange equations only, never at
import) and its own modules; nothing else of hypoidlib.  Notebook 01 derives it.
"""
