"""The sea: regular Airy waves and irregular seas drawn from a spectrum (JONSWAP or a file),
their kinematics at any point, and the breaking limits (docs/theory/sea.md).
"""
