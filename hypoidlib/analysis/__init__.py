"""Layer 4 — analysis: frequency and load responses (``response``) as ``Branch`` es with
their special points, the complete response diagram (``diagram``, ``attractors``), the
unbounded band, two-parameter curves through grazing corners (``curves``, ``corners``),
readings at given speeds on any stable attractor and on the run-up (``readings``),
swept integration and regime maps, time responses, Lyapunov exponents, basins, harmonic
balance, and the figures of these results (``plotting``, so that ``result.plot()`` needs
no upward import).

May import: ``hypoidlib.model``, ``engine``, ``solvers`` and its own modules.  Notebooks
04–07 and 09.
"""
