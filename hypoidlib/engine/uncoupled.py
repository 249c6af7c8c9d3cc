"""Two uncoupled mesh equations as one system of four states: the engine's system of more
than two states, and the test that the layers above it are generic in the state size.

    y = (u_a, u_a', u_b, u_b'),   u_a'' + 2ζ_a u_a' + k_a(τ) f_a(u_a) = F + …,
                                   u_b'' + 2ζ_b u_b' + k_b(τ) f_b(u_b) = F + …

at one frequency ratio Ω and one mean load F (each copy has its own damping, stiffness
and TE series, coast ratio).  Since the copies do not interact, the period map is the
pair of the copies' period maps: φ = (φ_a, φ_b), the monodromy is block-diagonal
diag(M_a, M_b), so the multipliers are the union of the copies' and det(M ∓ I) is the
product of theirs: a fold or period doubling of either copy is one of the system.  The
response quantity u (the extremes u_max, u_min that grazing points, peaks and the
diagram's amplitudes read) is the first copy's deflection u_a.  Notebook 01 derives the
mesh equation; docs/architecture.md says what a system brings to the engine.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.mesh import Model
from .integrator import Flow, MeshMap, PeriodMap, default_start, flow

__all__ = ["UncoupledMeshes"]


def _block_diagonal(a, b):
    n, m = a.shape[0], b.shape[0]
    out = np.zeros((n + m, n + m))
    out[:n, :n] = a
    out[n:, n:] = b
    return out


@dataclass(frozen=True)
class UncoupledMeshes:
    """The system of two uncoupled mesh models ``a`` and ``b`` (``Model``) at a common mean
    load (``a.load == b.load``): four states, the period map of each copy side by side.
    ``u`` is the deflection of ``a``."""

    a: Model
    b: Model
    n_states = 4
    response_states = slice(0, 2)  # (u_a, u_a') within the state

    def __post_init__(self):
        for name in ("a", "b"):
            if not isinstance(getattr(self, name), Model):
                raise TypeError(f"UncoupledMeshes.{name} must be a hypoidlib.Model, got "
                                f"{type(getattr(self, name)).__name__}")
        if self.a.load != self.b.load:
            raise ValueError(f"UncoupledMeshes: the copies share the mean load (the load "
                             f"axis moves both), got a.load = {self.a.load!r}, b.load = "
                             f"{self.b.load!r}")

    @property
    def load(self) -> float:
        return self.a.load

    @property
    def response_mesh(self) -> Model:
        """The copy whose deflection is the response quantity u: ``a``."""
        return self.a

    @property
    def meshes(self) -> tuple:
        """The mesh models of the system (its unbounded band is the union of theirs)."""
        return (self.a, self.b)

    @property
    def harmonics(self) -> int:
        """The step policy's harmonic count: the larger of the copies'."""
        return max(self.a.harmonics, self.b.harmonics)

    def replace(self, **changes) -> "UncoupledMeshes":
        """The system with changed ``load`` (both copies); other changes go to the
        copies themselves (``UncoupledMeshes(a.replace(...), b)``)."""
        if set(changes) - {"load"}:
            raise ValueError(f"UncoupledMeshes.replace changes only the common load, got "
                             f"{', '.join(sorted(changes))}")
        return UncoupledMeshes(self.a.replace(**changes), self.b.replace(**changes))

    def default_start(self) -> np.ndarray:
        return np.concatenate((default_start(self.a), default_start(self.b)))

    def shooting_map(self, period, in_load, omega, steps_per_period, phase):
        """The system's period map for the shooting problem (no compiled corrector: the
        generic bordered Newton corrects it)."""
        return _PairMap(*(MeshMap(m, period, in_load, omega, steps_per_period, phase)
                          for m in (self.a, self.b)))

    def flow(self, omega, state, periods=1, steps_per_period=None, history=False,
             **options) -> Flow:
        """``engine.flow`` of each copy from its half of ``state``, side by side; the
        extremes, the history and the events are those of ``a``."""
        state = np.asarray(state, dtype=float)
        if state.shape != (4,):
            raise ValueError(f"state must be 4 finite numbers (u_a, u_a', u_b, u_b'), got "
                             f"{state!r}")
        fa, fb = (flow(m, omega, s, periods=periods, steps_per_period=steps_per_period,
                       history=history, **options)
                  for m, s in ((self.a, state[:2]), (self.b, state[2:])))
        return Flow(state=np.concatenate((fa.state, fb.state)),
                    monodromy=None if fa.monodromy is None else
                    _block_diagonal(fa.monodromy, fb.monodromy),
                    sensitivity=None if fa.sensitivity is None else
                    np.concatenate((fa.sensitivity, fb.sensitivity)),
                    u_max=fa.u_max, u_min=fa.u_min,
                    poincare=np.hstack((fa.poincare, fb.poincare)),
                    history=fa.history, events=fa.events,
                    steps_per_period=fa.steps_per_period)


class _PairMap:
    """The shooting map of ``UncoupledMeshes``: the copies' ``MeshMap`` side by side."""

    n_states = 4
    correct = None

    def __init__(self, a, b):
        self.a, self.b = a, b

    def __call__(self, s, lam, load=None):
        pa, pb = self.a(s[:2], lam, load), self.b(s[2:], lam, load)
        if pa is None or pb is None:
            return None
        return PeriodMap(np.concatenate((pa.state, pb.state)),
                         _block_diagonal(pa.monodromy, pb.monodromy),
                         np.concatenate((pa.sensitivity, pb.sensitivity)),
                         pa.u_max, pa.u_min, np.hstack((pa.poincare, pb.poincare)))
