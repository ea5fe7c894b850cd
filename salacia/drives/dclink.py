"""The shared DC link: diode front end, capacitor bank and brake chopper (docs/theory/control.md).

Every inverter of the vessel hangs on one DC bus (``[inverter] dcLink``):

- ``ideal`` (thesis): the bus is a stiff bidirectional source at ``dcVoltage``; what the
  machines regenerate goes back to the supply.
- ``chopper``: a diode front end (no-load voltage V_0 = ``dcVoltage`` behind the DC-side
  resistance R_0 of transformer, line and diodes) charges the capacitor bank C; the diodes
  cannot take energy back, so while the leg lowers the machines' regenerated power charges C
  until the brake chopper connects its resistor R_b (hysteresis: on at v_on, off at v_off).

The bus in its stored energy e = ½ C v² [J] (the invariant of the energy books is then
linear in the state, and any Runge–Kutta scheme keeps it to round-off):

    de/dt = p_supply(v) − p_inverter − p_chopper(v),
    p_supply = v · max(V_0 − v, 0) / R_0,   p_chopper = s v² / R_b,   s ∈ {0, 1}.

It is advanced once per controller sample (`dc_link_sample`): the inverters draw their
sample's mean power (their exact terminal energy over the sample / T_s,
`salacia.drives.machine.sample_energies`), and the chopper's switch is set by its hysteresis at
the sample instant, as a digital chopper control at the controller's rate.  The
inverters apply the bus voltage of the sample's start (the bus moves by less than 1 % of
its voltage within a sample at the defaults).  SI units.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from salacia.jit import jitable as _jitable

__all__ = ["DC_LINKS", "DcLinkParameters", "DcLinkArrays", "IDEAL_BUS", "bus_arrays", "parameters_from_config",
           "chopper_switch", "dc_link_sample", "SUBSTEPS"]

DC_LINKS = ("ideal", "chopper")

#: RK4 sub-steps of the bus per controller sample (R_0 C ≈ 0.3 ms against T_s = 40 µs at
#: the defaults: the local error is below 1e-9 of the stored energy)
SUBSTEPS = 2

DcLinkArrays = namedtuple("DcLinkArrays", ["ideal", "capacitance", "supply_voltage", "supply_resistance",
                                           "chopper_on_voltage", "chopper_off_voltage", "chopper_resistance"])
DcLinkArrays.__doc__ = """The compiled arguments of `dc_link_sample` and the energy books (SI units; a numba
namedtuple, read by name): ``ideal`` True for the stiff bus of ``dcLink = ideal`` (`IDEAL_BUS`; the
other fields are then unused), else the `DcLinkParameters` of the chopper bus
(`DcLinkParameters.arrays`)."""

#: the stiff bus of ``[inverter] dcLink = ideal``: its voltage stays, the supply takes what the
#: machines regenerate
IDEAL_BUS = DcLinkArrays(True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class DcLinkParameters:
    """The shared bus (module docstring); derived from ``[inverter]`` by `parameters_from_config`.

    capacitance : C [F], every inverter's capacitor bank together.
    supply_voltage : V_0 [V], the diode front end's no-load DC voltage.
    supply_resistance : R_0 [Ω], its DC-side resistance.
    chopper_on_voltage, chopper_off_voltage : v_on > v_off [V], the chopper's hysteresis.
    chopper_resistance : R_b [Ω], the brake resistor.
    """

    capacitance: float
    supply_voltage: float
    supply_resistance: float
    chopper_on_voltage: float
    chopper_off_voltage: float
    chopper_resistance: float

    def arrays(self) -> DcLinkArrays:
        """The bus's `DcLinkArrays` for `dc_link_sample`."""
        return DcLinkArrays(False, float(self.capacitance), float(self.supply_voltage),
                            float(self.supply_resistance), float(self.chopper_on_voltage),
                            float(self.chopper_off_voltage), float(self.chopper_resistance))


def bus_arrays(parameters: DcLinkParameters | None) -> DcLinkArrays:
    """The compiled bus of a run: ``parameters.arrays()``, or `IDEAL_BUS` for None (``ideal``)."""
    return IDEAL_BUS if parameters is None else parameters.arrays()


def parameters_from_config(inverter_cfg, n_machines: int, rated_power: float, efficiency: float) -> DcLinkParameters:
    """The bus of ``n_machines`` machines of ``rated_power`` [W] and rated ``efficiency``.

    C = n · ``dcCapacitancePerMachine``.  R_0 from the droop d = ``supplyDroopRatio`` at the
    machines' rated input power P_in = n P_n/η: v (V_0 − v)/R_0 = P_in at v = (1 − d) V_0, so
    R_0 = d (1 − d) V_0² / P_in.  R_b dissipates ``chopperPowerRatio`` · n P_n at v_on:
    R_b = v_on² / (ratio · n P_n) (the default 2 is the torque limit's 2 T_n at rated speed).
    """
    v0 = float(inverter_cfg.dc_voltage)
    d = float(inverter_cfg.supply_droop_ratio)
    p_in = n_machines * rated_power / efficiency
    v_on = float(inverter_cfg.chopper_on_voltage)
    return DcLinkParameters(capacitance=n_machines * float(inverter_cfg.dc_capacitance_per_machine),
                            supply_voltage=v0, supply_resistance=d * (1.0 - d) * v0 * v0 / p_in,
                            chopper_on_voltage=v_on, chopper_off_voltage=float(inverter_cfg.chopper_off_voltage),
                            chopper_resistance=v_on * v_on / (float(inverter_cfg.chopper_power_ratio)
                                                              * n_machines * rated_power))


@_jitable
def chopper_switch(v_dc, chopper_on, v_on, v_off):
    """The chopper's switch (1.0 on, 0.0 off) after its hysteresis sees ``v_dc`` [V]."""
    if v_dc >= v_on:
        return 1.0
    if v_dc <= v_off:
        return 0.0
    return chopper_on


@_jitable
def _bus_powers(e, s, C, V0, R0, R_b):
    """(p_supply, p_chopper) [W] at stored energy ``e`` [J] and chopper switch ``s``."""
    v = math.sqrt(2.0 * max(e, 0.0) / C)
    return v * max(V0 - v, 0.0) / R0, s * v * v / R_b


@_jitable
def dc_link_sample(v_dc, chopper_on, p_inverter, dt, bus):
    """Advance the bus over one controller sample of ``dt`` [s] (module docstring).

    ``v_dc`` [V] and ``chopper_on`` (0/1) at the sample's start; ``p_inverter`` [W] the
    inverters' mean power over the sample (positive: drawn from the bus); ``bus`` the
    chopper bus's `DcLinkArrays`.  Classical RK4 in e = ½ C v² with `SUBSTEPS` steps, the
    supplied and chopped energies integrated with the same stages, so that
    ``de = e_supply − e_chopper − p_inverter dt`` holds to round-off.

    Returns ``(v_dc, chopper_on, e_supply, e_chopper, de)``: the voltage at the end, the
    switch used over the sample, the energy from the supply and into the brake resistor,
    and the change of the stored energy [J].
    """
    C, V0, R0, R_b = bus.capacitance, bus.supply_voltage, bus.supply_resistance, bus.chopper_resistance
    v_on, v_off = bus.chopper_on_voltage, bus.chopper_off_voltage
    s = chopper_switch(v_dc, chopper_on, v_on, v_off)
    e0 = 0.5 * C * v_dc * v_dc
    e = e0
    h = dt / SUBSTEPS
    e_sup = 0.0
    e_ch = 0.0
    for _ in range(SUBSTEPS):
        a1, b1 = _bus_powers(e, s, C, V0, R0, R_b)
        a2, b2 = _bus_powers(e + 0.5 * h * (a1 - b1 - p_inverter), s, C, V0, R0, R_b)
        a3, b3 = _bus_powers(e + 0.5 * h * (a2 - b2 - p_inverter), s, C, V0, R0, R_b)
        a4, b4 = _bus_powers(e + h * (a3 - b3 - p_inverter), s, C, V0, R0, R_b)
        d_sup = h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        d_ch = h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        e = e + (d_sup - d_ch - h * p_inverter)
        e_sup += d_sup
        e_ch += d_ch
    return math.sqrt(2.0 * max(e, 0.0) / C), s, e_sup, e_ch, e - e0
