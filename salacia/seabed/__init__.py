"""The seabed: the spudcan's load–penetration curves read from files, the contact laws
(virgin, memory) and the V–H–M strain-hardening yield surface (docs/theory/seabed.md,
docs/seabed-yield-surface.md).
"""
