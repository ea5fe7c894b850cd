"""The leg: the 3D truss of Euler–Bernoulli beams, its mass, modes and damping, and the
Morison loads of the members and the spudcan (docs/theory/leg.md,
docs/theory/leg-hydrodynamics.md).
"""
