"""Two-level voltage source inverters (thesis 4.1.4, 4.2; docs/theory/control.md).

A two-level VSI connects each machine phase ``x = a, b, c`` to the + (``S_x = 1``) or −
(``S_x = 0``) rail of an ideal DC link ``v_DC`` [V].  With a star-connected machine and
an isolated neutral the phase voltages are ``v_xn = v_DC (2 S_x − S_y − S_z)/3``, and
the amplitude-invariant Clarke transform (eq. 4.2) turns the eight switching states into
six active vectors of magnitude 2/3 v_DC at 0°, 60°, …, 300° and two zero vectors.

Output modes for the V/Hz laws (``[inverter] modulation``):

- ``sinusoidal`` (thesis): the ideal average output, a voltage space vector of the
  commanded amplitude and angle (`sinusoidal_voltage_ab`), exactly held by
  `salacia.drives.machine.flux_zoh_step` with ``omega_u = ω_e``;
- ``pwm``: sine-triangle carrier PWM.  Either the instantaneous switching state from the
  comparison of each phase reference with a triangular carrier (`carrier_states`, the
  voltage is then `state_voltage_ab`), or, for a reference held over one carrier period
  (regular sampling), the exact sequence of switching intervals of that period
  (`pwm_segments`, seven intervals of constant voltage to be advanced one by one with
  `flux_zoh_step` and ``omega_u = 0``), or its carrier-period average (`pwm_average_ab`,
  the reference with each phase clipped to ±v_DC/2).

Machines and inverters: ``inverter_of_machine[m]`` (shape ``(n_machines,)``, ints) names
the inverter that feeds machine ``m`` — ``arange(n)`` for one inverter per machine, zeros
for one inverter feeding all machines in parallel (`inverter_map`).  Machines on one
inverter see the same voltage (`machine_voltages_ab`); the inverter carries the sum of
their currents (`inverter_currents_ab`).

All kernels take NumPy arrays and floats, have no Python loop over machines and compile
unchanged with ``numba.njit``.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from salacia.jit import jitable as _jitable

logger = logging.getLogger(__name__)

__all__ = [
    "SWITCHING_STATES",
    "SWITCHING_STATE_BITS",
    "MODULATIONS",
    "clarke",
    "inverse_clarke",
    "switching_voltages_ab",
    "state_voltage_ab",
    "sinusoidal_voltage_ab",
    "linear_limit_amplitude",
    "linear_modulation_index",
    "triangle_carrier",
    "carrier_states",
    "pwm_average_ab",
    "pwm_segments",
    "inverter_map",
    "machine_voltages_ab",
    "inverter_currents_ab",
    "electrical_power",
]

#: Bits (S_a, S_b, S_c) of the eight switching states V0..V7, ordered so that the active
#: vectors V1..V6 lie at 0°, 60°, …, 300° (V1 = 100 on the α axis); V0 = 000, V7 = 111.
SWITCHING_STATES = (
    (0, 0, 0),
    (1, 0, 0),
    (1, 1, 0),
    (0, 1, 0),
    (0, 1, 1),
    (0, 0, 1),
    (1, 0, 1),
    (1, 1, 1),
)

#: `SWITCHING_STATES` as an (8, 3) int64 array (for compiled kernels).
SWITCHING_STATE_BITS = np.array(SWITCHING_STATES, dtype=np.int64)

MODULATIONS = ("sinusoidal", "pwm")

_SQRT3 = math.sqrt(3.0)


# --------------------------------------------------------------------------- Clarke transform


def clarke(abc):
    """Amplitude-invariant Clarke transform (eq. 4.2), abc → αβ.

    ``x_α = 2/3 (x_a − x_b/2 − x_c/2)``, ``x_β = (x_b − x_c)/√3``: a balanced set of
    amplitude X maps onto a space vector of length X; the zero sequence is dropped.

    Parameters
    ----------
    abc : (..., 3) array
        Phase quantities (last axis a, b, c).

    Returns
    -------
    (..., 2) array
        α, β components.
    """
    out = np.empty(abc.shape[:-1] + (2,))
    out[..., 0] = (2.0 * abc[..., 0] - abc[..., 1] - abc[..., 2]) / 3.0
    out[..., 1] = (abc[..., 1] - abc[..., 2]) / _SQRT3
    return out


def inverse_clarke(ab):
    """Inverse amplitude-invariant Clarke transform, αβ → abc with zero sequence 0.

    ``x_a = x_α``, ``x_b = −x_α/2 + √3/2 x_β``, ``x_c = −x_α/2 − √3/2 x_β``.

    Parameters
    ----------
    ab : (..., 2) array

    Returns
    -------
    (..., 3) array
    """
    out = np.empty(ab.shape[:-1] + (3,))
    out[..., 0] = ab[..., 0]
    out[..., 1] = -0.5 * ab[..., 0] + 0.5 * _SQRT3 * ab[..., 1]
    out[..., 2] = -0.5 * ab[..., 0] - 0.5 * _SQRT3 * ab[..., 1]
    return out


# --------------------------------------------------------------------------- switching states


def state_voltage_ab(state_bits, v_dc):
    """Stator voltage space vectors of switching states [V].

    The pole voltages ``v_x0 = v_DC (S_x − 1/2)`` differ from the phase voltages only by
    the common mode, which the Clarke transform drops: ``u_α = v_DC (2S_a − S_b − S_c)/3``,
    ``u_β = v_DC (S_b − S_c)/√3``.

    Parameters
    ----------
    state_bits : (n, 3) int array
        (S_a, S_b, S_c) of each inverter or machine.
    v_dc : (n,) array or float
        DC-link voltage [V].

    Returns
    -------
    (n, 2) array
        u_s_ab [V].
    """
    out = np.empty((state_bits.shape[0], 2))
    out[:, 0] = v_dc * (2.0 * state_bits[:, 0] - state_bits[:, 1] - state_bits[:, 2]) / 3.0
    out[:, 1] = v_dc * (state_bits[:, 1] - state_bits[:, 2]) / _SQRT3
    return out


def switching_voltages_ab(v_dc):
    """αβ voltages of the eight switching states V0..V7 [V], shape (8, 2).

    Active vectors V1..V6: magnitude 2/3 v_DC at 0°, 60°, …, 300°; V0, V7: zero.

    Parameters
    ----------
    v_dc : float
        DC-link voltage [V].
    """
    return state_voltage_ab(SWITCHING_STATE_BITS, float(v_dc))


# --------------------------------------------------------------------------- ideal sine output


@_jitable
def sinusoidal_voltage_ab(amplitude, theta_u):
    """Ideal sinusoidal inverter output ``u = |u| e^{jθ_u}`` [V] (V/Hz, thesis 4.3).

    Parameters
    ----------
    amplitude : (n,) array or float
        Space-vector amplitude = phase peak voltage [V].
    theta_u : (n,) array
        Angle of the voltage vector [rad].

    Returns
    -------
    (n, 2) array
        u_s_ab [V].
    """
    out = np.empty((theta_u.shape[0], 2))
    out[:, 0] = amplitude * np.cos(theta_u)
    out[:, 1] = amplitude * np.sin(theta_u)
    return out


def linear_modulation_index(modulation):
    """Largest undistorted sinusoidal amplitude of a two-level VSI per volt of DC link [-].

    ``pwm`` (sine-triangle, modulation index ≤ 1): 1/2.  ``sinusoidal`` (the ideal average
    output; what space-vector or third-harmonic modulation reaches): 1/√3, the circle
    inscribed in the hexagon of the active vectors.
    """
    if modulation == "pwm":
        return 0.5
    if modulation == "sinusoidal":
        return 1.0 / _SQRT3
    raise ValueError(f"modulation = {modulation!r}: must be one of {MODULATIONS}")


def linear_limit_amplitude(v_dc, modulation):
    """Largest undistorted sinusoidal output amplitude of a two-level VSI [V] (phase peak):
    v_DC/2 (``pwm``) or v_DC/√3 (``sinusoidal``), `linear_modulation_index` × v_DC."""
    return linear_modulation_index(modulation) * v_dc


# --------------------------------------------------------------------------- sine-triangle PWM


def triangle_carrier(t, f_carrier):
    """Unit triangular carrier in [−1, 1]: −1 (valley) at t = k/f_c, +1 (peak) half-way.

    Parameters
    ----------
    t : float or array
        Time [s].
    f_carrier : float
        Carrier frequency [Hz].
    """
    phase = t * f_carrier - np.floor(t * f_carrier)
    return 1.0 - 4.0 * np.abs(phase - 0.5)


def carrier_states(u_ref_ab, v_dc, t, f_carrier):
    """Sine-triangle PWM switching states at time ``t`` (natural sampling).

    Phase x is on the + rail when its reference ``v_x*`` (inverse Clarke of ``u_ref_ab``,
    no zero sequence) exceeds the carrier ``v_DC/2 · c(t)`` (`triangle_carrier`); one
    carrier common to all phases and inverters.

    Parameters
    ----------
    u_ref_ab : (n, 2) array
        Reference voltage space vector [V].
    v_dc : (n,) array or float
        DC-link voltage [V].
    t : float
        Time [s].
    f_carrier : float
        Carrier frequency [Hz].

    Returns
    -------
    (n, 3) int64 array
        (S_a, S_b, S_c).
    """
    # self-contained (no calls to other Python functions) so that numba.njit compiles it
    phase = t * f_carrier - np.floor(t * f_carrier)
    c = 1.0 - 4.0 * np.abs(phase - 0.5)
    u_a = u_ref_ab[:, 0]
    u_b = u_ref_ab[:, 1]
    out = np.empty((u_ref_ab.shape[0], 3), dtype=np.int64)
    # inverse Clarke of the reference against the carrier scaled to ±v_DC/2
    out[:, 0] = np.where(2.0 * u_a > v_dc * c, 1, 0)
    out[:, 1] = np.where(2.0 * (-0.5 * u_a + 0.5 * _SQRT3 * u_b) > v_dc * c, 1, 0)
    out[:, 2] = np.where(2.0 * (-0.5 * u_a - 0.5 * _SQRT3 * u_b) > v_dc * c, 1, 0)
    return out


@_jitable
def _duty_cycles(u_ref_ab, v_dc):
    """(n, 3) duty cycles d_x = 1/2 + v_x*/v_DC of the three phases (inverse Clarke),
    clipped to [0, 1] (over-modulation)."""
    u_a = u_ref_ab[:, 0]
    u_b = u_ref_ab[:, 1]
    d = np.empty((u_ref_ab.shape[0], 3))
    d[:, 0] = np.minimum(np.maximum(0.5 + u_a / v_dc, 0.0), 1.0)
    d[:, 1] = np.minimum(np.maximum(0.5 + (-0.5 * u_a + 0.5 * _SQRT3 * u_b) / v_dc, 0.0), 1.0)
    d[:, 2] = np.minimum(np.maximum(0.5 + (-0.5 * u_a - 0.5 * _SQRT3 * u_b) / v_dc, 0.0), 1.0)
    return d


def pwm_average_ab(u_ref_ab, v_dc):
    """Carrier-period average output of sine-triangle PWM for a held reference [V].

    The pole voltage of phase x averages to ``v_DC (d_x − 1/2)``, ``d_x`` the duty cycle
    (`pwm_segments`); in the linear range (|v_x*| ≤ v_DC/2) this is the reference itself,
    beyond it the phase saturates at ±v_DC/2.

    Parameters
    ----------
    u_ref_ab : (n, 2) array
        Reference [V].
    v_dc : (n,) array or float
        DC-link voltage [V].

    Returns
    -------
    (n, 2) array
        Average u_s_ab [V].
    """
    d = _duty_cycles(u_ref_ab, v_dc)
    # pole voltages v_DC (d_x − 1/2) through the Clarke transform (common mode drops out)
    out = np.empty((u_ref_ab.shape[0], 2))
    out[:, 0] = v_dc * (2.0 * d[:, 0] - d[:, 1] - d[:, 2]) / 3.0
    out[:, 1] = v_dc * (d[:, 1] - d[:, 2]) / _SQRT3
    return out


def pwm_segments(u_ref_ab, v_dc, T_carrier):
    """Exact switching intervals of one carrier period of regular-sampled sine-triangle PWM.

    The reference is held over the period ``[0, T_c)`` that starts at a carrier valley
    (`triangle_carrier`).  Phase x is on while ``c(τ) < 2 v_x*/v_DC``, i.e. for
    ``τ < d_x T_c/2`` and ``τ > T_c − d_x T_c/2``: pulses centred on the valleys.  The
    period splits at the sorted edges ``e_1 ≤ e_2 ≤ e_3`` (``e = d T_c/2``) into seven
    symmetric intervals ``[0, e_1), [e_1, e_2), [e_2, e_3), [e_3, T_c − e_3), …`` of constant
    switching state (zero-length intervals are returned with length 0).

    Parameters
    ----------
    u_ref_ab : (n, 2) array
        Reference [V], held over the period.
    v_dc : (n,) array or float
        DC-link voltage [V].
    T_carrier : float
        Carrier period 1/f_c [s].

    Returns
    -------
    durations : (n, 7) array
        Interval lengths [s] (sum T_c).
    u_s_ab : (n, 7, 2) array
        Voltage of each interval [V] (`state_voltage_ab` of its state).
    """
    n = u_ref_ab.shape[0]
    d = _duty_cycles(u_ref_ab, v_dc)
    e = 0.5 * T_carrier * d
    e_lo = np.minimum(np.minimum(e[:, 0], e[:, 1]), e[:, 2])
    e_hi = np.maximum(np.maximum(e[:, 0], e[:, 1]), e[:, 2])
    e_mid = e[:, 0] + e[:, 1] + e[:, 2] - e_lo - e_hi
    # interval ends in the first half and their mirror images in the second
    ends = np.empty((n, 8))
    ends[:, 0] = 0.0
    ends[:, 1] = e_lo
    ends[:, 2] = e_mid
    ends[:, 3] = e_hi
    ends[:, 4] = T_carrier - e_hi
    ends[:, 5] = T_carrier - e_mid
    ends[:, 6] = T_carrier - e_lo
    ends[:, 7] = T_carrier
    durations = ends[:, 1:] - ends[:, :-1]
    u_s_ab = np.zeros((n, 7, 2))
    for k in range(7):  # the seven intervals of the period (not a loop over machines)
        tau_mid = 0.5 * (ends[:, k] + ends[:, k + 1])
        # distance from the nearest valley (0 or T_c) decides the state of each phase
        tau_valley = np.minimum(tau_mid, T_carrier - tau_mid)
        s_a = np.where(tau_valley < e[:, 0], 1.0, 0.0)
        s_b = np.where(tau_valley < e[:, 1], 1.0, 0.0)
        s_c = np.where(tau_valley < e[:, 2], 1.0, 0.0)
        u_s_ab[:, k, 0] = v_dc * (2.0 * s_a - s_b - s_c) / 3.0
        u_s_ab[:, k, 1] = v_dc * (s_b - s_c) / _SQRT3
    return durations, u_s_ab


# --------------------------------------------------------------------------- machines and inverters


def inverter_map(n_machines: int, shared: bool) -> np.ndarray:
    """``inverter_of_machine``: ``zeros`` (one inverter feeds all) or ``arange`` (one each).

    Returns
    -------
    (n_machines,) int64 array
    """
    if int(n_machines) < 1:
        raise ValueError(f"n_machines = {n_machines!r}: must be >= 1")
    if shared:
        return np.zeros(int(n_machines), dtype=np.int64)
    return np.arange(int(n_machines), dtype=np.int64)


def machine_voltages_ab(u_inv_ab, inverter_of_machine):
    """Stator voltage of each machine from the output of its inverter [V].

    Parameters
    ----------
    u_inv_ab : (n_inverters, 2) array
    inverter_of_machine : (n_machines,) int array

    Returns
    -------
    (n_machines, 2) array
    """
    n = inverter_of_machine.shape[0]
    out = np.empty((n, 2))
    out[:, 0] = u_inv_ab[:, 0][inverter_of_machine]
    out[:, 1] = u_inv_ab[:, 1][inverter_of_machine]
    return out


def inverter_currents_ab(i_s_ab, inverter_of_machine, n_inverters):
    """Output current of each inverter, the sum over the machines it feeds [A].

    Parameters
    ----------
    i_s_ab : (n_machines, 2) array
    inverter_of_machine : (n_machines,) int array
    n_inverters : int

    Returns
    -------
    (n_inverters, 2) array
    """
    out = np.empty((n_inverters, 2))
    out[:, 0] = np.bincount(inverter_of_machine, weights=i_s_ab[:, 0], minlength=n_inverters)
    out[:, 1] = np.bincount(inverter_of_machine, weights=i_s_ab[:, 1], minlength=n_inverters)
    return out


@_jitable
def electrical_power(u_s_ab, i_s_ab):
    """Instantaneous three-phase power ``3/2 (u_α i_α + u_β i_β)`` [W] (amplitude-invariant).

    For a lossless inverter this is also the DC-link power v_DC i_DC; positive: motoring
    (the run's consumed and regenerated energy, `salacia.triton`).
    """
    return 1.5 * (u_s_ab[:, 0] * i_s_ab[:, 0] + u_s_ab[:, 1] * i_s_ab[:, 1])

