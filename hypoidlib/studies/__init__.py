"""Layer 5 — studies over many responses: operating maps over speed and a second
parameter (``maps``) and Monte Carlo tolerance studies (``tolerance``; what a population
shows — exceedance, quantile curves, sensitivities — in ``population``), in process or on a
Dask cluster.

May import: every layer below (model, engine, solvers, analysis) and its own modules.
Notebook 10.
"""
