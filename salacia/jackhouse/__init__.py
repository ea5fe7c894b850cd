"""The jack house: the rack-and-pinion contacts with backlash, the gearboxes and guides of
each chord, and their linear small-motion model (docs/theory/jack-house.md).
"""
