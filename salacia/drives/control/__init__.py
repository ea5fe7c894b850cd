"""Control of the jacking drives: the controller design from the machine data (DTC, FOC, V/f),
the levelling strategies and the compiled per-sample kernels (docs/theory/control.md).
"""
