"""Discrete-time jacking drive control: V/Hz (open and closed loop) and DTC (docs/theory/control.md).

The controllers are sampled at ``f_s`` and their outputs held (zero-order hold) until
the next sample, in the motulator style: the plant (machines, inverters, mechanics) and
the controller are separate objects, and the simulation loop (``triton``) calls

    command = controller.sample(t_k, measurement)

at every sample instant ``t_k`` and applies ``command`` over ``[t_k, t_k+1)``; the
machine fluxes are advanced with `salacia.drives.machine.flux_zoh_step(..., command.u0_s_ab,
command.omega_u, ...)`.  ``controller.initial_command(t0, tau_m0, v_dc)`` replaces the
sample at ``t0`` and returns the machines' steady state for the initial setpoint.

Laws (``[control] law``; the thesis' control chapters 4.4/5.3 were withheld, this is
our design, docs/control.md):

- ``vhz_open``: ω_e = p/2 · n_g v*/r_p (nothing else), V/Hz law with low-speed boost,
  ideal sinusoidal output (``omega_u = ω_e``);
- ``vhz_closed``: slip-regulated V/Hz (Bose 2002, §8.4): a speed PI gives a slip
  frequency ω_sl, clamped to ``slipLimitRatio`` × the breakdown slip frequency, and
  ω_e = p/2 ω̄_m + ω_sl with ω̄_m the group-averaged measured speed;
- ``dtc``: Takahashi & Noguchi (1986) direct torque control with a speed PI outer loop.

Strategies (``[control] strategy``) set which machines share a speed loop: machine
``m = (chord * n_levels + level) * 2 + side`` belongs to group `group_index`, the speed
loop of a group acts on the group-averaged measured speed and gives one setpoint
(slip frequency or torque reference) to all its machines.

Speed-loop tuning (used when ``speedKp``/``speedKi`` are 0): the inner loop (DTC torque
hysteresis, or the slip-to-torque gain of the machine) is taken as ideal, so the speed
loop sees the inertia J_eq = J_r + J_p/n_g² + m_leg r_p²/(n_g² n_machines) [kg m²] and
the PI ``τ* = k_p e + k_i ∫e`` places a double closed-loop pole at ``-α_s``
(``α_s = 2π · speedBandwidth``): ``k_p = 2 α_s J_eq``, ``k_i = α_s² J_eq`` (critically
damped; e.g. Harnefors, "Control of variable-speed drives", 2002, §6).  Default
machine and drivetrain: J_eq = 1.0005 kg m², α_s = 2π · 2 Hz → k_p = 25.1 N m s/rad,
k_i = 158 N m/rad.  ``vhz_closed`` uses the same torque gains divided by the machine's
small-slip torque constant K_sl = ∂τ/∂ω_sl at rated flux (equivalent circuit) to get
the slip frequency.

Everything called at a sample is a plain-array kernel of `salacia.drives.control.kernels`
(vectorised over machines, numba-compilable); this module holds the parameters, the
controller design, the strategies and the controller objects that keep the packed state
between samples.  Space vectors are amplitude-invariant (eq. 4.2): |u_s| = phase peak
voltage.  SI units throughout.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from salacia.drives.control.kernels import (
    DTC_DESIGN_K_I,
    DTC_DESIGN_K_P,
    DTC_DESIGN_LAMBDA_BAND,
    DTC_DESIGN_LAMBDA_REF,
    DTC_DESIGN_OMEGA_C,
    DTC_DESIGN_SIZE,
    DTC_DESIGN_TAU_BAND,
    DTC_DESIGN_TAU_LIMIT,
    DTC_F_INTEGRAL,
    DTC_F_I_PREV,
    DTC_F_LAMBDA_R,
    DTC_F_LAMBDA_S_HAT,
    DTC_F_SIZE,
    DTC_F_U_HELD,
    DTC_I_BITS,
    DTC_I_D_LAMBDA,
    DTC_I_D_TAU,
    DTC_I_SIZE,
    DTC_OUT_N_SWITCHED,
    DTC_OUT_OMEGA_E,
    DTC_OUT_OMEGA_M_REF,
    DTC_OUT_SECTOR,
    DTC_OUT_TAU_HAT,
    DTC_OUT_TAU_REF,
    LOOKUP_ACTIVE,
    LOOKUP_SIZE,
    LOOKUP_TABLE,
    LOOKUP_ZERO_HIGH,
    LOOKUP_ZERO_LOW,
    MACHINE_L_M,
    MACHINE_L_R,
    MACHINE_L_S,
    MACHINE_POLE_PAIRS,
    MACHINE_R_R,
    MACHINE_R_S,
    MACHINE_SIZE,
    VHZ_DESIGN_BOOST,
    VHZ_DESIGN_K_I,
    VHZ_DESIGN_K_P,
    VHZ_DESIGN_K_SLIP,
    VHZ_DESIGN_M_MAX,
    VHZ_DESIGN_OMEGA_E_RATED,
    VHZ_DESIGN_SIZE,
    VHZ_DESIGN_U_RATED,
    VHZ_DESIGN_Y_LIMIT,
    VHZ_F_INTEGRAL,
    VHZ_F_OMEGA_U,
    VHZ_F_SIZE,
    VHZ_F_THETA_U,
    VHZ_OUT_F_SIZE,
    VHZ_OUT_OMEGA_E,
    VHZ_OUT_OMEGA_M_REF,
    VHZ_OUT_OMEGA_U,
    VHZ_OUT_TAU_REF,
    DtcLoopArgs,
    dtc_work,
    VhzLoopArgs,
    compiled_sample_kernels,
    LevellingArgs,
    filtered_attitude,
    group_mean,
    levelling_correction,
    linear_range_amplitude,
    setpoint_ramp,
    switching_tables,
    takahashi_table,
    vhz_amplitude,
    vhz_kernel,
)
from salacia.checks import check_range
from salacia.drives.inverter import linear_modulation_index

logger = logging.getLogger(__name__)

__all__ = [
    "LAWS",
    "STRATEGIES",
    "SetpointRamp",
    "ControlParameters",
    "ControllerDesign",
    "DrivePlant",
    "ControllerMachineModel",
    "Measurement",
    "Command",
    "InitialState",
    "VhzController",
    "DtcController",
    "build_controller",
    "design_controller",
    "flux_held_steady_state",
    "current_limited_slip",
    "group_index",
    "group_averaging_matrix",
]

LAWS = ("vhz_open", "vhz_closed", "dtc")
STRATEGIES = ("single_inverter", "common_vessel", "common_leg", "common_chord", "individual")

_SQRT2_3 = math.sqrt(2.0 / 3.0)


# =========================================================================== parameters


@dataclass(frozen=True)
class SetpointRamp:
    """Leg handling velocity setpoint with a linear ramp from 0 (docs/theory/control.md).

    Attributes
    ----------
    v_set : float
        Final leg speed [m/s], positive lowering.
    t_ramp : float
        Ramp time from 0 to ``v_set`` [s] (0: step at t = 0).
    """

    v_set: float
    t_ramp: float

    def __post_init__(self):
        if not math.isfinite(self.v_set):
            raise ValueError(f"v_set = {self.v_set!r}: must be a finite speed [m/s]")
        if not (math.isfinite(self.t_ramp) and self.t_ramp >= 0.0):
            raise ValueError(f"t_ramp = {self.t_ramp!r}: must be in [0, inf) s")

    def __call__(self, t: float) -> float:
        """v*(t) [m/s]."""
        return setpoint_ramp(float(t), self.v_set, self.t_ramp)

    @classmethod
    def from_config(cls, cfg) -> "SetpointRamp":
        """``[simulation] legHandlingVelocity``, ``setpointRampTime``."""
        return cls(float(cfg.simulation.leg_handling_velocity), float(cfg.simulation.setpoint_ramp_time))


@dataclass(frozen=True)
class ControlParameters:
    """``[control]`` (and the V/Hz output's ``[inverter] modulation``), SI units.

    Attributes
    ----------
    law, strategy : str
        One of `LAWS`, `STRATEGIES`.
    f_s : float
        Sampling frequency [Hz].
    speed_kp : float
        Speed PI proportional gain at the rotor [N m s/rad] (0: tuned default).
    speed_ki : float
        Speed PI integral gain [N m/rad] (0: tuned default).
    torque_limit_ratio, flux_reference_ratio, flux_band_ratio, torque_band_ratio : float
        DTC limits and bands relative to rated torque / rated stator flux [-].
    boost_ratio : float
        V/Hz boost / rated voltage [-].
    slip_limit_ratio : float
        vhz_closed slip clamp / breakdown slip [-].
    current_limit_ratio : float
        Stator current limit / rated peak current [-] (`current_limited_slip`).
    speed_bandwidth : float
        Speed-loop bandwidth of the tuned gains [Hz].
    flux_estimator_crossover : float
        Current/voltage model crossover of the DTC flux estimator [Hz].
    modulation : str
        ``sinusoidal`` or ``pwm`` (sets the V/Hz amplitude limit; the PWM itself is the
        inverter's).
    setpoint : SetpointRamp
    levelling_gain : float
        Gain of the levelling loop on the legs' speed setpoints [1/s] (0: off).
    levelling_filter_time : float
        Time constant of its first-order inclinometer filter [s] (0: unfiltered).
    """

    law: str = "dtc"
    strategy: str = "common_chord"
    f_s: float = 25000.0
    speed_kp: float = 0.0
    speed_ki: float = 0.0
    torque_limit_ratio: float = 2.0
    flux_reference_ratio: float = 1.0
    flux_band_ratio: float = 0.02
    torque_band_ratio: float = 0.05
    boost_ratio: float = 0.02
    slip_limit_ratio: float = 0.9
    current_limit_ratio: float = 2.0
    speed_bandwidth: float = 2.0
    flux_estimator_crossover: float = 2.0
    modulation: str = "sinusoidal"
    setpoint: SetpointRamp = SetpointRamp(0.01, 5.0)
    levelling_gain: float = 0.0
    levelling_filter_time: float = 0.0

    def __post_init__(self):
        if self.law not in LAWS:
            raise ValueError(f"law = {self.law!r}: expected one of {', '.join(LAWS)}")
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy = {self.strategy!r}: expected one of {', '.join(STRATEGIES)}")
        if self.strategy == "single_inverter" and self.law == "dtc":
            raise ValueError("strategy = 'single_inverter' with law = 'dtc': one inverter feeding all "
                             "machines in parallel cannot control each machine's flux and torque; "
                             "use law = vhz_open or vhz_closed, or another strategy")
        if self.modulation not in ("sinusoidal", "pwm"):
            raise ValueError(f"modulation = {self.modulation!r}: expected sinusoidal or pwm")
        positive = ("f_s", "torque_limit_ratio", "flux_reference_ratio", "flux_band_ratio",
                    "torque_band_ratio", "slip_limit_ratio", "current_limit_ratio", "speed_bandwidth",
                    "flux_estimator_crossover")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r}: must be in (0, inf)")
        for name in ("speed_kp", "speed_ki", "boost_ratio", "levelling_gain", "levelling_filter_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r}: must be in [0, inf)")
        if self.slip_limit_ratio > 1.0:
            raise ValueError(f"slip_limit_ratio = {self.slip_limit_ratio!r}: must be in (0, 1]")

    @property
    def T_s(self) -> float:
        """Sampling period [s]."""
        return 1.0 / self.f_s

    @classmethod
    def from_config(cls, cfg) -> "ControlParameters":
        c = cfg.control
        return cls(law=c.law, strategy=c.strategy, f_s=float(c.sampling_frequency),
                   speed_kp=float(c.speed_kp), speed_ki=float(c.speed_ki),
                   torque_limit_ratio=float(c.torque_limit_ratio),
                   flux_reference_ratio=float(c.flux_reference_ratio),
                   flux_band_ratio=float(c.flux_band_ratio), torque_band_ratio=float(c.torque_band_ratio),
                   boost_ratio=float(c.vhz_boost_ratio), slip_limit_ratio=float(c.slip_limit_ratio),
                   current_limit_ratio=float(c.current_limit_ratio),
                   speed_bandwidth=float(c.speed_bandwidth),
                   flux_estimator_crossover=float(c.flux_estimator_crossover),
                   modulation=cfg.inverter.modulation, setpoint=SetpointRamp.from_config(cfg),
                   levelling_gain=float(c.levelling_gain), levelling_filter_time=float(c.levelling_filter_time))


@dataclass(frozen=True)
class DrivePlant:
    """What the controller drives and is tuned for (SI units); `salacia.geometrybuilder`
    builds it from the model (`salacia.geometrybuilder.drive_plant`).

    Attributes
    ----------
    machine : salacia.drives.machine.MachineParameters
        The machines' (and the controller's) equivalent circuit.
    sheet : salacia.drives.machine.DataSheet
        Their data sheet: the rated point the limits and the flux reference refer to.
    n_chords, n_levels : int
        Pinion array of the vessel (n_chords, n_levels, 2): n_machines = 2 n_chords n_levels.
    gear_ratio : float
        n_g [-].
    r_pinion : float
        Pinion pitch radius r_p [m].
    J_pinion : float
        Pinion (and output stage) inertia [kg m²].
    m_legs : float
        Steel mass of the vessel's legs, shared by its pinions [kg].
    leg_xy : tuple of (x, y)
        The legs' axes on the hull [m]: the legs the chords belong to (``n_chords / n_legs``
        each) and the levelling loop's lever arms.
    """

    machine: object
    sheet: object
    n_chords: int
    n_levels: int
    gear_ratio: float
    r_pinion: float
    J_pinion: float
    m_legs: float
    leg_xy: tuple = ((0.0, 0.0),)

    def __post_init__(self):
        check_range("DrivePlant.gear_ratio", self.gear_ratio, 0.0, lo_open=True)
        check_range("DrivePlant.r_pinion", self.r_pinion, 0.0, lo_open=True, unit="m")
        check_range("DrivePlant.J_pinion", self.J_pinion, 0.0, unit="kg m^2")
        check_range("DrivePlant.m_legs", self.m_legs, 0.0, unit="kg")
        if self.n_chords < 1 or self.n_levels < 1 or self.n_chords % len(self.leg_xy):
            raise ValueError(f"n_chords = {self.n_chords}, n_levels = {self.n_levels} for {len(self.leg_xy)} "
                             f"leg(s): need >= 1 of each and the same number of chords on every leg")

    @property
    def n_machines(self) -> int:
        return 2 * int(self.n_chords) * int(self.n_levels)

    @property
    def J_eq(self) -> float:
        """Inertia seen by one machine [kg m²]: its rotor, and the pinion and its share of the
        legs' mass reflected through the gear, J + J_p/n_g² + (m_legs/n) r_p²/n_g²."""
        ng = self.gear_ratio
        return (float(self.machine.J) + self.J_pinion / ng ** 2
                + self.m_legs / self.n_machines * self.r_pinion ** 2 / ng ** 2)


@dataclass(frozen=True)
class ControllerMachineModel:
    """The controller's model of its machines as (n,) arrays (one entry per machine), SI: what
    the estimator and the V/Hz design assume (the plant's own circuit is `salacia.plant.MachineArrays`).

    ``R_s, R_r`` [Ω], ``L_s, L_r, L_m`` [H], ``pole_pairs`` [-].
    """

    R_s: np.ndarray
    R_r: np.ndarray
    L_s: np.ndarray
    L_r: np.ndarray
    L_m: np.ndarray
    pole_pairs: np.ndarray

    @classmethod
    def from_parameters(cls, params, n_machines: int) -> "ControllerMachineModel":
        """Broadcast a `salacia.drives.machine.MachineParameters` (scalars or (n,) fields) to n machines."""
        def arr(x):
            return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (n_machines,)))
        return cls(arr(params.R_s), arr(params.R_r), arr(params.L_s), arr(params.L_r), arr(params.L_m),
                   arr(params.pole_pairs))

    def kernel_args(self):
        """``(R_s, R_r, L_s, L_r, L_m, pole_pairs)`` as the kernels take them."""
        return self.R_s, self.R_r, self.L_s, self.L_r, self.L_m, self.pole_pairs


@dataclass(frozen=True)
class ControllerDesign:
    """Quantities derived once from the config, the machine and the drivetrain (SI).

    Attributes
    ----------
    tau_rated : float
        Rated torque P_n/ω_m,n [N m] (data sheet).
    omega_e_rated : float
        Rated electrical angular frequency [rad/s].
    u_rated : float
        Rated voltage space-vector amplitude √(2/3) V_ll,n [V].
    lambda_rated : float
        Stator flux magnitude at the rated point (equivalent circuit) [Wb].
    lambda_ref, lambda_band, tau_band, tau_limit : float
        DTC flux reference [Wb], full flux band [Wb], full torque band [N m], torque limit [N m]
        (``torqueLimitRatio`` τ_n, or the torque at the current limit if lower).
    i_limit : float
        Stator current limit, space-vector amplitude = phase peak [A].
    J_eq : float
        Inertia seen by one speed loop per machine [kg m²].
    alpha_speed : float
        Speed-loop bandwidth α_s [rad/s].
    k_p, k_i : float
        Speed PI gains at the rotor [N m s/rad], [N m/rad].
    K_slip : float
        Small-slip torque constant ∂τ/∂ω_sl at rated voltage and frequency [N m s/rad].
    omega_slip_max : float
        vhz_closed slip-frequency clamp [rad/s] (``slipLimitRatio`` × breakdown slip, or the
        slip at the current limit if lower).
    omega_c : float
        Flux-estimator crossover [rad/s].
    gear_ratio, r_pinion : float
        n_g [-], r_p [m]: rotor speed ω_m = n_g v / r_p.
    """

    tau_rated: float
    omega_e_rated: float
    u_rated: float
    lambda_rated: float
    lambda_ref: float
    lambda_band: float
    tau_band: float
    tau_limit: float
    i_limit: float
    J_eq: float
    alpha_speed: float
    k_p: float
    k_i: float
    K_slip: float
    omega_slip_max: float
    omega_c: float
    gear_ratio: float
    r_pinion: float


@dataclass
class Measurement:
    """What the controller measures at a sample instant.

    Attributes
    ----------
    omega_m : (n,) array
        Rotor mechanical speeds [rad/s] (encoders), positive lowering.
    i_s_ab : (n, 2) array
        Stator currents [A], αβ.
    v_dc : float
        DC-link voltage [V].
    leg_speed_setpoint : float or None
        Leg speed setpoint [m/s], positive lowering; None: the controller's `SetpointRamp`.
    hull_q : (6,) array or None
        Hull displacement [m, rad] (inclinometers and heave), for the levelling loop.
    """

    omega_m: np.ndarray
    i_s_ab: np.ndarray
    v_dc: float
    leg_speed_setpoint: float | None = None
    hull_q: np.ndarray | None = None


@dataclass
class Command:
    """Controller output held from t_k to t_k+1, with diagnostics.

    Attributes
    ----------
    u0_s_ab : (n, 2) array
        Stator voltage at t_k [V]; over the hold u(t) = u0 e^{jω_u (t − t_k)}.
    omega_u : (n,) array
        Rotation rate of the held voltage [rad/s] (0: switching state; ω_e: ideal sine).
    switching_state : (n, 3) int8 array
        Inverter leg states (a, b, c), −1 for an ideal sinusoidal output.
    tau_ref : (n,) array
        Torque reference (dtc), torque-equivalent speed-PI output K_sl ω_sl (vhz_closed),
        NaN (vhz_open) [N m].
    tau_hat : (n,) array
        Estimated torque (dtc; NaN otherwise) [N m].
    lambda_s_hat_ab : (n, 2) array
        Estimated stator flux (dtc; NaN otherwise) [Wb].
    sector : (n,) int8 array
        Flux sector 0..5 (dtc; −1 otherwise).
    omega_e : (n,) array
        Electrical frequency: commanded (V/Hz) or estimated rotor-flux speed (dtc) [rad/s].
    omega_m_ref : (n,) array
        Rotor speed reference n_g v*/r_p [rad/s].
    n_switched : (n,) int array
        Inverter legs switched at this sample (0 for the ideal sine).
    leg_speed_setpoint : float
        v* [m/s].
    shared_inverter : bool
        True: one inverter feeds all machines in parallel (all rows equal).
    """

    u0_s_ab: np.ndarray
    omega_u: np.ndarray
    switching_state: np.ndarray
    tau_ref: np.ndarray
    tau_hat: np.ndarray
    lambda_s_hat_ab: np.ndarray
    sector: np.ndarray
    omega_e: np.ndarray
    omega_m_ref: np.ndarray
    n_switched: np.ndarray
    leg_speed_setpoint: float
    shared_inverter: bool = False


@dataclass
class InitialState:
    """Steady state of the machines for the initial setpoint (`initial_command`).

    Attributes
    ----------
    command : Command
        Command to hold from t0.
    omega_m : (n,) array
        Rotor speeds [rad/s].
    lambda_s_ab, lambda_r_ab : (n, 2) arrays
        Machine flux linkages at t0 [Wb] (plant initial state).
    i_s_ab : (n, 2) array
        Stator currents at t0 [A].
    tau_m : (n,) array
        Electromagnetic torques of this steady state [N m]: the group mean of the
        requested torques (one frequency or torque reference per group).
    """

    command: Command
    omega_m: np.ndarray
    lambda_s_ab: np.ndarray
    lambda_r_ab: np.ndarray
    i_s_ab: np.ndarray
    tau_m: np.ndarray


# =========================================================================== groups


def group_index(strategy: str, n_chords: int, n_levels: int, n_legs: int = 1) -> np.ndarray:
    """Speed-loop group of every machine, shape (n_machines,) = (n_chords·n_levels·2,).

    Machine ``m = (chord * n_levels + level) * 2 + side`` (C order of the pinion array
    (n_chords, n_levels, 2)), the chords of all ``n_legs`` legs in leg order (leg k holds
    chords ``k n_chords/n_legs ...``).  ``single_inverter`` and ``common_vessel``: one
    group (0); ``common_leg``: group = leg; ``common_chord``: group = chord;
    ``individual``: group = m.
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy = {strategy!r}: expected one of {', '.join(STRATEGIES)}")
    for name, value in (("n_chords", n_chords), ("n_levels", n_levels)):
        if int(value) != value or value < 1:
            raise ValueError(f"{name} = {value!r}: must be an integer >= 1")
    if int(n_legs) != n_legs or n_legs < 1 or int(n_chords) % int(n_legs):
        raise ValueError(f"n_legs = {n_legs!r}: must be an integer >= 1 dividing n_chords = {n_chords}")
    n = int(n_chords) * int(n_levels) * 2
    m = np.arange(n, dtype=np.int64)
    if strategy in ("single_inverter", "common_vessel"):
        return np.zeros(n, dtype=np.int64)
    if strategy == "common_leg":
        return m // (n // int(n_legs))
    if strategy == "common_chord":
        return m // (2 * int(n_levels))
    return m


def group_averaging_matrix(group) -> np.ndarray:
    """(n, n) matrix A with ``A @ x`` = mean of x over each machine's group, per machine."""
    group = np.asarray(group, dtype=np.int64)
    same = (group[:, None] == group[None, :]).astype(float)
    return np.ascontiguousarray(same / same.sum(axis=1, keepdims=True))


# =========================================================================== steady state
# Phasors of the T-equivalent circuit, vectorised over machines with their own frequency
# (salacia.drives.machine.steady_state takes one supply); the tests check the two agree.


def _phasors(u, omega_e, omega_sl, ma: ControllerMachineModel):
    """Steady-state phasors for voltage phasor u, frequency ω_e and slip frequency ω_sl.

    Synchronous frame, d/dt → jω_e in eq. 4.3: ``u = R_s i_s + jω_e λ_s``,
    ``0 = R_r i_r + jω_sl λ_r``.  Returns (i_s, i_r, λ_s, λ_r, τ) as complex/real arrays.
    """
    a = ma.R_s + 1j * omega_e * ma.L_s
    b = 1j * omega_e * ma.L_m
    c = 1j * omega_sl * ma.L_m
    d = ma.R_r + 1j * omega_sl * ma.L_r
    det = a * d - b * c
    i_s = d * u / det
    i_r = -c * u / det
    lam_s = ma.L_s * i_s + ma.L_m * i_r
    lam_r = ma.L_m * i_s + ma.L_r * i_r
    tau = 1.5 * ma.pole_pairs * np.imag(np.conj(lam_s) * i_s)
    return i_s, i_r, lam_s, lam_r, tau


def flux_held_steady_state(lambda_s, omega_sl, ma: ControllerMachineModel):
    """Steady state at stator flux amplitude ``lambda_s`` [Wb] and slip frequency ``omega_sl``
    [rad/s], whatever the rotor speed: ``|i_s|`` [A] (phase peak) and torque τ [N m].

    Rotor equations in the synchronous frame (eq. 4.3): ``0 = R_r i_r + jω_sl λ_r``,
    ``λ_r = L_m i_s + L_r i_r``, so ``λ_s = i_s [σL_s + (L_m²/L_r)/(1 + jω_sl τ_r)]`` with
    τ_r = L_r/R_r; τ = 3/2 p Im(λ_s* i_s).  |i_s| grows monotonically with |ω_sl| from
    λ_s/L_s to λ_s/(σL_s): a DTC drive holding the flux draws the current its torque needs
    at any speed, a locked rotor included.
    """
    sigma_ls = ma.L_s - ma.L_m ** 2 / ma.L_r
    z = sigma_ls + (ma.L_m ** 2 / ma.L_r) / (1.0 + 1j * omega_sl * ma.L_r / ma.R_r)
    i_s = lambda_s / z
    return np.abs(i_s), 1.5 * ma.pole_pairs * np.imag(np.conj(lambda_s) * i_s)


def current_limited_slip(i_limit, lambda_s, ma: ControllerMachineModel):
    """Slip frequency [rad/s] at which the stator current amplitude reaches ``i_limit`` [A]
    with the stator flux held at ``lambda_s`` [Wb] (`flux_held_steady_state`), capped at the
    slip of the largest torque (beyond it more current gives less torque)."""
    w_peak = ma.R_r / (ma.L_r * (1.0 - ma.L_m ** 2 / (ma.L_s * ma.L_r)))  # maximum torque at 1/(σ τ_r)
    if flux_held_steady_state(lambda_s, w_peak, ma)[0][0] <= i_limit:
        return w_peak
    w = _bisect(lambda x: flux_held_steady_state(lambda_s, x, ma)[0] - i_limit, np.zeros(1), np.full(1, w_peak))
    return float(w[0])


def _breakdown_slip_frequency(omega_e, ma: ControllerMachineModel):
    """Motoring breakdown slip frequency s_max ω_e [rad/s] (Thévenin, as `machine.breakdown`)."""
    w = np.maximum(np.abs(omega_e), 1e-3)
    z_s = ma.R_s + 1j * w * (ma.L_s - ma.L_m)
    z_m = 1j * w * ma.L_m
    z_th = z_s * z_m / (z_s + z_m)
    return ma.R_r * w / np.hypot(z_th.real, z_th.imag + w * (ma.L_r - ma.L_m))


def _bisect(f, lo, hi, iterations=100):
    """Vectorised bisection for f(x) = 0 with a sign change on [lo, hi] elementwise.

    The bracket is kept by comparing with the sign of f(hi) (not f(lo)): a root at ``lo``
    itself (f(lo) = ±1e-13 for a zero torque) then converges to lo instead of hi.
    """
    f_hi = f(hi)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f_mid = f(mid)
        towards_hi = np.sign(f_mid) == np.sign(f_hi)
        hi = np.where(towards_hi, mid, hi)
        f_hi = np.where(towards_hi, f_mid, f_hi)
        lo = np.where(towards_hi, lo, mid)
    return 0.5 * (lo + hi)


def _ab(z):
    out = np.empty((np.size(z), 2))
    out[:, 0] = np.real(z)
    out[:, 1] = np.imag(z)
    return out


# =========================================================================== controllers


class _Controller:
    """Common part: groups, setpoint, speed reference, measurement checks, compiled kernels."""

    law = ""

    def __init__(self, params: ControlParameters, design: ControllerDesign, machines: ControllerMachineModel,
                 n_chords: int, n_levels: int, inverter_tables, levelling: LevellingArgs | None = None):
        self.params = params
        self.design = design
        self.machines = machines
        self.n_chords = int(n_chords)
        self.n_levels = int(n_levels)
        n_legs = 1 if levelling is None else levelling.leg_xy.shape[0]
        self.group = group_index(params.strategy, n_chords, n_levels, n_legs)
        self.n_machines = self.group.size
        if machines.R_s.shape != (self.n_machines,):
            raise ValueError(f"machine arrays shaped {machines.R_s.shape}: expected ({self.n_machines},)")
        self.averaging = group_averaging_matrix(self.group)
        self.n_groups = int(self.group.max()) + 1
        self.active_state, self.zero_low, self.zero_high, self.state_u_unit_ab, self.state_bits = inverter_tables
        self.T_s = params.T_s
        self.shared_inverter = params.strategy == "single_inverter"
        self._t_prev = None
        self._w_per_v = design.gear_ratio / design.r_pinion
        self._v_set = float(params.setpoint.v_set)
        self._t_ramp = float(params.setpoint.t_ramp)
        self._kernels = compiled_sample_kernels()
        if levelling is None:
            levelling = LevellingArgs(0.0, np.zeros((1, 2)), np.zeros(self.n_machines, dtype=np.int64), 1.0,
                                      np.zeros(2))
        self.levelling = levelling

    def speed_reference(self, v_leg: float, meas: Measurement) -> np.ndarray:
        """ω_m* of every machine [rad/s]: n_g/r_p × (v* + the levelling loop's correction of
        its leg, `levelling_correction`, from the measured hull attitude through the
        inclinometer filter `filtered_attitude`, one step per sample)."""
        lv = self.levelling
        v = np.full(self.n_machines, float(v_leg))
        if lv.gain > 0.0 and meas.hull_q is not None:
            q_f = filtered_attitude(lv.attitude, np.asarray(meas.hull_q, dtype=float), lv.alpha)
            v = v + levelling_correction(q_f, float(v_leg), lv.gain, lv.leg_xy,
                                         lv.machine_leg)
        return self._w_per_v * v

    # ---------------------------------------------------------------- helpers
    def leg_speed_setpoint(self, t: float, meas: Measurement | None = None) -> float:
        """v*(t) [m/s]: the measurement's, if it carries one, else the ramp."""
        if meas is not None and meas.leg_speed_setpoint is not None:
            return float(meas.leg_speed_setpoint)
        return setpoint_ramp(float(t), self._v_set, self._t_ramp)

    def omega_m_ref(self, v_leg: float) -> float:
        """Rotor speed reference ω_m* = n_g v*/r_p [rad/s]."""
        return self._w_per_v * v_leg

    def _measured(self, meas: Measurement):
        """(ω_m, i_s_ab, v_dc) as contiguous float64 arrays, checked (cheap: once per sample)."""
        n = self.n_machines
        omega_m = np.ascontiguousarray(meas.omega_m, dtype=np.float64)
        i_s = np.ascontiguousarray(meas.i_s_ab, dtype=np.float64)
        if omega_m.shape != (n,) or i_s.shape != (n, 2):
            raise ValueError(f"measurement omega_m shaped {omega_m.shape}, i_s_ab {i_s.shape}: "
                             f"expected ({n},) and ({n}, 2)")
        v_dc = float(meas.v_dc)
        if not (v_dc > 0.0):
            raise ValueError(f"measurement v_dc = {meas.v_dc!r}: must be in (0, inf) V")
        return omega_m, i_s, v_dc

    def advance_clock(self, t_k: float) -> None:
        """Record ``t_k`` as the last sample (after a compiled loop sampled up to it)."""
        self._t_prev = float(t_k)

    def _dt(self, t_k: float) -> float:
        if self._t_prev is None:
            raise RuntimeError("call initial_command(t0, ...) before sample()")
        dt = float(t_k) - self._t_prev
        if dt < 0.0:
            raise ValueError(f"sample at t = {t_k!r} s before the previous sample at {self._t_prev!r} s")
        return dt

    def _group_torque(self, tau_m0) -> np.ndarray:
        tau = np.broadcast_to(np.asarray(tau_m0, dtype=float), (self.n_machines,))
        if not np.all(np.isfinite(tau)):
            raise ValueError(f"tau_m0 = {tau_m0!r}: must be finite torques [N m]")
        averaging = self.averaging if self.law != "vhz_open" else np.full((self.n_machines,) * 2,
                                                                          1.0 / self.n_machines)
        return group_mean(tau, averaging)

    def _constant(self, value, shape, dtype=float):
        """A read-only array shared by every command (diagnostics a law does not produce)."""
        out = np.full(shape, value, dtype=dtype)
        out.flags.writeable = False
        return out


class VhzController(_Controller):
    """V/Hz control, open (``vhz_open``) or slip-regulated closed loop (``vhz_closed``).

    Ideal sinusoidal output (as the thesis): the command is the voltage at t_k and its
    rotation rate ω_e; with ``modulation = pwm`` the inverter realises it by carrier PWM and
    the amplitude is limited to v_DC/2 instead of v_DC/√3.  State between samples
    (``_state`` (n, VHZ_F_SIZE)): voltage angle, its rotation rate, speed-PI integral.  The DTC-only
    fields of the command (τ̂, λ̂, sector, switching state, legs switched) are shared
    read-only constants (NaN, −1, 0).
    """

    def __init__(self, params, design, machines, n_chords, n_levels, inverter_tables, levelling=None):
        super().__init__(params, design, machines, n_chords, n_levels, inverter_tables, levelling)
        self.law = params.law
        self.modulation_index_max = linear_modulation_index(params.modulation)
        n = self.n_machines
        self._state = np.zeros((n, VHZ_F_SIZE))
        self._y_max = design.K_slip * design.omega_slip_max
        self._design_vec = np.empty(VHZ_DESIGN_SIZE)
        self._design_vec[VHZ_DESIGN_U_RATED] = design.u_rated
        self._design_vec[VHZ_DESIGN_OMEGA_E_RATED] = design.omega_e_rated
        self._design_vec[VHZ_DESIGN_BOOST] = params.boost_ratio
        self._design_vec[VHZ_DESIGN_M_MAX] = self.modulation_index_max
        self._design_vec[VHZ_DESIGN_K_P] = design.k_p
        self._design_vec[VHZ_DESIGN_K_I] = design.k_i
        self._design_vec[VHZ_DESIGN_Y_LIMIT] = self._y_max
        self._design_vec[VHZ_DESIGN_K_SLIP] = design.K_slip
        self._closed = self.law == "vhz_closed"
        self._pole_pairs = np.ascontiguousarray(machines.pole_pairs, dtype=float)
        self._nan_n = self._constant(np.nan, n)
        self._nan_n2 = self._constant(np.nan, (n, 2))
        self._sector = self._constant(-1, n, np.int8)
        self._bits = self._constant(-1, (n, 3), np.int8)
        self._switched = self._constant(0, n, np.int8)

    def _command(self, u0, out_f, v_leg):
        return Command(u0_s_ab=u0, omega_u=out_f[VHZ_OUT_OMEGA_U], switching_state=self._bits,
                       tau_ref=out_f[VHZ_OUT_TAU_REF], tau_hat=self._nan_n, lambda_s_hat_ab=self._nan_n2,
                       sector=self._sector, omega_e=out_f[VHZ_OUT_OMEGA_E],
                       omega_m_ref=out_f[VHZ_OUT_OMEGA_M_REF], n_switched=self._switched,
                       leg_speed_setpoint=v_leg, shared_inverter=self.shared_inverter)

    def loop_arguments(self) -> "VhzLoopArgs":
        """For a compiled simulation loop (`salacia.triton` fast path): the arguments of
        `vhz_sample_kernel` and the setpoint ramp (`VhzLoopArgs`); ``state_f`` is the
        controller's own (updated in place)."""
        return VhzLoopArgs(self._state, self._closed, self._design_vec, self._pole_pairs, self.averaging,
                           self._v_set, self._t_ramp, self._w_per_v, self.levelling)

    def sample(self, t_k: float, meas: Measurement) -> Command:
        """Command at t_k from the measurement (speeds used by ``vhz_closed`` only)."""
        omega_m, _, v_dc = self._measured(meas)
        dt = self._dt(t_k)
        v_leg = self.leg_speed_setpoint(t_k, meas)
        u0, out_f = self._kernels["vhz"](self._state, omega_m, self._closed, self.speed_reference(v_leg, meas), dt,
                                         v_dc,
                                         self._design_vec, self._pole_pairs, self.averaging)
        self._t_prev = float(t_k)
        return self._command(u0, out_f, v_leg)

    def initial_command(self, t0: float, tau_m0, v_dc: float) -> InitialState:
        """Steady state at t0 for the setpoint v*(t0) with electromagnetic torques ``tau_m0``.

        ``vhz_open``: the frequency is fixed by the setpoint, the speed follows from the
        slip that carries the leg-mean torque.  ``vhz_closed``: the speed equals the
        reference and the slip frequency (and the PI integral) carries the group-mean
        torque.  The voltage angle is 0 at t0.  Raises ValueError if a torque is beyond
        breakdown or beyond the slip clamp.
        """
        if not (v_dc > 0.0):
            raise ValueError(f"v_dc = {v_dc!r}: must be in (0, inf) V")
        d, ma = self.design, self.machines
        pp = ma.pole_pairs
        n = self.n_machines
        tau = self._group_torque(tau_m0)
        v_leg = self.params.setpoint(t0)
        w_ref = self.omega_m_ref(v_leg)
        u_max = linear_range_amplitude(v_dc, self.modulation_index_max)
        sign = np.where(tau >= 0.0, 1.0, -1.0)

        if self.law == "vhz_open":
            omega_e = np.full(n, pp * w_ref, dtype=float)
            amp = vhz_amplitude(omega_e, d.u_rated, d.omega_e_rated, self.params.boost_ratio, u_max)
            hi = sign * 0.999 * _breakdown_slip_frequency(omega_e, ma)

            def torque_at(w_sl):
                return _phasors(amp + 0j, omega_e, w_sl, ma)[4]
        else:
            w_bd = _breakdown_slip_frequency(pp * w_ref, ma)
            hi = sign * np.minimum(0.999 * w_bd, d.omega_slip_max)

            def torque_at(w_sl):
                w_e = pp * w_ref + w_sl
                a = vhz_amplitude(w_e, d.u_rated, d.omega_e_rated, self.params.boost_ratio, u_max)
                return _phasors(a + 0j, w_e, w_sl, ma)[4]

        reach = torque_at(hi)
        short = np.abs(reach) < np.abs(tau)
        if np.any(short):
            k = int(np.flatnonzero(short)[0])
            raise ValueError(f"tau_m0 = {tau[k]:.6g} N m (machine {k}, group mean) exceeds what {self.law} "
                             f"can hold at the initial setpoint: at most {abs(reach[k]):.6g} N m "
                             f"(breakdown or slip clamp)")
        w_sl = _bisect(lambda w: torque_at(w) - tau, np.zeros(n), hi)
        if self.law == "vhz_open":
            omega_m = (omega_e - w_sl) / pp
            integral = np.zeros(n)
        else:
            omega_m = np.full(n, w_ref, dtype=float)
            omega_e = pp * w_ref + w_sl
            integral = d.K_slip * w_sl
        amp = vhz_amplitude(omega_e, d.u_rated, d.omega_e_rated, self.params.boost_ratio, u_max)
        i_s, _, lam_s, lam_r, tau_ss = _phasors(amp + 0j, omega_e, w_sl, ma)
        # the command at t0: angle 0, frequency ω_e, PI integral carrying the slip
        self._state[:, VHZ_F_THETA_U] = 0.0
        self._state[:, VHZ_F_OMEGA_U] = omega_e
        self._state[:, VHZ_F_INTEGRAL] = integral
        u0 = vhz_kernel(np.zeros(n), omega_e, d.u_rated, d.omega_e_rated, self.params.boost_ratio, u_max)
        out_f = np.empty((VHZ_OUT_F_SIZE, n))
        out_f[VHZ_OUT_OMEGA_U] = omega_e
        out_f[VHZ_OUT_OMEGA_E] = omega_e
        out_f[VHZ_OUT_TAU_REF] = integral if self._closed else np.nan
        out_f[VHZ_OUT_OMEGA_M_REF] = w_ref
        self._t_prev = float(t0)
        return InitialState(command=self._command(u0, out_f, v_leg), omega_m=omega_m, lambda_s_ab=_ab(lam_s),
                            lambda_r_ab=_ab(lam_r), i_s_ab=_ab(i_s), tau_m=tau_ss)


class DtcController(_Controller):
    """Takahashi–Noguchi DTC, one inverter per machine, speed PI per group.

    State between samples (packed, see `dtc_sample_kernel`): estimated stator flux,
    current-model rotor flux, the held voltage and the previous current (for the
    trapezoidal voltage model), the speed-PI integrals; comparator outputs and switching
    states.  Ideal (delay-free) sampling: the voltage chosen from the measurement at t_k
    is applied from t_k.
    """

    law = "dtc"

    def __init__(self, params, design, machines, n_chords, n_levels, inverter_tables, levelling=None):
        super().__init__(params, design, machines, n_chords, n_levels, inverter_tables, levelling)
        n = self.n_machines
        self.table_flat = np.ascontiguousarray(takahashi_table().reshape(-1))
        self._lookup = np.empty(LOOKUP_SIZE, dtype=np.int64)
        self._lookup[LOOKUP_TABLE:LOOKUP_ACTIVE] = self.table_flat
        self._lookup[LOOKUP_ACTIVE:LOOKUP_ZERO_LOW] = np.asarray(self.active_state, dtype=np.int64)
        self._lookup[LOOKUP_ZERO_LOW] = self.zero_low
        self._lookup[LOOKUP_ZERO_HIGH] = self.zero_high
        self._state_f = np.zeros((n, DTC_F_SIZE))
        self._state_i = np.zeros((n, DTC_I_SIZE), dtype=np.int64)
        self._state_i[:, DTC_I_D_LAMBDA] = 1
        self._design_vec = np.empty(DTC_DESIGN_SIZE)
        self._design_vec[DTC_DESIGN_LAMBDA_REF] = design.lambda_ref
        self._design_vec[DTC_DESIGN_LAMBDA_BAND] = design.lambda_band
        self._design_vec[DTC_DESIGN_TAU_BAND] = design.tau_band
        self._design_vec[DTC_DESIGN_OMEGA_C] = design.omega_c
        self._design_vec[DTC_DESIGN_K_P] = design.k_p
        self._design_vec[DTC_DESIGN_K_I] = design.k_i
        self._design_vec[DTC_DESIGN_TAU_LIMIT] = design.tau_limit
        self._machine = np.empty((MACHINE_SIZE, n))
        self._machine[MACHINE_R_S] = machines.R_s
        self._machine[MACHINE_R_R] = machines.R_r
        self._machine[MACHINE_L_S] = machines.L_s
        self._machine[MACHINE_L_R] = machines.L_r
        self._machine[MACHINE_L_M] = machines.L_m
        self._machine[MACHINE_POLE_PAIRS] = machines.pole_pairs
        self._no_tau = np.zeros(n)

    @property
    def lambda_s_hat_ab(self) -> np.ndarray:
        """Estimated stator flux after the last sample [Wb], (n, 2) copy."""
        return self._state_f[:, DTC_F_LAMBDA_S_HAT:DTC_F_LAMBDA_S_HAT + 2].copy()

    @property
    def speed_integral(self) -> np.ndarray:
        """Speed-PI integral states [N m], (n,) copy."""
        return self._state_f[:, DTC_F_INTEGRAL].copy()

    def _run(self, t_k, meas, tau_ext, use_speed_loop):
        omega_m, i_s, v_dc = self._measured(meas)
        dt = self._dt(t_k)
        v_leg = self.leg_speed_setpoint(t_k, meas)
        u_ab, lam, out_f, out_i, bits = self._kernels["dtc"](
            self._state_f, self._state_i, i_s, omega_m, tau_ext, use_speed_loop, self.speed_reference(v_leg, meas),
            dt, v_dc,
            self._design_vec, self._machine, self.averaging, self._lookup, self.state_bits, self.state_u_unit_ab)
        self._t_prev = float(t_k)
        return Command(u0_s_ab=u_ab, omega_u=np.zeros(self.n_machines), switching_state=bits,
                       tau_ref=out_f[DTC_OUT_TAU_REF], tau_hat=out_f[DTC_OUT_TAU_HAT], lambda_s_hat_ab=lam,
                       sector=out_i[DTC_OUT_SECTOR], omega_e=out_f[DTC_OUT_OMEGA_E],
                       omega_m_ref=out_f[DTC_OUT_OMEGA_M_REF], n_switched=out_i[DTC_OUT_N_SWITCHED],
                       leg_speed_setpoint=v_leg, shared_inverter=False)

    def sample(self, t_k: float, meas: Measurement) -> Command:
        """Speed loop then DTC inner loop at t_k."""
        return self._run(t_k, meas, self._no_tau, True)

    def loop_arguments(self) -> "DtcLoopArgs":
        """For a compiled simulation loop that samples without returning to Python
        (`salacia.triton` fast path): the arguments of the compiled `dtc_sample_kernel` and
        the setpoint ramp (`DtcLoopArgs`); the state arrays are the controller's own
        (updated in place by `_dtc_sample_loop`).  Call `advance_clock` with the last sample
        time afterwards."""
        return DtcLoopArgs(self._state_f, self._state_i, self._design_vec, self._machine, self.averaging,
                           self._lookup, np.ascontiguousarray(self.state_bits),
                           np.ascontiguousarray(self.state_u_unit_ab), self._v_set, self._t_ramp, self._w_per_v,
                           self.levelling, dtc_work(self.averaging))

    def sample_torque(self, t_k: float, meas: Measurement, tau_ref) -> Command:
        """DTC inner loop only, with an external torque reference ``tau_ref`` (n,) [N m]."""
        tau_ref = np.ascontiguousarray(np.broadcast_to(np.asarray(tau_ref, dtype=np.float64), (self.n_machines,)))
        return self._run(t_k, meas, tau_ref, False)

    def initial_command(self, t0: float, tau_m0, v_dc: float) -> InitialState:
        """Sinusoidal steady state at t0: speed = reference, |λ_s| = λ*, torque = group mean.

        With the stator flux magnitude held, τ = k x/(1 + x²), x = ω_sl σL_r/R_r,
        k = 3/2 · p/2 · L_m² |λ_s|²/(L_s (L_s L_r − L_m²)) (from eq. 4.3-4.5 in steady
        state); the stable root x = (k − √(k² − 4τ²))/(2τ).  Raises ValueError beyond the
        constant-flux pull-out torque k/2 or the torque limit.
        """
        if not (v_dc > 0.0):
            raise ValueError(f"v_dc = {v_dc!r}: must be in (0, inf) V")
        d, ma = self.design, self.machines
        n = self.n_machines
        tau = self._group_torque(tau_m0)
        big = np.abs(tau) > d.tau_limit
        if np.any(big):
            k = int(np.flatnonzero(big)[0])
            raise ValueError(f"tau_m0 = {tau[k]:.6g} N m (machine {k}, group mean): beyond the torque "
                             f"limit ±{d.tau_limit:.6g} N m (torqueLimitRatio x rated torque)")
        D = ma.L_s * ma.L_r - ma.L_m ** 2
        k_t = 1.5 * ma.pole_pairs * ma.L_m ** 2 * d.lambda_ref ** 2 / (ma.L_s * D)
        if np.any(np.abs(tau) >= 0.5 * k_t):
            k = int(np.flatnonzero(np.abs(tau) >= 0.5 * k_t)[0])
            raise ValueError(f"tau_m0 = {tau[k]:.6g} N m (machine {k}): beyond the pull-out torque "
                             f"{0.5 * k_t[k]:.6g} N m at the flux reference {d.lambda_ref:.6g} Wb")
        safe = np.where(tau == 0.0, 1.0, tau)
        x = np.where(tau == 0.0, 0.0, (k_t - np.sqrt(k_t ** 2 - 4.0 * tau ** 2)) / (2.0 * safe))
        v_leg = self.params.setpoint(t0)
        w_ref = self.omega_m_ref(v_leg)
        omega_m = np.full(n, w_ref, dtype=float)
        lam_s = np.full(n, d.lambda_ref + 0j)
        lam_r = (ma.L_m / ma.L_s) * lam_s / (1.0 + 1j * x)
        i_s = (ma.L_r * lam_s - ma.L_m * lam_r) / D
        tau_ss = 1.5 * ma.pole_pairs * np.imag(np.conj(lam_s) * i_s)
        # controller state: exact estimates, PI integral carrying the torque
        self._state_f[:, DTC_F_LAMBDA_S_HAT:DTC_F_LAMBDA_S_HAT + 2] = _ab(lam_s)
        self._state_f[:, DTC_F_LAMBDA_R:DTC_F_LAMBDA_R + 2] = _ab(lam_r)
        self._state_f[:, DTC_F_U_HELD:DTC_F_U_HELD + 2] = 0.0
        self._state_f[:, DTC_F_I_PREV:DTC_F_I_PREV + 2] = _ab(i_s)
        self._state_f[:, DTC_F_INTEGRAL] = tau
        self._state_i[:, DTC_I_D_LAMBDA] = 1
        self._state_i[:, DTC_I_D_TAU] = 0
        self._state_i[:, DTC_I_BITS:DTC_I_BITS + 3] = 0
        self._t_prev = float(t0)
        meas = Measurement(omega_m=omega_m, i_s_ab=_ab(i_s), v_dc=float(v_dc), leg_speed_setpoint=v_leg)
        cmd = self._run(float(t0), meas, np.ascontiguousarray(tau), False)
        return InitialState(command=cmd, omega_m=omega_m, lambda_s_ab=_ab(lam_s), lambda_r_ab=_ab(lam_r),
                            i_s_ab=_ab(i_s), tau_m=tau_ss)


# =========================================================================== factory


def design_controller(params: ControlParameters, plant: DrivePlant) -> ControllerDesign:
    """Derived quantities: rated point, flux reference, bands, limits, tuned gains, slip clamp,
    from the control parameters and the plant's data sheet, circuit and inertias."""
    from salacia.drives.machine import breakdown

    sheet, machine_params = plant.sheet, plant.machine
    gear_ratio, r_pinion = plant.gear_ratio, plant.r_pinion
    pp = 0.5 * sheet.poles
    omega_e_n = 2.0 * math.pi * sheet.rated_frequency
    omega_m_n = sheet.rated_speed_rpm * 2.0 * math.pi / 60.0
    tau_n = sheet.rated_power / omega_m_n
    u_n = _SQRT2_3 * sheet.rated_voltage
    ma1 = ControllerMachineModel.from_parameters(machine_params, 1)
    # rated stator flux: equivalent circuit at rated voltage, frequency and slip
    w_sl_n = np.array([omega_e_n - pp * omega_m_n])
    lam_s_n = abs(_phasors(np.array([u_n + 0j]), np.array([omega_e_n]), w_sl_n, ma1)[2][0])
    # small-slip torque constant ∂τ/∂ω_sl at rated voltage and frequency
    s_max, _ = breakdown(machine_params, sheet.rated_voltage, sheet.rated_frequency)
    delta = 1e-4 * s_max * omega_e_n
    K_slip = float(_phasors(np.array([u_n + 0j]), np.array([omega_e_n]), np.array([delta]), ma1)[4][0]) / delta
    # inertia seen per machine (rotor + pinion and leg reflected through the gearbox)
    J_eq = plant.J_eq
    alpha = 2.0 * math.pi * params.speed_bandwidth
    k_p = params.speed_kp if params.speed_kp > 0.0 else 2.0 * alpha * J_eq
    k_i = params.speed_ki if params.speed_ki > 0.0 else alpha ** 2 * J_eq
    lam_ref = params.flux_reference_ratio * lam_s_n
    # current limit: DTC holds λ_ref, so the current follows the torque at any speed (locked
    # rotor too); the torque and slip at the limit bound the torque limit and the slip clamp
    i_limit = params.current_limit_ratio * math.sqrt(2.0) * sheet.rated_current
    w_sl_i = current_limited_slip(i_limit, lam_ref, ma1)
    tau_i = float(flux_held_steady_state(lam_ref, w_sl_i, ma1)[1][0])
    w_sl_i_vhz = current_limited_slip(i_limit, lam_s_n, ma1)
    return ControllerDesign(
        tau_rated=tau_n, omega_e_rated=omega_e_n, u_rated=u_n, lambda_rated=lam_s_n, lambda_ref=lam_ref,
        lambda_band=params.flux_band_ratio * lam_ref, tau_band=params.torque_band_ratio * tau_n,
        tau_limit=min(params.torque_limit_ratio * tau_n, tau_i), i_limit=i_limit, J_eq=J_eq, alpha_speed=alpha,
        k_p=k_p, k_i=k_i, K_slip=K_slip, omega_slip_max=min(params.slip_limit_ratio * s_max * omega_e_n, w_sl_i_vhz),
        omega_c=2.0 * math.pi * params.flux_estimator_crossover, gear_ratio=float(gear_ratio),
        r_pinion=float(r_pinion))


def _inverter_tables():
    from salacia.drives.inverter import SWITCHING_STATES, switching_voltages_ab

    bits = np.asarray(SWITCHING_STATES, dtype=np.int64)
    active_state, zero_low, zero_high, unit = switching_tables(bits, switching_voltages_ab(1.0))
    return active_state, zero_low, zero_high, np.ascontiguousarray(unit), np.ascontiguousarray(bits)


def build_controller(params: ControlParameters, plant: DrivePlant):
    """The controller of the vessel's machines.

    Parameters
    ----------
    params : ControlParameters
        The law, strategy, gains, limits and setpoint (``[control]``).
    plant : DrivePlant
        The machines, the drivetrain and the legs it drives.

    Returns
    -------
    VhzController or DtcController
    """
    n_chords, n_levels, n_machines = int(plant.n_chords), int(plant.n_levels), plant.n_machines
    design = design_controller(params, plant)
    machines = ControllerMachineModel.from_parameters(plant.machine, n_machines)
    tables = _inverter_tables()
    cls = DtcController if params.law == "dtc" else VhzController
    leg_xy = np.ascontiguousarray(np.asarray(plant.leg_xy, dtype=float).reshape(-1, 2))
    machine_leg = np.arange(n_machines, dtype=np.int64) // (n_machines // leg_xy.shape[0])
    tau_f = params.levelling_filter_time
    alpha = 1.0 - math.exp(-params.T_s / tau_f) if tau_f > 0.0 else 1.0
    levelling = LevellingArgs(params.levelling_gain, leg_xy, machine_leg, alpha, np.zeros(2))
    ctl = cls(params, design, machines, n_chords, n_levels, tables, levelling)
    logger.info("controller %s/%s at %.0f Hz: k_p %.4g N m s/rad, k_i %.4g N m/rad, lambda* %.4g Wb",
                params.law, params.strategy, params.f_s, design.k_p, design.k_i, design.lambda_ref)
    return ctl
