"""Input checks of the drives: the machine's data sheet against a single-cage machine, and
the controller's sampling frequency and the leg handling speed against what the drive can do.

Each function takes the run's parameters (a `salacia.config.Config`, read by attribute) and
returns ``(section, key, value, message)`` problems for `salacia.errors.InputError`;
`salacia.geometrybuilder.check_run` calls them before anything is built.
"""

from __future__ import annotations

import math
from typing import Any

from salacia.errors import camel_to_snake, pick_key, round_down, round_up, snake_to_camel
from salacia.drives import machine as machine_model
from salacia.drives.machine import MachineParameters

__all__ = ["machine_problems", "drive_problems", "VHZ_SAMPLES_PER_PERIOD"]


def machine_problems(cfg, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """[machine]: a data sheet that fits a single-cage machine (`salacia.drives.machine`).

    In order, each refusal stating the range of its key that fits the other data:

    1. the rated input power from the electrical data, √3 V_n I_n cos φ_n, and from the
       shaft power, P_n/η_n, agree within `salacia.drives.machine.INPUT_POWER_TOLERANCE` (5 %);
    2. the rated speed lies below the synchronous speed n_s = 120 f/p with a rated slip
       s_n = 1 − n_n/n_s whose losses the efficiency covers: η_n < `salacia.drives.machine.
       efficiency_limit` = 1 / ((1 + ρ)/(1 − s_n) + P_cu,s,min/P_n) (the rotor copper loss
       s_n P_ag, the shaft loss torque ρ T_n and at least `STATOR_RESISTANCE_MIN_PU` of stator
       copper loss);
    3. the least-squares fit gives a physical circuit that reproduces the sheet
       (`salacia.drives.machine.estimate_parameters`, `DataSheetError`).
    """
    mc = cfg.machine
    p_n, v_n, i_n, cos_phi, eta = (mc.rated_power, mc.rated_voltage, mc.rated_current, mc.power_factor,
                                   mc.efficiency)
    rho, f_e, poles, n_n = mc.loss_torque_ratio, mc.rated_frequency, mc.poles, mc.rated_speed
    tol = machine_model.INPUT_POWER_TOLERANCE
    s_in = math.sqrt(3.0) * v_n * i_n  # rated apparent input [VA]
    p_in_el, p_in_eta = s_in * cos_phi, p_n / eta  # rated input power two ways [W]
    eta_el = p_n / p_in_el
    stator_loss_ratio = machine_model.STATOR_RESISTANCE_MIN_PU * s_in / p_n  # P_cu,s,min / P_n

    def slip(n_poles: int) -> float:
        return 1.0 - n_n * n_poles / (120.0 * f_e)  # eq. 4.1

    def eta_limit(n_poles: int) -> float:
        return machine_model.efficiency_limit(slip(n_poles), rho, stator_loss_ratio)

    s_n, n_sync, eta_max = slip(poles), 120.0 * f_e / poles, eta_limit(poles)
    eta_lo, eta_hi = eta_el / (1.0 + tol), min(eta_el / (1.0 - tol), 1.0)
    if eta_max > 0.0:
        eta_hi = min(eta_hi, eta_max)
    efficiency_range = (f"[{round_up(eta_lo)}, {round_down(eta_hi)}{')' if eta_hi == eta_max else ']'}" if eta_hi > eta_lo
                        else "none")
    # 1. the two rated input powers
    mismatch = p_in_eta / p_in_el - 1.0
    if abs(mismatch) > tol:
        key = pick_key("machine", ("ratedPower", "ratedCurrent", "ratedVoltage", "powerFactor", "efficiency"),
                    "efficiency" if eta_hi > eta_lo else "ratedPower", overridden)
        lo, hi = 1.0 / (1.0 + tol), 1.0 / (1.0 - tol)
        allowed = {
            "ratedPower": f"[{round_up(eta * p_in_el * (1.0 - tol))}, {round_down(eta * p_in_el * (1.0 + tol))}] W",
            "ratedCurrent": f"[{round_up(p_in_eta / (math.sqrt(3.0) * v_n * cos_phi) * lo)}, "
                            f"{round_down(p_in_eta / (math.sqrt(3.0) * v_n * cos_phi) * hi)}] A",
            "ratedVoltage": f"[{round_up(p_in_eta / (math.sqrt(3.0) * i_n * cos_phi) * lo)}, "
                            f"{round_down(p_in_eta / (math.sqrt(3.0) * i_n * cos_phi) * hi)}] V",
            "powerFactor": (f"[{round_up(p_in_eta / s_in * lo)}, {round_down(min(1.0, p_in_eta / s_in * hi))}]"
                            if p_in_eta / s_in * lo < 1.0 else "none (the current and voltage are too small)"),
            "efficiency": efficiency_range,
        }[key]
        return [("machine", key, getattr(mc, camel_to_snake(key)),
                 f"the rated input power from the electrical data √3 V_n I_n cos φ_n = {p_in_el / 1e3:.4g} kW and "
                 f"from the shaft power P_n/η_n = {p_in_eta / 1e3:.4g} kW differ by {100.0 * mismatch:+.1f} %: more "
                 f"than ±{100.0 * tol:g} % (the IEC 60034-1 tolerances of η and cos φ, "
                 f"salacia.drives.machine.INPUT_POWER_TOLERANCE); allowed {key} {allowed} with the other rated data")]
    # 2. the rated speed below the synchronous speed, with a slip the efficiency covers
    if not eta < eta_max:
        alternatives = [q for q in range(2, 66, 2) if q != poles and eta < eta_limit(q)]
        x = 1.0 / eta - stator_loss_ratio
        s_max = 1.0 - (1.0 + rho) / x if x > 1.0 + rho else 0.0  # η < efficiency_limit(s) ⇔ s < s_max
        if s_n <= 0.0:
            reason = (f"ratedSpeed {n_n:g} rpm is at or above the synchronous speed n_s = 120 f/p = {n_sync:g} rpm "
                      f"(ratedFrequency {f_e:g} Hz, poles {poles}): an induction machine motors below it (rated "
                      f"slip s_n = 1 − n_n/n_s = {s_n:.4g}, must be > 0)")
        else:
            reason = (f"the rated slip s_n = 1 − n_n/n_s = {s_n:.4g} (ratedSpeed {n_n:g} rpm, synchronous "
                      f"{n_sync:g} rpm) loses s_n/(1 − s_n) P_n in the rotor; with the shaft loss torque "
                      f"lossTorqueRatio {rho:g} T_n and a stator copper loss of at least "
                      f"{100.0 * machine_model.STATOR_RESISTANCE_MIN_PU:g} % of √3 V_n I_n the efficiency is below "
                      f"1/((1 + ρ)/(1 − s_n) + P_cu,s/P_n) = {eta_max:.4f} (salacia.drives.machine.efficiency_limit), "
                      f"not {eta:g}")
        speeds = (f"({round_up(n_sync * (1.0 - s_max))}, {round_down(n_sync)}) rpm" if s_max > 0.0 else
                  "none at this efficiency")
        key = pick_key("machine", ("poles", "ratedSpeed", "ratedFrequency", "efficiency", "lossTorqueRatio"),
                    "poles" if alternatives else ("ratedSpeed" if s_n <= 0.0 else "efficiency"), overridden)
        allowed = {
            "poles": (f"poles = {', '.join(map(str, alternatives))} for ratedSpeed {n_n:g} rpm at {f_e:g} Hz"
                      if alternatives else f"none for ratedSpeed {n_n:g} rpm at {f_e:g} Hz"),
            "ratedSpeed": f"ratedSpeed {speeds}",
            "ratedFrequency": (f"ratedFrequency ({round_up(n_n * poles / 120.0)}, "
                               f"{round_down(n_n * poles / 120.0 / (1.0 - s_max))}) Hz" if s_max > 0.0
                               else "none at this efficiency"),
            "efficiency": f"efficiency {efficiency_range}",
            "lossTorqueRatio": (f"lossTorqueRatio [0, {round_down((1.0 - s_n) * x - 1.0)})"
                                if 0.0 < s_n < 1.0 and (1.0 - s_n) * x > 1.0 else "none at this slip and efficiency"),
        }
        also = "" if key == "ratedSpeed" or s_max <= 0.0 else f", or ratedSpeed {speeds}"
        return [("machine", key, getattr(mc, camel_to_snake(key)), f"{reason}; allowed {allowed[key]}{also}")]
    # 3. the fitted circuit
    try:
        machine_model.MachineParameters.from_config(cfg)
    except machine_model.DataSheetError as exc:
        # the key the fit blames, or one the user changed (each rated quantity shapes the fit)
        key = pick_key("machine", ("breakdownTorqueRatio", "powerFactor", "efficiency", "ratedCurrent", "ratedSpeed",
                                "ratedPower", "ratedVoltage", "lossTorqueRatio", "startingTorqueRatio",
                                "startingCurrentRatio"),
                    "ratedSpeed" if exc.field == "rated_speed_rpm" else snake_to_camel(exc.field), overridden)
        return [("machine", key, getattr(mc, camel_to_snake(key)),
                 f"the data sheet fits no single-cage machine: {exc.message}")]
    except (ValueError, ArithmeticError, RuntimeError) as exc:
        return [("machine", "", None, f"the data sheet cannot be fitted: {exc}")]
    return []


#: V/Hz: controller samples per period of the rated electrical frequency (the command's
#: frequency and amplitude are updated at f_s; 20 keeps its update within 1/20 period)
VHZ_SAMPLES_PER_PERIOD = 20.0


def drive_problems(cfg) -> list[tuple[str, str, Any, str]]:
    """Checks of a run whose machines are driven by the controller (not a braked run).

    * ``[control] samplingFrequency`` against the machine's electrical time constants.
      DTC applies one inverter voltage vector per sample: with an active vector
      (|u| = 2/3 v_DC) the stator current moves by about (2/3 v_DC) T_s / (σ L_s) in one
      sample (σ L_s the transient inductance, σ = 1 − L_m²/(L_s L_r)).  Keeping that step
      within the rated peak current √2 I_n needs f_s >= (2/3 v_DC) / (σ L_s √2 I_n): 2.0 kHz
      for the default machine (σ L_s = 1.33 mH, √2 I_n = 138.6 A, v_DC = 560 V).  Measured
      (default case, 1 s of lowering): peak current 86 A at 25 kHz, 200 A at 2 kHz, 351 A
      at 1 kHz (2.5 × the rated peak), at 100 Hz 2 700 A and 13.7 × the breakdown torque.
      The weaker bound f_s >= 10/τ'_s (τ'_s = σ L_s/R_s = 23.8 ms, 421 Hz) would let 1 kHz
      through.  V/Hz updates a rotating sinusoid's frequency and amplitude once per sample:
      f_s >= 20 × ratedFrequency (1 kHz at 50 Hz).
    * ``[simulation] legHandlingVelocity`` against what the drive can do at rated speed
      (no field weakening): v_max = r_p ω_n / n_g = 0.0167 m/s for the default drive
      (r_p 0.35 m, ω_n = 1480 rpm = 155.0 rad/s, n_g 3250).

    Returns ``(section, key, value, message)`` problems (`check_run` raises them).
    """
    p = []
    ctl, mc = cfg.control, cfg.machine
    try:
        mp = MachineParameters.from_config(cfg)
    except (ValueError, RuntimeError, ArithmeticError):
        mp = None  # the data sheet cannot be fitted: refused by the load's checks (machine_problems)
    f_s = ctl.sampling_frequency
    if ctl.law == "dtc" and mp is not None:
        sigma_ls = (1.0 - mp.L_m ** 2 / (mp.L_s * mp.L_r)) * mp.L_s
        u_active = 2.0 / 3.0 * cfg.inverter.dc_voltage
        i_peak = math.sqrt(2.0) * mc.rated_current
        f_min = u_active / (sigma_ls * i_peak)
        if f_s < f_min:
            p.append(("control", "samplingFrequency", f_s,
                      f"too low for DTC on this machine: one sample of an active voltage vector "
                      f"(2/3 v_DC = {u_active:.0f} V) moves the stator current by (2/3 v_DC)/(σ L_s f_s) "
                      f"= {u_active / (sigma_ls * f_s):.4g} A; within the rated peak √2 I_n = {i_peak:.1f} A "
                      f"needs f_s >= {math.ceil(f_min):d} Hz (σ L_s = {1e3 * sigma_ls:.3g} mH, "
                      f"τ'_s = σ L_s/R_s = {1e3 * sigma_ls / mp.R_s:.3g} ms)"))
    elif ctl.law in ("vhz_open", "vhz_closed"):
        f_min = VHZ_SAMPLES_PER_PERIOD * mc.rated_frequency
        if f_s < f_min:
            p.append(("control", "samplingFrequency", f_s,
                      f"too low for V/Hz: needs f_s >= {VHZ_SAMPLES_PER_PERIOD:g} × ratedFrequency = "
                      f"{f_min:g} Hz ({VHZ_SAMPLES_PER_PERIOD:g} samples per electrical period)"))
    jk = cfg.jacking
    omega_n = mc.rated_speed * 2.0 * math.pi / 60.0
    v_max = jk.pitch_radius * omega_n / jk.gear_ratio
    v = cfg.simulation.leg_handling_velocity
    if abs(v) > v_max:
        p.append(("simulation", "legHandlingVelocity", v,
                  f"more than the drive can do at rated speed: v_max = r_p ω_n / n_g = "
                  f"{jk.pitch_radius:g} m × {omega_n:.1f} rad/s / {jk.gear_ratio:g} = {v_max:.4g} m/s "
                  f"(no field weakening); allowed |v| <= {v_max:.4g} m/s"))
    return p
