"""Studies: their definition (grid, cases, axes, criteria), the Dask runner, the study
dataset and its figures (docs/user-guide/studies.md).
"""
