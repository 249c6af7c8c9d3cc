"""The one compiled helper of ``corners.py``: an extremum of u on the dynamics of a single
contact region (kept in a module of its own so that the corner logic can change without
recompiling the kernels)."""
import math

import numba
import numpy as np

from .integrator import locate_extremum, rk_substep


@numba.njit(cache=True)
def free_extremum(tau, u, v, reg, h, nmax, H, P):
    """(τ_e, u_e): the first extremum (u' = 0) of the dynamics of contact region ``reg``
    (kept throughout: no switching) from the state (u, v) at τ, in RK6 steps of h;
    (nan, nan) if u' keeps its sign for ``nmax`` steps."""
    W = np.zeros((3, 8))
    W[0, 0] = u
    W[0, 1] = v
    tab = np.empty((1, 5, 3))
    for i in range(nmax):
        rk_substep(tau, h, reg, 2, W, tab, -1, H, P)
        v0, v1 = W[0, 1], W[1, 1]
        if v0 != 0.0 and (v0 > 0.0) != (v1 > 0.0):
            s, ue = locate_extremum(tau, h, reg, W, tab, H, P)
            return tau + s, ue
        W[0, 0] = W[1, 0]
        W[0, 1] = W[1, 1]
        tau += h
    return math.nan, math.nan
