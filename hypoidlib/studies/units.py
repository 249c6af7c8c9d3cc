"""A gear system in engineering units (notebook 11): what the studies (tolerance studies,
operating maps) read from a ``GearSystem`` where a ``GearPair`` gives its own units."""
from __future__ import annotations

import numpy as np

__all__ = ["SystemUnits"]


class SystemUnits:
    """A ``GearSystem`` in the engineering units a ``GearPair`` gives, for the studies
    (its one mesh's half backlash b, k_m b, the pinion's speed, the first torque):
    ``model()`` (its ``SystemModel``), ``pinion_rpm``, ``dte_um``, ``force_scale``,
    ``mean_force`` [N], ``load_from_torque``/``torque_from_load`` (the first torque
    T₁ [N m], every torque scaled alike) and its ``shafts``' names."""

    def __init__(self, system):
        self.system = system
        self.mesh = system.meshes[0]
        self.shafts = tuple(sh.name for sh in system.shafts)
        self._model = None

    def model(self):
        """The ``SystemModel`` (derived on first use)."""
        if self._model is None:
            from ..engine.coupled import SystemModel
            self._model = SystemModel(self.system)
        return self._model

    @property
    def name(self) -> str:
        return self.system.name

    @property
    def teeth_pinion(self) -> int:
        return self.mesh.teeth_pinion

    @property
    def force_scale(self) -> float:
        return self.mesh.mesh_stiffness * self.mesh.half_backlash

    @property
    def mean_force(self) -> float:
        """The mean mesh force the torques transmit [N]: F k_m b, F the ``SystemModel``'s
        load (its static solution; equal to ``GearSystem.mean_mesh_forces``)."""
        return float(self.model().load * self.force_scale)

    def pinion_rpm(self, omega):
        f_n = self.system.mesh_natural_frequency_hz()
        return np.asarray(omega) * f_n * 60.0 / self.mesh.teeth_pinion

    def dte_um(self, u):
        return np.asarray(u) * 1e6 * self.mesh.half_backlash

    @property
    def omega_n(self) -> float:
        """The mesh mode's natural frequency [rad/s] (Ω = 1)."""
        return 2.0 * np.pi * self.system.mesh_natural_frequency_hz()

    def mesh_hz(self, omega):
        """The mesh frequency [Hz] of the frequency ratio Ω."""
        return np.asarray(omega) * self.system.mesh_natural_frequency_hz()

    @property
    def torque_label(self) -> str:
        """The torque axis of maps and studies: the first torque, on its body."""
        return f"torque on {self.system.torques[0].body!r} [N m]"

    def load_from_torque(self, torque):
        """The nondimensional mean load F of the first torque T₁ [N m] (F ∝ T₁; every
        torque scaled alike); T₁ must drive (> 0 in the system as given)."""
        first = self.system.torques[0]
        if not first.value > 0:
            raise ValueError(f"torques: the first torque (on {first.body!r}, {first.value:g} "
                             "N m) is the one a torque axis scales, and it must drive the "
                             "system (> 0): list the driving torque first")
        return np.asarray(torque) * (self.model().load / first.value)

    def torque_from_load(self, load):
        """The first torque T₁ [N m] of the mean load F."""
        return np.asarray(load) / self.load_from_torque(1.0)

    def __eq__(self, other):
        return isinstance(other, SystemUnits) and other.system == self.system

    def __hash__(self):
        return hash(self.system)
