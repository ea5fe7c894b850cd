"""Energy books of the drives: supply, DC link, inverters, machines, gears.

Kept in one float array ``books`` (N_BOOKS,) [J], updated in compiled code at every
controller sample (`book_sample`) and, for the mechanical losses, at every accepted
integration step (`salacia.extremes.track_step`, into the tracker's ``work``):

- ``BOOK_CONSUMED``, ``BOOK_REGENERATED``: the machines' terminal energy of each sample,
  by its sign (motoring, generating), summed over machines;
- ``BOOK_TERMINAL``: the net terminal energy (consumed − regenerated);
- ``BOOK_COPPER``: stator and rotor copper losses;
- ``BOOK_AIRGAP``: the electromagnetic work on the rotors, ∫τ ω_m (net, to the shafts);
- ``BOOK_MAGNETIC``: the change of the machines' stored magnetic energy;
- ``BOOK_SUPPLY``: the energy from the supply (`ideal` link: the net terminal energy, the
  source takes the regenerated energy back; `chopper` link: the diode front end, ≥ 0);
- ``BOOK_CHOPPER``: dissipated in the brake resistor;
- ``BOOK_CAPACITOR``: the change of the energy stored in the bus capacitor.

The electrical balance, supply = chopper + Δcapacitor + copper + Δmagnetic + air gap, holds
to the quadrature of `salacia.drives.machine.sample_energies` (≲ 1e-8 of the energy moved): the
bus is advanced in its energy (`salacia.drives.dclink.dc_link_sample`) by the inverters'
terminal energy, and the inverters are lossless.  On the shafts the air-gap work goes to
the rotor, the shaft loss torque, the gearbox friction and the rack (`balance`).  SI units.
"""

from __future__ import annotations

import numpy as np

from salacia.drives import dclink
from salacia.drives import machine
from salacia.jit import jitable as _jitable

__all__ = ["book_energies", "BOOK_CONSUMED", "BOOK_REGENERATED", "BOOK_TERMINAL", "BOOK_COPPER", "BOOK_AIRGAP", "BOOK_MAGNETIC",
           "BOOK_SUPPLY", "BOOK_CHOPPER", "BOOK_CAPACITOR", "N_BOOKS", "new_books", "book_sample", "balance"]

BOOK_CONSUMED = 0
BOOK_REGENERATED = 1
BOOK_TERMINAL = 2
BOOK_COPPER = 3
BOOK_AIRGAP = 4
BOOK_MAGNETIC = 5
BOOK_SUPPLY = 6
BOOK_CHOPPER = 7
BOOK_CAPACITOR = 8
N_BOOKS = 9


def new_books() -> np.ndarray:
    """Empty books (N_BOOKS,) [J]."""
    return np.zeros(N_BOOKS)


@_jitable
def book_sample(books, dc, bus, lambda_s0_ab, lambda_r0_ab, lambda_s1_ab, lambda_r1_ab, u0_s_ab, omega_u,
                omega_m0, omega_m1, dt, R_s, R_r, L_s, L_r, L_m, pole_pairs):
    """Book one controller sample of every machine and advance the shared bus.

    ``dc`` (2,) the bus state, voltage [V] and chopper switch (0/1), updated in place;
    ``bus`` the `dclink.DcLinkArrays` (`dclink.IDEAL_BUS`: the ideal link, its voltage
    stays).  The machine arguments as `machine.sample_energies`.
    """
    e_t, e_cu, e_ag, dW = machine.sample_energies(lambda_s0_ab, lambda_r0_ab, lambda_s1_ab, lambda_r1_ab, u0_s_ab,
                                                  omega_u, omega_m0, omega_m1, dt, R_s, R_r, L_s, L_r, L_m,
                                                  pole_pairs)
    book_energies(books, dc, bus, e_t, e_cu, e_ag, dW, dt)


@_jitable
def book_energies(books, dc, bus, e_t, e_cu, e_ag, dW, dt):
    """Add one sample's energies of every machine (n,) [J] (`machine.sample_energies`:
    terminal, copper, air gap, magnetic change) to the ``books`` and advance the shared bus
    ``dc`` over the sample ``dt`` [s] with their net terminal energy (as `book_sample`)."""
    e_net = 0.0
    for k in range(e_t.shape[0]):
        if e_t[k] > 0.0:
            books[BOOK_CONSUMED] += e_t[k]
        else:
            books[BOOK_REGENERATED] -= e_t[k]
        e_net += e_t[k]
        books[BOOK_COPPER] += e_cu[k]
        books[BOOK_AIRGAP] += e_ag[k]
        books[BOOK_MAGNETIC] += dW[k]
    books[BOOK_TERMINAL] += e_net
    if bus.ideal:
        books[BOOK_SUPPLY] += e_net
        return
    v1, s, e_sup, e_ch, de = dclink.dc_link_sample(dc[0], dc[1], e_net / dt, dt, bus)
    dc[0] = v1
    dc[1] = s
    books[BOOK_SUPPLY] += e_sup
    books[BOOK_CHOPPER] += e_ch
    books[BOOK_CAPACITOR] += de


def balance(books, gear_friction: float, shaft_loss: float) -> dict:
    """summary.json's energy entries [J] from the ``books`` and the mechanical losses of
    the run (`salacia.extremes.Extremes.work`, summed over legs).

    ``energy_balance_residual_J``: supply − chopper − Δcapacitor − copper − Δmagnetic −
    air gap, the electrical books' closure; ``energy_moved_J`` the energy through the
    machine terminals in either direction (consumed + regenerated), its scale.
    """
    b = np.asarray(books, dtype=float)
    residual = (b[BOOK_SUPPLY] - b[BOOK_CHOPPER] - b[BOOK_CAPACITOR] - b[BOOK_COPPER] - b[BOOK_MAGNETIC]
                - b[BOOK_AIRGAP])
    return {
        "energy_consumed_J": float(b[BOOK_CONSUMED]),
        "energy_regenerated_J": float(b[BOOK_REGENERATED]),
        "energy_supplied_J": float(b[BOOK_SUPPLY]),
        "energy_chopper_J": float(b[BOOK_CHOPPER]),
        "energy_capacitor_change_J": float(b[BOOK_CAPACITOR]),
        "energy_copper_loss_J": float(b[BOOK_COPPER]),
        "energy_magnetic_change_J": float(b[BOOK_MAGNETIC]),
        "energy_airgap_J": float(b[BOOK_AIRGAP]),
        "energy_shaft_loss_J": float(shaft_loss),
        "energy_gear_friction_J": float(gear_friction),
        "energy_moved_J": float(b[BOOK_CONSUMED] + b[BOOK_REGENERATED]),
        "energy_balance_residual_J": float(residual),
    }
