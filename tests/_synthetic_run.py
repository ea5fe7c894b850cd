"""A small, physically shaped synthetic run in the exact results format.

Used by the visualiser and animator tests while (and after) the coupled solver exists:
the file is written with `salacia.io.results.ResultsWriter`, i.e. the same netCDF-3 file
layout, variable names, dims, units and ``attrs`` as a real run (docs/architecture.md,
"Results"), plus ``summary.json`` (docs/user-guide/outputs.md keys) and ``config.ini``.

The numbers are not a simulation: a regular-wave hull motion (sines at the wave
period), a rigid leg hanging in the hull and lowered at the setpoint speed with a small
elastic bending, seabed forces proportional to penetration, pinion forces sharing the
hanging weight (one level of chord C loaded around zero so it passes through the
backlash), machine quantities from the drivetrain ratios, and six analytic mode
shapes.  They have the shapes and magnitudes of the real quantities, so figures can be
checked by eye and derived quantities against closed forms.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from salacia.config import default_config
from salacia.io.results import RUN_SERIES, ResultsWriter, write_json_atomic

CHORD_ANGLES = np.deg2rad([90.0, 210.0, 330.0])  # chord A, B, C (docs/architecture.md)


def truss_geometry(n_bay: int, h_bay: float, b_bay: float, z_bottom: float,
                   z_spudcan_node: float):
    """Reference nodes, elements and element types of a triangular truss leg.

    Nodes: level-major ``level * 3 + chord`` for the ``n_bay + 1`` chord levels, then
    the spudcan node on the axis.  Elements: chords (type 0), horizontals at every level
    (1), one diagonal per face per bay alternating bay by bay (2), spudcan links (3).
    Returns ``(nodes (n_node, 3) m, elements (n_element, 2), types (n_element,))``.
    """
    radius = b_bay / math.sqrt(3.0)
    levels = np.arange(n_bay + 1)
    z = z_bottom + levels * h_bay
    x = radius * np.cos(CHORD_ANGLES)
    y = radius * np.sin(CHORD_ANGLES)
    nodes = np.zeros(((n_bay + 1) * 3 + 1, 3))
    nodes[:-1, 0] = np.tile(x, n_bay + 1)
    nodes[:-1, 1] = np.tile(y, n_bay + 1)
    nodes[:-1, 2] = np.repeat(z, 3)
    nodes[-1] = (0.0, 0.0, z_spudcan_node)
    idx = lambda lev, c: lev * 3 + (c % 3)  # noqa: E731
    elements, types = [], []
    for lev in range(n_bay):
        for c in range(3):
            elements.append((idx(lev, c), idx(lev + 1, c)))
            types.append(0)
    for lev in range(n_bay + 1):
        for c in range(3):
            elements.append((idx(lev, c), idx(lev, c + 1)))
            types.append(1)
    for lev in range(n_bay):
        for c in range(3):
            pair = (idx(lev, c), idx(lev + 1, c + 1)) if lev % 2 == 0 else (idx(lev, c + 1), idx(lev + 1, c))
            elements.append(pair)
            types.append(2)
    for c in range(3):
        elements.append((len(nodes) - 1, idx(0, c)))
        types.append(3)
    return nodes, np.array(elements, dtype=np.int64), np.array(types, dtype=np.int64)


def synthetic_config(duration: float = 4.0, rate: float = 20.0, **overrides):
    """The config of the synthetic run: base case, short wave, small spudcan clearance."""
    base = {"simulation.duration": duration, "output.rate": rate, "sea.wavePeriod": 2.0,
            "leg.spudcanClearance": 0.3}
    base.update(overrides)
    return default_config().with_overrides(base)


def _z_hull(cfg) -> float:
    """z of the hull centroid at rest [m] for the config (`salacia.hull.model.z_hull` with the
    leg's steel mass), the value a real run writes as ``hull_reference_position``."""
    from salacia.hull import model as hull_model
    from salacia.leg import truss

    leg = truss.LegParameters(n_bay=cfg.leg.n_bay, h_bay=cfg.leg.h_bay, b_bay=cfg.leg.b_bay,
                              spudcan_mass=cfg.leg.spudcan_mass)
    return hull_model.z_hull(cfg.sea.water_depth, cfg.hull.height, cfg.hull.mass, truss.leg_mass(leg),
                             cfg.sea.water_density, cfg.hull.length, cfg.hull.width)


def write_synthetic_run(output_dir: str | Path, run_id: str, *, duration: float = 4.0,
                        rate: float = 20.0, stop_at: float | None = None,
                        stop_reason: str = "killed (SIGTERM) at t = {t:.2f} s",
                        write_summary: bool = True, include_modes: bool = True,
                        heave_amplitude: float = 0.5, overrides: dict | None = None) -> Path:
    """Write ``output_dir/run_id/`` (results.nc, summary.json, config.ini) and return it.

    ``stop_at``: the run is cut off after this time, as if killed: ``attrs["complete"]``
    stays 0 (the writer is never closed) and ``summary.json`` says ``complete: false``
    with ``stop_reason`` (formatted with ``t``) — unless ``write_summary`` is False (a
    hard kill leaves no summary).  ``include_modes=False`` leaves out ``mode_shape`` and
    ``modal_frequency`` (figures that need them must be skipped).
    """
    cfg = synthetic_config(duration, rate, **(overrides or {}))
    folder = Path(output_dir) / run_id
    folder.mkdir(parents=True, exist_ok=False)
    (folder / "config.ini").write_text(cfg.to_ini())

    leg, jack, sea = cfg.leg, cfg.jacking, cfg.sea
    n_levels, n_chords = jack.n_levels, 3
    n_machines = n_chords * n_levels * 2
    z_tip0 = leg.spudcan_clearance
    nodes, elements, types = truss_geometry(leg.n_bay, leg.h_bay, leg.b_bay,
                                            z_tip0 + leg.spudcan_height,
                                            z_tip0 + 0.5 * leg.spudcan_height)
    n_node = len(nodes)
    leg_length = leg.n_bay * leg.h_bay

    t_end = duration if stop_at is None else min(stop_at, duration)
    n_t = int(math.floor(t_end * rate + 1e-9)) + 1
    t = np.arange(n_t) / rate
    omega = 2.0 * math.pi / sea.wave_period
    psi = math.radians(sea.wave_direction)

    # hull: regular-wave response (m, rad)
    phases = np.array([0.3, 0.8, 0.0, 1.2, 1.0, 0.4])
    amps = np.array([0.2, 0.1, heave_amplitude, 0.004, 0.008, 0.001])
    hull = amps * np.sin(omega * t[:, None] + phases)

    # leg: follows the hull at the jack house, lowered at the setpoint, small bending
    v_set = cfg.simulation.leg_handling_velocity
    ramp = max(cfg.simulation.setpoint_ramp_time, 1e-9)
    setpoint = v_set * np.minimum(1.0, t / ramp)
    extension = np.concatenate([[0.0], np.cumsum(0.5 * (setpoint[1:] + setpoint[:-1]) * np.diff(t))])
    z_jack = 35.0 + jack.level_heights[0]
    zeta = (nodes[:, 2] - nodes[:, 2].min()) / leg_length  # 0 at the bottom, 1 at the top
    bend = 0.02 * np.sin(2.0 * omega * t)[:, None] * (1.0 - zeta[None, :]) ** 2
    disp = np.zeros((n_t, n_node, 3))
    disp[:, :, 0] = hull[:, [0]] + hull[:, [4]] * (nodes[None, :, 2] - z_jack) + bend * math.cos(psi)
    disp[:, :, 1] = hull[:, [1]] - hull[:, [3]] * (nodes[None, :, 2] - z_jack) + bend * math.sin(psi)
    disp[:, :, 2] = (hull[:, [2]] - extension[:, None]
                     + hull[:, [3]] * nodes[None, :, 1] - hull[:, [4]] * nodes[None, :, 0])

    # the chords' vertical displacement relative to the hull at the pinions: the rigid leg's
    # lowering, alike on every chord (no rack phase difference)
    rack_displacement = np.repeat(-extension[:, None], 3, axis=1)

    spud = disp[:, -1, :]
    spud_rot = np.stack([hull[:, 3], hull[:, 4]], axis=1) * 0.5
    z_tip = z_tip0 + spud[:, 2]
    penetration = np.maximum(0.0, -z_tip)
    k_v = 2.0e7  # N/m, synthetic seabed stiffness
    f_z = k_v * penetration
    seabed_force = np.stack([-0.2 * f_z * math.cos(psi), -0.2 * f_z * math.sin(psi), f_z], axis=1)
    seabed_moment = 0.05 * 2.0 * leg.spudcan_radius * f_z[:, None] * np.array([math.sin(psi), -math.cos(psi)])

    weight = 7.1e6  # N, hanging leg + spudcan (docs/theory/jack-house.md)
    f_mean = (weight - f_z) / n_machines
    level_phase = np.arange(n_levels)[None, :, None] * 0.4 + np.arange(n_chords)[:, None, None] * 2.0
    side_phase = np.array([0.0, 0.15])[None, None, :]
    rel = 0.15 * np.sin(omega * t[:, None, None, None] + level_phase + side_phase)
    rel[:, 2, -1, :] = 1.3 * np.sin(omega * t[:, None] + side_phase[0, 0])  # through backlash
    pinion_force = f_mean[:, None, None, None] * (1.0 + rel)
    f_lost = 0.05 * weight / n_machines
    in_contact = (np.abs(pinion_force) > f_lost).astype(float)
    pinion_force = pinion_force * in_contact

    r_p, n_g = jack.pitch_radius, jack.gear_ratio
    pinion_speed = setpoint[:, None, None, None] / r_p * (1.0 + 0.02 * rel)
    rotor_speed = n_g * pinion_speed.reshape(n_t, n_machines)
    machine_torque = -(pinion_force * r_p / n_g).reshape(n_t, n_machines)
    pole_pairs = cfg.machine.poles // 2
    tau_n = cfg.machine.rated_power / (cfg.machine.rated_speed * math.pi / 30.0)
    slip = 0.01 * machine_torque / tau_n
    omega_e = pole_pairs * rotor_speed / (1.0 - slip)
    theta_e = np.concatenate([np.zeros((1, n_machines)),
                              np.cumsum(0.5 * (omega_e[1:] + omega_e[:-1]) * np.diff(t)[:, None], axis=0)])
    i_amp = cfg.machine.rated_current * math.sqrt(2.0) * (0.35 + 0.65 * np.abs(machine_torque) / tau_n)
    current_ab = np.stack([i_amp * np.cos(theta_e), i_amp * np.sin(theta_e)], axis=-1)
    flux_amp = 1.0 + 0.01 * np.sin(40.0 * t)[:, None]
    flux_ab = np.stack([flux_amp * np.cos(theta_e - 0.1), flux_amp * np.sin(theta_e - 0.1)], axis=-1)
    switching = 4000.0 + 600.0 * np.sin(omega * t[:, None] + np.arange(n_machines)[None, :] * 0.2)

    moment_total = np.stack([2.0e7 * np.sin(omega * t), 5.0e7 * np.sin(omega * t + 0.5)], axis=1)
    moment_jack, moment_guide = 0.6 * moment_total, 0.4 * moment_total
    guide = np.zeros((n_t, 2, n_chords, 2))
    h_g = cfg.guides.upper_height - cfg.guides.lower_height
    guide[:, 0, :, 0] = (moment_guide[:, 1] / h_g / 3.0)[:, None]
    guide[:, 1, :, 0] = -guide[:, 0, :, 0]
    guide[:, 0, :, 1] = -(moment_guide[:, 0] / h_g / 3.0)[:, None]
    guide[:, 1, :, 1] = -guide[:, 0, :, 1]

    chord_force = pinion_force.sum(axis=(2, 3)) + (moment_jack[:, [1]] / leg.b_bay) * np.array([0.0, -1.0, 1.0])
    elem_force = np.zeros((n_t, len(types)))
    elem_force[:, types == 0] = np.tile(chord_force, (1, leg.n_bay))  # level-major, chords A, B, C
    elem_force[:, types == 1] = 1.0e4 * np.sin(omega * t)[:, None]
    elem_force[:, types == 2] = -2.0e4 * np.sin(omega * t)[:, None]
    elem_force[:, types == 3] = -(weight - f_z)[:, None] / 3.0 * 0.1

    coords = {"node": np.arange(n_node), "xyz": np.array(["x", "y", "z"]),
              "element": np.arange(len(types)), "end": np.arange(2),
              "chord": np.array(["A", "B", "C"]), "level": np.arange(n_levels), "side": np.arange(2),
              "machine": np.arange(n_machines), "ab": np.array(["alpha", "beta"]),
              "guide": np.array(["lower", "upper"]), "direction": np.array(["x", "y"]),
              "axis": np.array(["roll", "pitch"]), "mode": np.arange(6), "leg": np.arange(1)}
    static = {"node_reference_position": (("node", "xyz"), nodes, "m", "reference position of the leg nodes"),
              "element_nodes": (("element", "end"), elements, "1", "nodes of each element"),
              "element_type": (("element",), types, "1", "0 chord, 1 horizontal, 2 diagonal, 3 spudcan link"),
              # the hull centroid at rest, as the runner writes it (eq. 5.2 of the config's hull and leg)
              "hull_reference_position": (("xyz",), np.array([0.0, 0.0, _z_hull(cfg)]), "m",
                                          "hull centroid at rest")}
    if include_modes:
        freq = np.array([0.82, 1.13, 1.13, 2.95, 4.10, 4.10])
        shapes = np.zeros((6, n_node, 3))
        r_xy = nodes[:, :2]
        twist1 = np.sin(0.5 * math.pi * zeta)
        shapes[0, :, 0], shapes[0, :, 1] = -r_xy[:, 1] * twist1 / 5.2, r_xy[:, 0] * twist1 / 5.2
        shapes[1, :, 0] = (1.0 - zeta) ** 2
        shapes[2, :, 1] = (1.0 - zeta) ** 2
        twist2 = np.sin(1.5 * math.pi * zeta)
        shapes[3, :, 0], shapes[3, :, 1] = -r_xy[:, 1] * twist2 / 5.2, r_xy[:, 0] * twist2 / 5.2
        shapes[4, :, 0] = np.sin(2.0 * math.pi * zeta) * (1.0 - zeta)
        shapes[5, :, 1] = np.sin(2.0 * math.pi * zeta) * (1.0 - zeta)
        shapes /= np.abs(shapes).max(axis=(1, 2), keepdims=True)
        static["modal_frequency"] = (("mode",), freq, "Hz", "natural frequency of the held leg")
        static["mode_shape"] = (("mode", "node", "xyz"), shapes, "1", "normalised mode shape")

    series = RUN_SERIES  # the solver's own variable table
    eta = 0.5 * sea.wave_height * np.sin(omega * t + math.radians(sea.wave_phase))  # at the hull centre
    data = {"hull_translation": hull[:, :3], "hull_rotation": hull[:, 3:], "wave_elevation": eta,
            "dc_link_voltage": np.full(n_t, cfg.inverter.dc_voltage), "node_displacement": disp, "element_axial_force": elem_force,
            "chord_axial_force": chord_force, "spudcan_displacement": spud, "spudcan_rotation": spud_rot,
            "penetration": penetration, "seabed_force": seabed_force, "seabed_moment": seabed_moment,
            "pinion_force": pinion_force, "pinion_in_contact": in_contact, "pinion_speed": pinion_speed,
            "rack_displacement": rack_displacement,
            "guide_force": guide, "leg_moment_jacking": moment_jack, "leg_moment_guides": moment_guide,
            "leg_extension": extension, "leg_speed_setpoint": setpoint, "rotor_speed": rotor_speed,
            "machine_torque": machine_torque, "stator_current_ab": current_ab,
            "stator_flux_ab": flux_ab, "slip": slip, "switching_rate": switching,
            # the vessel series of the one leg
            "leg_load": pinion_force.sum(axis=(1, 2, 3))[:, None], "leg_seabed_force": f_z[:, None],
            "leg_penetration": penetration[:, None],
            "leg_rack_phase": (rack_displacement.max(axis=1) - rack_displacement.min(axis=1))[:, None],
            "hull_height_at_leg": hull[:, 2:3]}

    writer = ResultsWriter(folder / "results.nc", coords, static, series,
                           {"config": cfg.to_ini(), "title": "Salacia synthetic test run"})
    half = n_t // 2
    writer.append(t[:half], {k: v[:half] for k, v in data.items()})
    writer.flush()
    writer.append(t[half:], {k: v[half:] for k, v in data.items()})
    writer.flush()
    complete = stop_at is None
    reason = "duration reached" if complete else stop_reason.format(t=t[-1])
    if complete:
        writer.close(True, reason)
    else:
        # a killed run never closes its writer: attrs stay complete = 0, "running"
        writer._nc.close()
        writer._nc = None

    if write_summary:
        contact = penetration > 0
        bearing = contact & (f_z > 0)
        bearing_starts = np.flatnonzero(np.diff(bearing.astype(int)) == 1) + 1
        last_bearing = t[bearing_starts[-1]] if bearing_starts.size else (t[0] if bearing[0] else None)
        write_json_atomic(folder / "summary.json", {
            "complete": complete, "stop_reason": reason, "t_end_s": float(t[-1]),
            "wall_time_s": 1.0, "simulated_per_wall": float(t[-1]),
            "first_impact_time_s": float(t[contact][0]) if contact.any() else None,
            "impact_count": int(np.sum(np.diff(contact.astype(int)) == 1) + int(contact[0])),
            "settlement_time_s": None,
            "bearing_episode_count": int(bearing_starts.size + int(bearing[0])),
            "last_bearing_start_s": None if last_bearing is None else float(last_bearing),
            "max_penetration_m": float(penetration.max()),
            "peak_seabed_vertical_N": float(f_z.max()),
            "peak_seabed_horizontal_N": float(np.hypot(seabed_force[:, 0], seabed_force[:, 1]).max()),
            "peak_seabed_moment_Nm": float(np.hypot(*seabed_moment.T).max()),
            "peak_chord_tension_N": float(chord_force.max()),
            "peak_chord_compression_N": float(min(0.0, chord_force.min())),
            "q2_max": 0.03,
            "peak_pinion_force_N": float(np.abs(pinion_force).max()),
            "pinion_contact_losses": int(np.sum(np.diff(in_contact, axis=0) < 0)),
            "load_sharing_spread": None, "rack_phase_difference_max_m": None,
            "beta_observed": 0.6,
            "peak_leg_moment_roll_Nm": float(np.abs(moment_total[:, 0]).max()),
            "peak_leg_moment_pitch_Nm": float(np.abs(moment_total[:, 1]).max()),
            "peak_machine_torque_Nm": float(np.abs(machine_torque).max()),
            "peak_torque_over_breakdown": float(np.abs(machine_torque).max() / (2.8 * tau_n)),
            "leg_speed_rms_error_m_s": 1.0e-4,
            "energy_regenerated_J": 1.0e5, "energy_consumed_J": 2.0e3,
            "hull_heave_initial_amplitude_m": heave_amplitude,
            "hull_heave_final_amplitude_m": heave_amplitude, "hull_lift_m": 0.0})
    return folder
