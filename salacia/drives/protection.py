"""Drive protection and the jack-house check, at every controller sample and accepted
step.

Real jacking drives trip on overcurrent, overspeed and overtorque; a leg that runs off
the end of its rack stops.  The thresholds are checked where the exact extremes are
tracked (`salacia.extremes`), inside the integrator's loops:

* overcurrent and overtorque at every controller sample, on every machine of every leg
  (`trip_at_sample`, in `salacia.triton._window_electrics`; in the ``rk45`` driver at
  every accepted step): the run stops at that sample, which is the last one in results.nc;
* overspeed and the jack house (a pinion or guide contact beyond the chords' end nodes,
  `salacia.jackhouse.contacts.check_jack_house`: the rack end is reached) at every accepted step of
  the mechanics (`trip_at_step`, in `salacia.triton.advance_mechanics`): the trip time is
  that step's; the run stops at the end of the mechanical window the step is in (at
  most ``triton.FAST_WINDOW`` = 2 ms later; ``rk45``: the end of the controller sample),
  and that instant is the last sample in results.nc.

The first exceedance is kept in a record (`new_trip_record`, `TRIP_KINDS`) that
`trip_from_record` turns into a `Trip`; `salacia.triton.Simulation.run` raises
`salacia.triton.DriveTrip` with it and the run stops with ``complete: false`` and the
trip (which machine, what, when) in summary.json.  `check_output`, the same checks on
one output sample (a pure function of the outputs), runs at every output sample too.

Thresholds (``[protection]``, ratios of the machine's data sheet, `ProtectionLimits`).
They are engineering defaults of the kind drive data sheets give (a trip level per
quantity, as a multiple of the motor's rating); no clause of a standard was checked for
them in this repository.  They are set from the machine's own limits and from the exact
peaks (every controller sample, `salacia.extremes`) of the shipped control laws in the
default case, 300 s, measured with the controllers' current limit (``[control]
currentLimitRatio`` = 2): DTC 25 kHz 234 A, 164 rad/s, 0.62 × breakdown; V/Hz closed loop
2 kHz 438 A (at 1.38 s, its start), 0.93 × breakdown; V/Hz open loop (no current
feedback) 421 A (0.68 s), 0.85 ×.  The runs the issue found nonsensical (DTC at 100 Hz:
2 700 A, 13.7 × breakdown; at 1 Hz: 6 700 A, 51 ×, −46 000 rad/s) are far beyond every trip.

* overcurrent: |i_s| (the amplitude-invariant space vector = the phase current peak)
  above ``overcurrentRatio`` × √2 I_n (default 5: 693 A for the 98 A rms machine),
  between the machine's current at breakdown slip (518 A peak at rated voltage and
  frequency, `salacia.drives.machine.steady_state`) and at locked rotor (765 A).  An inverter
  sized for the motor would usually trip lower, at its own short-time current rating;
  2.5 × (346 A) was the first choice, but the V/Hz starts run to 421-438 A (3.0-3.2 ×
  the rated peak), so 2.5 × would stop every V/Hz run after a second.  Margin over the
  largest shipped peak: 1.58.
* overspeed: |ω_r| above ``overspeedRatio`` × the synchronous speed 4π f_n/p (default
  1.5: 236 rad/s = 2250 rpm for the 4-pole 50 Hz machine).  The jacking drive runs
  below synchronous speed without field weakening (setpoint 93 rad/s; the default case
  peaks at 164 rad/s in its backlash traversals), so 1.5 × is reached only by a run gone
  wrong.
* overtorque: |τ_e| above ``overtorqueRatio`` × the breakdown torque at rated voltage
  and frequency (`salacia.drives.machine.breakdown`, 1002 N m; default 1.2: 1202 N m).  No
  steady operating point exceeds the breakdown torque; the closed-loop V/Hz start comes
  closest (0.93 ×, margin 1.3), DTC's torque limit is 2 × rated = 0.71 × breakdown.
  (Before the current limit, the closed-loop V/Hz start reached 1.145 × in a transient.)
* DC overvoltage (``dcOvervoltage``, default 800 V): the shared DC bus above it at a
  controller sample (`trip_at_bus`; with ``[inverter] dcLink = chopper`` the bus rises
  while the machines regenerate, and an undersized brake chopper lets it run away).  The
  level is of the kind 400 V drives use (their DC overvoltage trip is at 800–850 V, above
  a chopper threshold of 650–780 V); the ideal link never trips it.
* jack house (``jackHouseCheck``): a pinion or guide contact beyond the chords' end
  nodes (`salacia.jackhouse.contacts.check_jack_house`): the rack end is reached, the leg has run
  out of the jack house (the right-hand side clamps such contacts and would go on).
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from salacia.jackhouse import contacts as jacking
from salacia.drives import machine

__all__ = ["ProtectionLimits", "Trip", "limits_from_config", "check_output", "describe_sample",
           "machine_label", "TripArgs", "trip_args", "new_trip_record", "trip_at_sample", "trip_at_step",
           "trip_from_record", "trip_at_bus", "TRIP_KINDS"]

#: kinds of a trip record, by code (``record[REC_KIND]``; −1 while nothing tripped)
TRIP_KINDS = ("overcurrent", "overtorque", "overspeed", "jack_house", "dc_overvoltage")
_OVERCURRENT, _OVERTORQUE, _OVERSPEED, _JACK_HOUSE, _DC_OVERVOLTAGE = range(5)
#: slots of a trip record: kind, time [s], machine (or leg), value (SI), contact index
#: within its leg (pinions, then guide points), its material coordinate s [m]
REC_KIND, REC_T, REC_INDEX, REC_VALUE, REC_CONTACT, REC_S = range(6)


@dataclass(frozen=True)
class Trip:
    """One trip: what (``kind``: overcurrent | overspeed | overtorque | jack_house |
    dc_overvoltage), when, which machine (None for the jack house and the DC bus), the value and the limit (SI units), and the
    one-line ``message``."""

    kind: str
    t: float
    machine: int | None
    value: float
    limit: float
    unit: str
    message: str

    def as_dict(self) -> dict:
        return {"kind": self.kind, "t_s": self.t, "machine": self.machine, "value": self.value,
                "limit": self.limit, "unit": self.unit, "message": self.message}

    def __str__(self) -> str:
        return self.message


@dataclass(frozen=True, eq=False)
class ProtectionLimits:
    """Trip thresholds in SI units and what the jack-house check needs.

    ``current_peak`` [A], ``speed`` [rad/s], ``torque`` [N m], ``dc_voltage`` [V] (the DC
    bus's overvoltage); ``*_text`` say how each
    was derived (for the messages); ``n_levels`` labels the machines;
    ``jack_houses``: per leg ``(pinion-angle slice of the state, JackHouse,
    JackingParameters, chord_node_z)``, empty when the check is off.
    """

    current_peak: float
    speed: float
    torque: float
    current_text: str
    speed_text: str
    torque_text: str
    n_levels: int
    dc_voltage: float = math.inf
    jack_houses: tuple = field(default=(), repr=False)


def limits_from_config(cfg, model, layout) -> ProtectionLimits:
    """`ProtectionLimits` of a run: ``[protection]`` ratios of ``[machine]`` (rated current,
    frequency, poles) and of the breakdown torque of ``model.machine``; the jack houses
    of ``model.legs`` with their pinion-angle slices of ``layout`` (`plant.StateLayout`)."""
    pc, mc = cfg.protection, cfg.machine
    i_peak = math.sqrt(2.0) * mc.rated_current
    w_sync = 4.0 * math.pi * mc.rated_frequency / mc.poles
    _, tau_max = machine.breakdown(model.machine, mc.rated_voltage, mc.rated_frequency)
    houses = ()
    if pc.jack_house_check:
        houses = tuple((layout.leg_blocks(k)["pinion_angle"], lm.house, lm.jacking_params, lm.chord_node_z)
                       for k, lm in enumerate(model.legs))
    return ProtectionLimits(
        current_peak=pc.overcurrent_ratio * i_peak, speed=pc.overspeed_ratio * w_sync,
        torque=pc.overtorque_ratio * tau_max,
        current_text=f"{pc.overcurrent_ratio:g} × rated peak √2·{mc.rated_current:g} A",
        speed_text=f"{pc.overspeed_ratio:g} × synchronous {w_sync:.4g} rad/s",
        torque_text=f"{pc.overtorque_ratio:g} × breakdown {tau_max:.4g} N m",
        n_levels=int(model.jacking_params.n_levels), jack_houses=houses, dc_voltage=float(pc.dc_overvoltage))


def machine_label(m: int, n_levels: int) -> str:
    """``machine m (chord A, level l, side s)`` of the flattened index m (docs/architecture.md)."""
    chord, rest = divmod(int(m), 2 * n_levels)
    level, side = divmod(rest, 2)
    return f"machine {m} (chord {'ABC'[chord % 3]}, level {level}, side {side})"


def _worst(values: np.ndarray, limit: float):
    """Index and value of the largest ``values`` if above ``limit``, else None."""
    if values.size == 0:
        return None
    k = int(np.argmax(values))
    v = float(values[k])
    return (k, v) if v > limit else None


def check_output(t: float, out: dict, limits: ProtectionLimits) -> Trip | None:
    """The trip of one output sample, or None.

    ``out``: the sample's outputs (``stator_current_ab`` (n_p, 2) A, ``rotor_speed``
    (n_p,) rad/s, ``machine_torque`` (n_p,) N m, and ``_state`` for the jack-house check).
    Checked in the order overcurrent, overtorque, overspeed, jack house; the first that
    trips is returned (its machine the worst one).  Non-finite values do not trip here:
    the integrator stops on a non-finite state with its own diagnosis.
    """
    checks = (
        ("overcurrent", np.hypot(*np.asarray(out["stator_current_ab"], dtype=float).reshape(-1, 2).T),
         limits.current_peak, "A", "stator current peak", limits.current_text),
        ("overtorque", np.abs(np.asarray(out["machine_torque"], dtype=float)).ravel(),
         limits.torque, "N m", "electromagnetic torque", limits.torque_text),
        ("overspeed", np.abs(np.asarray(out["rotor_speed"], dtype=float)).ravel(),
         limits.speed, "rad/s", "rotor speed", limits.speed_text),
    )
    for kind, values, limit, unit, what, text in checks:
        hit = _worst(np.where(np.isfinite(values), values, 0.0), limit)
        if hit is not None:
            k, v = hit
            return Trip(kind, float(t), k, v, float(limit), unit,
                        f"{kind} trip at t = {t:.6f} s: {machine_label(k, limits.n_levels)} {what} "
                        f"{v:.4g} {unit} > {limit:.4g} {unit} ({text}, [protection])")
    v_dc = float(out.get("dc_link_voltage", 0.0))
    if v_dc > limits.dc_voltage:
        return _dc_trip(float(t), v_dc, limits.dc_voltage)
    state = out.get("_state")
    if limits.jack_houses and state is not None:
        for leg_k, (sl, house, jp, chord_node_z) in enumerate(limits.jack_houses):
            theta_p = np.asarray(state[sl], dtype=float)
            if not np.all(np.isfinite(theta_p)):
                continue
            try:
                jacking.check_jack_house(theta_p, house, jp, chord_node_z, t=t)
            except jacking.JackHouseError as exc:
                leg_text = f" (leg {leg_k})" if len(limits.jack_houses) > 1 else ""
                s = house.pinion_z0 + jp.r_pinion * theta_p
                lo, hi = float(np.min(chord_node_z[:, 0])), float(np.max(chord_node_z[:, -1]))
                worst = float(np.max(s - hi)) if np.max(s) > hi else float(np.max(lo - s))
                return Trip("jack_house", float(t), None, worst, 0.0, "m",
                            f"jack house{leg_text}: rack end reached — {exc}")
    return None


def _dc_trip(t: float, v_dc: float, limit: float) -> Trip:
    return Trip("dc_overvoltage", t, None, v_dc, float(limit), "V",
                f"dc_overvoltage trip at t = {t:.6f} s: DC bus {v_dc:.4g} V > {limit:.4g} V ([protection] "
                "dcOvervoltage; the brake chopper cannot take the regenerated power: raise [inverter] "
                "chopperPowerRatio)")


def describe_sample(t: float, out: dict, limits: ProtectionLimits) -> str:
    """The sample's worst current, torque and speed as fractions of their trip limits
    (for the diagnosis of a run that diverged between output samples)."""
    parts = []
    for name, key, limit in (("current", "stator_current_ab", limits.current_peak),
                             ("torque", "machine_torque", limits.torque),
                             ("speed", "rotor_speed", limits.speed)):
        a = np.asarray(out[key], dtype=float)
        v = np.hypot(*a.reshape(-1, 2).T) if key == "stator_current_ab" else np.abs(a).ravel()
        if not np.all(np.isfinite(v)):
            parts.append(f"{name} non-finite")
            continue
        k = int(np.argmax(v))
        parts.append(f"{name} {v[k] / limit:.2f} of its trip limit ({machine_label(k, limits.n_levels)})")
    return f"last output sample t = {t:.6f} s: " + ", ".join(parts)


# --------------------------------------------------------------------------- in the compiled loops

TripArgs = namedtuple("TripArgs", ["current_peak", "torque", "speed", "rotor_speed_at", "pinion_angle_at", "n_p",
                                   "contact_z0", "contact_pinion", "contact_leg", "contact_chord", "leg_p0",
                                   "r_pinion", "chord_end_z", "dc_voltage"])
TripArgs.__doc__ = """What `trip_at_sample` and `trip_at_step` need (a numba namedtuple).

``current_peak`` [A], ``torque`` [N m], ``speed`` [rad/s], ``dc_voltage`` [V] the limits; ``rotor_speed_at``,
``pinion_angle_at`` the starts of those state blocks, ``n_p`` the machines of all legs.
The jack house's contacts, every leg's pinions then its guide points (none when the check
is off): ``contact_z0`` (n_c,) material coordinate at θ_p = 0 [m], ``contact_pinion``
(n_c,) its pinion in the state (−1: a guide point, at its leg's mean pinion angle),
``contact_leg``, ``contact_chord`` (n_c,); ``leg_p0`` (n_legs + 1,) first pinion of each
leg; ``r_pinion`` (n_legs,) [m]; ``chord_end_z`` (n_legs, 3, 2) the chords' lowest and
highest node [m]."""


def trip_args(limits: ProtectionLimits, rotor_speed_at: int, pinion_angle_at: int, n_p: int) -> TripArgs:
    """`TripArgs` of ``limits`` for a state whose rotor speeds and pinion angles (all legs'
    ``n_p`` machines) start at ``rotor_speed_at`` and ``pinion_angle_at``."""
    z0, pin, leg_of, chord, p0, r_p, ends = [], [], [], [], [0], [], []
    for k, (sl, house, jp, chord_node_z) in enumerate(limits.jack_houses):
        first = sl.start - pinion_angle_at
        z0 += [house.pinion_z0, house.guide_z0]
        pin += [first + np.arange(house.pinion_z0.size), np.full(house.guide_z0.size, -1)]
        chord += [house.pinion_chord, house.guide_chord]
        leg_of.append(np.full(house.pinion_z0.size + house.guide_z0.size, k))
        p0.append(sl.stop - pinion_angle_at)
        r_p.append(jp.r_pinion)
        cz = np.asarray(chord_node_z, dtype=float)
        ends.append(np.column_stack((cz[:, 0], cz[:, -1])))

    def cat(parts, dtype):
        return np.ascontiguousarray(np.concatenate(parts) if parts else np.zeros(0), dtype=dtype)

    return TripArgs(float(limits.current_peak), float(limits.torque), float(limits.speed), int(rotor_speed_at),
                    int(pinion_angle_at), int(n_p), cat(z0, np.float64), cat(pin, np.int64), cat(leg_of, np.int64),
                    cat(chord, np.int64), np.asarray(p0, dtype=np.int64), np.asarray(r_p, dtype=float),
                    np.ascontiguousarray(np.array(ends, dtype=float).reshape(-1, 3, 2)), float(limits.dc_voltage))


def new_trip_record() -> np.ndarray:
    """An empty trip record (kind −1: nothing tripped); the kernels fill it once."""
    rec = np.full(6, np.nan)
    rec[REC_KIND] = -1.0
    return rec


@nb.njit(cache=True)
def _record(rec, kind, t, index, value, contact=-1.0, s=math.nan):
    rec[REC_KIND], rec[REC_T], rec[REC_INDEX], rec[REC_VALUE] = kind, t, index, value
    rec[REC_CONTACT], rec[REC_S] = contact, s


@nb.njit(cache=True)
def trip_at_sample(t, i_s_ab, tau, args, rec):
    """Overcurrent, then overtorque, at one controller sample ``t`` [s] (compiled): stator
    currents ``i_s_ab`` (n_p, 2) [A], torques ``tau`` (n_p,) [N m] of every machine.
    Records the first exceedance (the worst machine) in ``rec``; True once tripped.
    Non-finite values do not trip (the integrator stops on them with its own diagnosis)."""
    if rec[REC_KIND] >= 0.0:
        return True
    worst, m = args.current_peak, -1
    for k in range(tau.shape[0]):
        a = math.hypot(i_s_ab[k, 0], i_s_ab[k, 1])
        if a > worst:
            worst, m = a, k
    if m >= 0:
        _record(rec, _OVERCURRENT, t, m, worst)
        return True
    worst = args.torque
    for k in range(tau.shape[0]):
        if abs(tau[k]) > worst:
            worst, m = abs(tau[k]), k
    if m >= 0:
        _record(rec, _OVERTORQUE, t, m, worst)
        return True
    return False


@nb.njit(cache=True)
def trip_at_bus(t, v_dc, args, rec):
    """DC overvoltage at one controller sample ``t`` [s] (compiled): the shared bus's
    voltage ``v_dc`` [V] above ``args.dc_voltage``; True once tripped."""
    if rec[REC_KIND] >= 0.0:
        return True
    if v_dc > args.dc_voltage:
        _record(rec, _DC_OVERVOLTAGE, t, -1.0, v_dc)
        return True
    return False


@nb.njit(cache=True)
def trip_at_step(t, y, args, rec):
    """Overspeed, then the jack house, at one accepted state ``y`` at ``t`` [s] (compiled):
    records the first exceedance in ``rec`` (overspeed: the fastest machine; jack house:
    the contact furthest beyond its chord's end, per `jacking.locate`); True once tripped."""
    if rec[REC_KIND] >= 0.0:
        return True
    worst, m = args.speed, -1
    for k in range(args.n_p):
        w = abs(y[args.rotor_speed_at + k])
        if w > worst:
            worst, m = w, k
    if m >= 0:
        _record(rec, _OVERSPEED, t, m, worst)
        return True
    worst, c_worst, s_worst = 0.0, -1, 0.0
    for c in range(args.contact_z0.shape[0]):
        leg = args.contact_leg[c]
        p = args.contact_pinion[c]
        if p >= 0:
            theta = y[args.pinion_angle_at + p]
        else:
            a, b = args.leg_p0[leg], args.leg_p0[leg + 1]
            theta = 0.0
            for i in range(a, b):
                theta += y[args.pinion_angle_at + i]
            theta /= b - a
        s = args.contact_z0[c] + args.r_pinion[leg] * theta
        lo, hi = args.chord_end_z[leg, args.contact_chord[c], 0], args.chord_end_z[leg, args.contact_chord[c], 1]
        beyond = max(s - hi, lo - s)
        if beyond > worst:
            worst, c_worst, s_worst = beyond, c, s
    if c_worst >= 0:
        leg = args.contact_leg[c_worst]
        first = 0
        while args.contact_leg[first] != leg:
            first += 1
        _record(rec, _JACK_HOUSE, t, leg, worst, c_worst - first, s_worst)
        return True
    return False


def trip_from_record(rec: np.ndarray, limits: ProtectionLimits, n_p: tuple = ()) -> Trip | None:
    """The `Trip` of a filled record (None while empty), its message as `check_output`'s.
    ``n_p``: machines per leg (`plant.StateLayout.n_p`), to name a machine's leg when there
    are several; the machine index is the state's (all legs)."""
    if not rec[REC_KIND] >= 0.0:
        return None
    kind = TRIP_KINDS[int(rec[REC_KIND])]
    t, value = float(rec[REC_T]), float(rec[REC_VALUE])
    if kind == "dc_overvoltage":
        return _dc_trip(t, value, limits.dc_voltage)
    if kind != "jack_house":
        m = int(rec[REC_INDEX])
        limit, unit, what, text = {
            "overcurrent": (limits.current_peak, "A", "stator current peak", limits.current_text),
            "overtorque": (limits.torque, "N m", "electromagnetic torque", limits.torque_text),
            "overspeed": (limits.speed, "rad/s", "rotor speed", limits.speed_text)}[kind]
        label = machine_label(m, limits.n_levels)
        if len(n_p) > 1:
            label += f" of leg {int(np.searchsorted(np.cumsum(n_p), m, side='right'))}"
        return Trip(kind, t, m, value, float(limit), unit,
                    f"{kind} trip at t = {t:.6f} s: {label} {what} {value:.4g} {unit} > {limit:.4g} {unit} "
                    f"({text}, [protection])")
    leg_k, c, s = int(rec[REC_INDEX]), int(rec[REC_CONTACT]), float(rec[REC_S])
    _, house, _, chord_node_z = limits.jack_houses[leg_k]
    n_pin = house.pinion_z0.size
    what, k = ("pinion", c) if c < n_pin else ("guide point", c - n_pin)
    chord = int((house.pinion_chord if c < n_pin else house.guide_chord)[k])
    leg_text = f" (leg {leg_k})" if len(limits.jack_houses) > 1 else ""
    return Trip("jack_house", t, None, value, 0.0, "m",
                f"jack house{leg_text}: rack end reached — leg has run out of the jack house at t={t:.6g} s: "
                f"{what} {k} (chord {'ABC'[chord]}) meshes material coordinate s={s:.4f} m, outside the chord's "
                f"nodes [{chord_node_z[chord, 0]:.4f}, {chord_node_z[chord, -1]:.4f}] m ({value:.3g} m beyond)")
