"""The hull's six rigid-body degrees of freedom, in the order of every hull vector and matrix
(surge, sway, heave along x, y, z; roll, pitch, yaw about them)."""

DOF_NAMES = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")
