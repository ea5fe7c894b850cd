"""The electric drives: the induction machines, the two-level inverters, the DC link, the
drive energy books and the protection (docs/theory/machine.md); their control in
`salacia.drives.control`.
"""
