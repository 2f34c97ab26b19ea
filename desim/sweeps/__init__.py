"""Sweeps: a scenario over a grid of overrides and seeds, one result row per run.

:func:`~desim.sweeps.spec.load_sweep` reads a sweep file,
:func:`~desim.sweeps.runner.run_sweep` runs it on local processes or a Dask
cluster, :mod:`~desim.sweeps.store` keeps the rows as Parquet parts (resumable),
and :func:`~desim.sweeps.aggregate.aggregate` gives the mean, std and 95 % CI
per grid point.
"""
