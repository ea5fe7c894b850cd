"""Exact extremes of a run: running peaks and event counts at every accepted step (docs/user-guide/outputs.md).

The peaks that ``summary.json`` reports (seabed, chord, pinion and leg-moment loads,
machine torque and current) and its counts (seabed impacts, pinion contact losses) are
taken here at every accepted integration step of the mechanics and at every controller
sample of the electrics, inside the compiled loop, each with the time it occurred.  The
output samples (``[output] rate``) only serve the figures: the rack–pinion modes at
250–360 Hz and the DTC switching at 25 kHz pass between them, so sampled maxima are
lower bounds and sampled counts depend on aliasing.

State of the tracker (`Extremes`, arrays updated in place by the compiled kernels):

* ``peak`` (n_legs, N_PEAK) and ``peak_t`` its times [s], slots ``PEAK_*`` below;
* ``count`` (n_legs, N_COUNT): ``COUNT_IMPACTS`` (separate seabed contact episodes: the
  tip below the mudline), ``COUNT_CONTACT_LOSSES`` (a pinion leaving its contact flank,
  summed over pinions), ``COUNT_IN_CONTACT`` (1 while the spudcan penetrates),
  ``COUNT_BEARING`` (separate bearing episodes: the soil pushes, V > 0) and
  ``COUNT_BEARING_STATE`` (1 while it does).  The two episode counts differ where the tip
  stays below the mudline without bearing: the `yield_surface` spudcan hanging in its
  crater between waves (docs/seabed-yield-surface.md), `virgin`'s while it moves up;
* ``event_t`` (n_legs, N_EVENT): start of the first and of the latest contact episode
  and of the latest bearing episode [s];
* ``contact_state`` (n_legs, n_p) the pinions' contact state at the last step;
* ``machine_peak`` (N_MACHINE_PEAK,) and ``machine_peak_t`` over all machines (and the
  shared DC bus's voltage, `track_dc_link`);
* ``work`` (n_legs, N_WORK): the drivetrain's mechanical losses [J], the gearbox tooth
  friction (`jacking.gear_friction_torque`) and the machines' shaft loss torque
  (`machine.shaft_loss_torque`), their power integrated by the trapezoid over the accepted
  steps; ``work_prev`` (n_legs, 3) the last step's time and the two powers (time NaN
  before the first step).

Chord forces come from the leg coordinates by one precomputed matrix per leg
(`LegMonitor`: N = A x, the small-displacement axial force of eq. 2.7 row 1 of every
chord element, `leg.axial_force_kernel` applied to the basis); the rest from the same
sub-model kernels as the right-hand side (`plant.leg_interface_forces`,
`plant.spudcan_reaction`, `jacking.leg_moment_kernel`).  SI units.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba as nb
import numpy as np

from salacia.jackhouse import contacts as jacking
from salacia.leg import truss as leg
from salacia.drives import machine
# the right-hand side's compiled copies of the loss and rack-slope kernels (the same terms)
from salacia.plant import gear_friction_nb, rack_slope_nb, shaft_loss_nb
from salacia.plant import leg_interface_forces, observed_leg_state, spudcan_reaction

__all__ = ["Extremes", "LegMonitor", "leg_monitor", "new_extremes", "track_step", "track_machines",
           "summary_values", "PEAK_PENETRATION", "PEAK_SEABED_VERTICAL", "PEAK_SEABED_HORIZONTAL",
           "PEAK_SEABED_MOMENT", "PEAK_CHORD_TENSION", "PEAK_CHORD_COMPRESSION", "PEAK_PINION_FORCE",
           "PEAK_LEG_MOMENT_ROLL", "PEAK_LEG_MOMENT_PITCH", "PEAK_IMPACT_VELOCITY", "COUNT_IMPACTS", "COUNT_CONTACT_LOSSES",
           "COUNT_IN_CONTACT", "COUNT_BEARING", "COUNT_BEARING_STATE", "EVENT_FIRST_IMPACT",
           "EVENT_LAST_IMPACT", "EVENT_LAST_BEARING", "MACHINE_TORQUE", "MACHINE_CURRENT",
           "MACHINE_DC_VOLTAGE", "WORK_GEAR_FRICTION", "WORK_SHAFT_LOSS", "track_dc_link"]

_leg_moments_nb = nb.njit(cache=True)(jacking.leg_moment_kernel)

# per-leg peaks (n_legs, N_PEAK)
PEAK_PENETRATION = 0        # spudcan tip below the seabed [m]
PEAK_SEABED_VERTICAL = 1    # vertical seabed reaction, up [N]
PEAK_SEABED_HORIZONTAL = 2  # |horizontal seabed reaction| [N]
PEAK_SEABED_MOMENT = 3      # |seabed moment| [N m]
PEAK_CHORD_TENSION = 4      # largest chord element axial force (tension +) [N]
PEAK_CHORD_COMPRESSION = 5  # largest chord element compression (as a positive number) [N]
PEAK_PINION_FORCE = 6       # largest |pinion force on the rack| [N]
PEAK_LEG_MOMENT_ROLL = 7    # |leg moment about x| carried by the jack house (jacking + guides) [N m]
PEAK_LEG_MOMENT_PITCH = 8   # |leg moment about y| [N m]
PEAK_IMPACT_VELOCITY = 9    # spudcan's downward speed at the first step of a contact episode [m/s]
N_PEAK = 10
# per-leg counts (n_legs, N_COUNT)
COUNT_IMPACTS = 0           # seabed contact episodes started
COUNT_CONTACT_LOSSES = 1    # pinion contact losses, all pinions
COUNT_IN_CONTACT = 2        # 1 while in seabed contact (state)
COUNT_BEARING = 3           # bearing episodes started (vertical seabed reaction V > 0)
COUNT_BEARING_STATE = 4     # 1 while the seabed bears (state)
N_COUNT = 5
# per-leg event times (n_legs, N_EVENT) [s], NaN before the event
EVENT_FIRST_IMPACT = 0
EVENT_LAST_IMPACT = 1
EVENT_LAST_BEARING = 2
N_EVENT = 3
# machine peaks, all machines (N_MACHINE_PEAK,)
MACHINE_TORQUE = 0          # |electromagnetic torque| [N m]
MACHINE_CURRENT = 1         # stator current space-vector amplitude (phase peak) [A]
MACHINE_DC_VOLTAGE = 2      # the shared DC bus's voltage [V] (`salacia.drives.dclink`)
N_MACHINE_PEAK = 3
# per-leg mechanical losses (n_legs, N_WORK) [J]
WORK_GEAR_FRICTION = 0
WORK_SHAFT_LOSS = 1
N_WORK = 2
#: ``contact_state`` before the first step (pinion states are −1, 0, +1)
_STATE_UNKNOWN = 2

Extremes = namedtuple("Extremes", ["peak", "peak_t", "count", "event_t", "contact_state", "machine_peak",
                                   "machine_peak_t", "work", "work_prev"])
Extremes.__doc__ = "The tracker's arrays (module docstring), updated in place."

LegMonitor = namedtuple("LegMonitor", ["A_chord", "pinion_xy", "guide_dz"])
LegMonitor.__doc__ = """What the tracker needs of one leg beyond its `plant.LegArrays`: ``A_chord``
(n_chord_elements, n_x) chord axial force per leg coordinate [N]; the moment arms of
`jacking.leg_moment_kernel` (``pinion_xy`` (n_p, 2), ``guide_dz`` (n_gp,)) [m]."""


def leg_monitor(leg_model, basis) -> LegMonitor:
    """`LegMonitor` of one leg (`geometrybuilder.LegInstance`) in its `plant.LegBasis`."""
    g = leg_model.geometry
    chord = np.flatnonzero(g.element_type == leg.CHORD)
    el = g.elements[chord]
    ea = leg_model.ea_element[chord]
    T = basis.T
    # N is linear in q = T x: its matrix column by column (leg.axial_force_kernel, eq. 2.7)
    A = np.column_stack([leg.axial_force_kernel(T[:, j], g.nodes, el, ea) for j in range(T.shape[1])])
    pinion_xy, guide_dz = jacking.moment_arms(leg_model.house)
    return LegMonitor(A_chord=np.ascontiguousarray(A), pinion_xy=pinion_xy, guide_dz=guide_dz)


def new_extremes(n_legs: int, n_pinions: int) -> Extremes:
    """A tracker before the first step: peaks −inf (none yet), counts 0, no events."""
    return Extremes(peak=np.full((n_legs, N_PEAK), -np.inf), peak_t=np.full((n_legs, N_PEAK), np.nan),
                    count=np.zeros((n_legs, N_COUNT), dtype=np.int64),
                    event_t=np.full((n_legs, N_EVENT), np.nan),
                    contact_state=np.full((n_legs, n_pinions), _STATE_UNKNOWN, dtype=np.int64),
                    machine_peak=np.full(N_MACHINE_PEAK, -np.inf), machine_peak_t=np.full(N_MACHINE_PEAK, np.nan),
                    work=np.zeros((n_legs, N_WORK)), work_prev=np.full((n_legs, 3), np.nan))


@nb.njit(cache=True)
def _raise(ext, k, slot, value, t):
    if value > ext.peak[k, slot]:
        ext.peak[k, slot] = value
        ext.peak_t[k, slot] = t


@nb.njit(cache=True)
def track_step(t, y, history, P, monitors, ext):
    """Update the leg peaks and counts at an accepted state ``y`` (mechanical part is enough)
    at time ``t`` [s] with the seabed ``history`` (n_legs, 6) and the plant ``P``."""
    o = P.offset
    hq = y[o.hull_q:o.hull_q + 6]
    hv = y[o.hull_v:o.hull_v + 6]
    for k in range(len(P.legs)):
        lg = P.legs[k]
        mon = monitors[k]
        x = y[o.leg_x + lg.x0:o.leg_x + lg.x0 + lg.n_x]
        xd = y[o.leg_v + lg.x0:o.leg_v + lg.x0 + lg.n_x]
        p0, n_p = lg.p0, lg.n_p
        q, v = observed_leg_state(x, xd, lg)
        th_p = y[o.pinion_angle + p0:o.pinion_angle + p0 + n_p]
        om_p = y[o.pinion_speed + p0:o.pinion_speed + p0 + n_p]
        _, _, F_rack, F_guide, cs = leg_interface_forces(q.reshape((lg.n_nodes, 6)), v.reshape((lg.n_nodes, 6)),
                                                         hq, hv, th_p, om_p, lg.interface)
        F_sb, M_sb, pen = spudcan_reaction(q, v, history[k], lg)
        # seabed: penetration, reactions, contact episodes
        _raise(ext, k, PEAK_PENETRATION, pen, t)
        touching = pen > 0.0
        if touching and ext.count[k, COUNT_IN_CONTACT] == 0:
            # impact velocity: the spudcan node's -dz/dt (the seabed is fixed) at the
            # episode's first accepted step, at most one step after the contact began
            _raise(ext, k, PEAK_IMPACT_VELOCITY, -v[lg.spud6 + 2], t)
            ext.count[k, COUNT_IMPACTS] += 1
            if ext.count[k, COUNT_IMPACTS] == 1:
                ext.event_t[k, EVENT_FIRST_IMPACT] = t
            ext.event_t[k, EVENT_LAST_IMPACT] = t
        ext.count[k, COUNT_IN_CONTACT] = 1 if touching else 0
        bearing = touching and F_sb[2] > 0.0
        if bearing and ext.count[k, COUNT_BEARING_STATE] == 0:
            ext.count[k, COUNT_BEARING] += 1
            ext.event_t[k, EVENT_LAST_BEARING] = t
        ext.count[k, COUNT_BEARING_STATE] = 1 if bearing else 0
        if touching:
            _raise(ext, k, PEAK_SEABED_VERTICAL, F_sb[2], t)
            _raise(ext, k, PEAK_SEABED_HORIZONTAL, math.hypot(F_sb[0], F_sb[1]), t)
            _raise(ext, k, PEAK_SEABED_MOMENT, math.hypot(M_sb[0], M_sb[1]), t)
        # chords, pinions, leg moment at the jack house
        n_chord = mon.A_chord @ x
        _raise(ext, k, PEAK_CHORD_TENSION, np.max(n_chord), t)
        _raise(ext, k, PEAK_CHORD_COMPRESSION, -np.min(n_chord), t)
        _raise(ext, k, PEAK_PINION_FORCE, np.max(np.abs(F_rack)), t)
        m_j, m_g = _leg_moments_nb(F_rack, F_guide.reshape((-1, 2)), mon.pinion_xy, mon.guide_dz)
        _raise(ext, k, PEAK_LEG_MOMENT_ROLL, abs(m_j[0] + m_g[0]), t)
        _raise(ext, k, PEAK_LEG_MOMENT_PITCH, abs(m_j[1] + m_g[1]), t)
        # mechanical losses: tooth friction on the pinions, the shaft loss torque on the rotors
        # (the right-hand side's `plant._leg_rhs` terms), trapezoid since the last step
        p_gear = 0.0
        if lg.eta_gear < 1.0:  # a lossless gearbox (the default) has no friction to book
            slope = rack_slope_nb(q.reshape((lg.n_nodes, 6)), th_p, lg.interface)
            tau_fric = gear_friction_nb(lg.r_pinion * (1.0 + slope) * F_rack, om_p, lg.eta_gear,
                                         jacking.GEAR_FRICTION_SMOOTHING_SPEED)
            p_gear = -np.sum(tau_fric * om_p)
        om_r = y[o.rotor_speed + p0:o.rotor_speed + p0 + n_p]
        tau_loss = shaft_loss_nb(om_r, lg.tau_loss, machine.LOSS_SMOOTHING_SPEED)
        p_shaft = -np.sum(tau_loss * om_r)
        t_prev = ext.work_prev[k, 0]
        if t_prev == t_prev and t > t_prev:  # not NaN: a step since the last one
            ext.work[k, WORK_GEAR_FRICTION] += 0.5 * (t - t_prev) * (ext.work_prev[k, 1] + p_gear)
            ext.work[k, WORK_SHAFT_LOSS] += 0.5 * (t - t_prev) * (ext.work_prev[k, 2] + p_shaft)
        ext.work_prev[k, 0] = t
        ext.work_prev[k, 1] = p_gear
        ext.work_prev[k, 2] = p_shaft
        # contact losses: in contact before, not in the same contact now
        # (`jacking.count_contact_transitions`; the first step only records the state)
        for i in range(n_p):
            before = ext.contact_state[k, i]
            if before != _STATE_UNKNOWN and before != 0 and cs[i] != before:
                ext.count[k, COUNT_CONTACT_LOSSES] += 1
            ext.contact_state[k, i] = cs[i]


@nb.njit(cache=True)
def track_machines(t, i_s_ab, tau, ext):
    """Update the machine peaks at a controller sample ``t`` [s]: stator currents
    ``i_s_ab`` (n, 2) [A] and torques ``tau`` (n,) [N m]."""
    tau_max, i2_max = 0.0, 0.0
    for k in range(tau.shape[0]):  # one pass, no temporaries (it runs at every sample)
        tau_max = max(tau_max, abs(tau[k]))
        i2_max = max(i2_max, i_s_ab[k, 0] ** 2 + i_s_ab[k, 1] ** 2)
    if tau_max > ext.machine_peak[MACHINE_TORQUE]:
        ext.machine_peak[MACHINE_TORQUE] = tau_max
        ext.machine_peak_t[MACHINE_TORQUE] = t
    i_max = math.sqrt(i2_max)
    if i_max > ext.machine_peak[MACHINE_CURRENT]:
        ext.machine_peak[MACHINE_CURRENT] = i_max
        ext.machine_peak_t[MACHINE_CURRENT] = t


@nb.njit(cache=True)
def track_dc_link(t, v_dc, ext):
    """Update the shared DC bus's peak voltage ``v_dc`` [V] at a controller sample ``t`` [s]."""
    if v_dc > ext.machine_peak[MACHINE_DC_VOLTAGE]:
        ext.machine_peak[MACHINE_DC_VOLTAGE] = v_dc
        ext.machine_peak_t[MACHINE_DC_VOLTAGE] = t


def _value(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def summary_values(ext: Extremes, k: int = 0, p_cr: float = math.inf, complete: bool = True,
                   tau_breakdown: float | None = None) -> dict:
    """``summary.json`` entries of leg ``k`` and the machines from the tracker, each peak
    with its time (``<key>`` and ``<key>_at_s``); None where a quantity did not occur."""
    out = {}
    impacts = int(ext.count[k, COUNT_IMPACTS])

    def peak(key, slot, only_in_contact=False):
        value = _value(ext.peak[k, slot]) if (impacts or not only_in_contact) else None
        out[key] = value
        out[f"{key}_at_s"] = _value(ext.peak_t[k, slot]) if value is not None else None

    out["first_impact_time_s"] = _value(ext.event_t[k, EVENT_FIRST_IMPACT]) if impacts else None
    out["impact_count"] = impacts
    in_contact = bool(ext.count[k, COUNT_IN_CONTACT])
    out["settlement_time_s"] = (_value(ext.event_t[k, EVENT_LAST_IMPACT]) if impacts and in_contact and complete
                                else None)
    bearings = int(ext.count[k, COUNT_BEARING])
    out["bearing_episode_count"] = bearings
    out["last_bearing_start_s"] = _value(ext.event_t[k, EVENT_LAST_BEARING]) if bearings else None
    peak("max_penetration_m", PEAK_PENETRATION)
    if out["max_penetration_m"] is not None:
        out["max_penetration_m"] = max(out["max_penetration_m"], 0.0)
    peak("peak_seabed_vertical_N", PEAK_SEABED_VERTICAL, True)
    peak("peak_seabed_horizontal_N", PEAK_SEABED_HORIZONTAL, True)
    peak("peak_seabed_moment_Nm", PEAK_SEABED_MOMENT, True)
    peak("peak_impact_velocity_m_s", PEAK_IMPACT_VELOCITY, True)
    peak("peak_chord_tension_N", PEAK_CHORD_TENSION)
    peak("peak_chord_compression_N", PEAK_CHORD_COMPRESSION)
    for key in ("peak_chord_tension_N", "peak_chord_compression_N"):
        if out[key] is not None and out[key] <= 0.0:
            out[key] = out[f"{key}_at_s"] = None
    comp = out["peak_chord_compression_N"]
    out["q2_max"] = comp / p_cr if comp is not None else 0.0
    peak("peak_pinion_force_N", PEAK_PINION_FORCE)
    out["pinion_contact_losses"] = int(ext.count[k, COUNT_CONTACT_LOSSES])
    peak("peak_leg_moment_roll_Nm", PEAK_LEG_MOMENT_ROLL)
    peak("peak_leg_moment_pitch_Nm", PEAK_LEG_MOMENT_PITCH)
    tau = _value(ext.machine_peak[MACHINE_TORQUE])
    out["peak_machine_torque_Nm"] = tau
    out["peak_machine_torque_Nm_at_s"] = _value(ext.machine_peak_t[MACHINE_TORQUE]) if tau is not None else None
    if tau is not None and tau_breakdown:
        out["peak_torque_over_breakdown"] = tau / tau_breakdown
    i_max = _value(ext.machine_peak[MACHINE_CURRENT])
    out["peak_stator_current_A"] = i_max
    out["peak_stator_current_A_at_s"] = _value(ext.machine_peak_t[MACHINE_CURRENT]) if i_max is not None else None
    v_max = _value(ext.machine_peak[MACHINE_DC_VOLTAGE])
    out["peak_dc_link_voltage_V"] = v_max
    out["peak_dc_link_voltage_V_at_s"] = _value(ext.machine_peak_t[MACHINE_DC_VOLTAGE]) if v_max is not None else None
    return out
