"""The axis drives of a ``velocity`` command interface: how a leg follows a velocity command.

Two models, chosen by ``AxisLimits.axis_model`` (docs/plant.md, *Axis models*):

``first_order`` (today's; :class:`AxisModel`): a velocity loop with time constant tau, within
an acceleration and a velocity limit:

    a_k = clip((u_k - v_{k-1}) / tau, -a_max, a_max)
    v_k = clip(v_{k-1} + a_k T_s, -v_max, v_max)
    l_k = l_{k-1} + v_k T_s

(semi-implicit Euler; with tau >= T_s it is stable and tracks the continuous loop
to O(T_s/tau)). Values are per axis, arrays of shape (6,).

``second_order`` (:class:`SecondOrderAxisModel`): the two-mass model of a ball-screw feed drive
(Altintas, Verl, Brecher, Uriarte, Pritschow, "Machine tool feed drives", CIRP Annals 60(2), 2011,
§3). The motor side (rotor and screw inertia reflected to the nut's travel, mass m_m) is driven by
the drive's velocity-loop force; the load side (nut, strut, a share of the platform, m_l) is
coupled to it through the axial stiffness k of screw, nut and bearings, with damping c:

    m_m x_m'' = F - k (x_m - x_l) - c (v_m - v_l)
    m_l x_l'' =     k (x_m - x_l) + c (v_m - v_l)
    F_k = clip(K_v (clip(u_k, -v_max, v_max) - v_m(t_{k-1})), -F_max, F_max),  F_max = (m_m + m_l) a_max

The velocity loop samples the motor velocity once per T_s and holds its force over the tick
(a digital drive whose velocity loop runs at the servo period: the conservative end, a real drive's
loop is often faster). Between samples the mechanics are linear and integrated exactly: the state
(x_l, x_m - x_l, v_m, v_l) advances by the matrix exponential of the tick, computed once
(scipy.linalg.expm). The leg length (what sets the platform pose) is the load side x_l; the encoder
is a rotary encoder on the motor, so it reads the motor side x_m (a semi-closed loop, as on
ball-screw legs whose motor carries the encoder): the servo never sees the screw's deflection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexa_common.exceptions import InputError
from hexa_common.limits import AXIS_LIMITS, AXIS_MODELS, check_fields

#: N/µm -> kg/s² (N/m): the model's force unit is kg mm/s² (mN) and its lengths mm, so a
#: stiffness or a damping in SI (N/m, N s/m) is already in kg/s², kg/s.
N_PER_UM_TO_N_PER_M = 1e6


@dataclass(frozen=True)
class AxisLimits:
    """Drive parameters, per axis (the same for the six legs). The defaults are a stiff ball-screw
    leg of a milling hexapod; the second-order ones are derived in docs/plant.md (*Axis models*):
    a 20 mm lead screw of 32 mm diameter, 1 m between supports, a preloaded nut, a 3 kW servo motor."""

    tau_s: float = 0.002
    v_max_mm_s: float = 2000.0
    a_max_mm_s2: float = 30000.0
    axis_model: str = 'first_order'
    #: rotor + screw inertia reflected to the nut's travel: J (2 pi / lead)^2, J = 2e-3 kg m², lead 20 mm
    motor_mass_kg: float = 200.0
    #: nut, strut tube and a sixth of platform and spindle
    load_mass_kg: float = 30.0
    #: screw shaft A E / L (Ø 28 mm root, 1 m: 127 N/µm) in series with nut (~800) and bearings (~1000)
    stiffness_N_per_um: float = 100.0
    #: 5 % of critical damping of the axial mode: 2 * 0.05 * sqrt(k m_m m_l / (m_m + m_l))
    damping_Ns_per_m: float = 5000.0
    #: velocity-loop gain: (m_m + m_l) / 2 ms, the first-order model's tau on the whole moving mass
    velocity_gain_Ns_per_m: float = 115000.0

    def __post_init__(self):
        # the declared rows (hexa_common.limits.AXIS_LIMITS: positive, finite, ranged) also when
        # built directly, not only through SimConfig, the CLI or a node parameter; InputError is a
        # ValueError whose text is one line 'name=value: why'
        check_fields(self, AXIS_LIMITS)


def make_axis_model(limits: AxisLimits, T_s_s: float, lengths_mm):
    """The axis model ``limits.axis_model`` names, at rest at lengths_mm (6,)."""
    if limits.axis_model == 'first_order':
        return AxisModel(limits, T_s_s, lengths_mm)
    if limits.axis_model == 'second_order':
        return SecondOrderAxisModel(limits, T_s_s, lengths_mm)
    raise ValueError(f'axis_model must be one of {", ".join(AXIS_MODELS)}, got {limits.axis_model!r}')


class AxisModel:
    """Six first-order velocity loops integrating leg lengths."""

    def __init__(self, limits: AxisLimits, T_s_s: float, lengths_mm):
        if T_s_s > limits.tau_s:
            raise ValueError(
                f'axis time constant {limits.tau_s} s is shorter than T_s = {T_s_s} s: '
                'the discrete loop would be unstable'
            )
        self.limits = limits
        self.T_s_s = T_s_s
        self.length_mm = np.array(lengths_mm, dtype=float)
        self.velocity_mm_s = np.zeros_like(self.length_mm)

    def step(self, command_velocity_mm_s) -> np.ndarray:
        lim = self.limits
        accel = np.clip(
            (np.asarray(command_velocity_mm_s, dtype=float) - self.velocity_mm_s) / lim.tau_s,
            -lim.a_max_mm_s2,
            lim.a_max_mm_s2,
        )
        self.velocity_mm_s = np.clip(self.velocity_mm_s + accel * self.T_s_s, -lim.v_max_mm_s, lim.v_max_mm_s)
        self.length_mm = self.length_mm + self.velocity_mm_s * self.T_s_s
        return self.length_mm

    def move(self, command_velocity_mm_s) -> tuple[np.ndarray, np.ndarray]:
        """Rows of u (m, 6) are m ticks: (leg lengths, encoder-side positions), (m, 6) each; the
        encoder reads the leg itself. Compiled (hexa_plant.kernels.first_order_axes): the bits of
        step, tick after tick."""
        from hexa_plant import kernels

        u = np.ascontiguousarray(command_velocity_mm_s, dtype=float).reshape(-1, 6)
        out = np.empty((u.shape[0], 6))
        lim = self.limits
        length, velocity = self.length_mm.copy(), self.velocity_mm_s.copy()
        kernels.first_order_axes(
            float(lim.tau_s), float(lim.v_max_mm_s), float(lim.a_max_mm_s2), float(self.T_s_s), u, length, velocity, out
        )
        self.length_mm, self.velocity_mm_s = length, velocity
        return out, out


def second_order_matrices(limits: AxisLimits, T_s_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi (4, 4), Gamma (4,)): the exact one-tick map of the mechanics with the force held,
    s_k = Phi s_{k-1} + Gamma F_k, state s = (x_l, x_m - x_l, v_m, v_l) in mm and mm/s, F in kg mm/s².

    From expm([[A, B], [0, 0]] T_s) (Van Loan). Phi's first column is e_0 exactly: nothing depends
    on where the leg is, and writing it so keeps x_l's update a sum of small increments."""
    from scipy.linalg import expm

    m_m, m_l = limits.motor_mass_kg, limits.load_mass_kg
    k = limits.stiffness_N_per_um * N_PER_UM_TO_N_PER_M
    c = limits.damping_Ns_per_m
    M = np.zeros((5, 5))
    M[0, 3] = 1.0  # x_l' = v_l
    M[1, 2], M[1, 3] = 1.0, -1.0  # (x_m - x_l)' = v_m - v_l
    M[2, 1:4] = -k / m_m, -c / m_m, c / m_m
    M[3, 1:4] = k / m_l, c / m_l, -c / m_l
    M[2, 4] = 1.0 / m_m  # the force drives the motor side
    E = expm(M * T_s_s)
    Phi, Gamma = E[:4, :4].copy(), E[:4, 4].copy()
    Phi[:, 0] = (1.0, 0.0, 0.0, 0.0)
    return Phi, Gamma


def velocity_loop_radius(limits: AxisLimits, T_s_s: float) -> float:
    """Spectral radius of the sampled velocity loop (the closed-loop map of (x_m - x_l, v_m, v_l);
    the leg position itself is a free integrator): < 1 is stable."""
    Phi, Gamma = second_order_matrices(limits, T_s_s)
    closed = Phi[1:, 1:] - np.outer(Gamma[1:], [0.0, limits.velocity_gain_Ns_per_m, 0.0])
    return float(np.max(np.abs(np.linalg.eigvals(closed))))


class SecondOrderAxisModel:
    """Six two-mass ball-screw axes (module docstring), compiled (hexa_plant.kernels.second_order_axes)."""

    def __init__(self, limits: AxisLimits, T_s_s: float, lengths_mm):
        rho = velocity_loop_radius(limits, T_s_s)
        if not rho < 1.0:
            # a rigid mass under a velocity loop sampled at T_s is stable for K_v T_s / m_m < 2
            bound = 2.0 * limits.motor_mass_kg / T_s_s
            raise InputError(
                'velocity_gain_Ns_per_m',
                limits.velocity_gain_Ns_per_m,
                f'second-order axis: the velocity loop sampled at T_s = {T_s_s:g} s is unstable '
                f'(spectral radius {rho:.4g} >= 1): must be well below 2 motor_mass_kg / T_s = {bound:.4g}',
                ('T_s_s', 'motor_mass_kg'),
            )
        self.limits = limits
        self.T_s_s = T_s_s
        self.spectral_radius = rho
        self.Phi, self.Gamma = second_order_matrices(limits, T_s_s)
        self.force_max = (limits.motor_mass_kg + limits.load_mass_kg) * limits.a_max_mm_s2  # kg mm/s²
        self.state = np.zeros((6, 4))  # per axis (x_l, x_m - x_l, v_m, v_l), at rest
        self.state[:, 0] = np.asarray(lengths_mm, dtype=float)

    @property
    def length_mm(self) -> np.ndarray:
        """Load side: the leg length."""
        return self.state[:, 0].copy()

    @property
    def motor_mm(self) -> np.ndarray:
        """Motor side: what the encoder reads."""
        return self.state[:, 0] + self.state[:, 1]

    @property
    def velocity_mm_s(self) -> np.ndarray:
        return self.state[:, 3].copy()

    @property
    def motor_velocity_mm_s(self) -> np.ndarray:
        return self.state[:, 2].copy()

    def move(self, command_velocity_mm_s) -> tuple[np.ndarray, np.ndarray]:
        """Rows of u (m, 6) are m ticks: (leg lengths, motor-side positions), (m, 6) each."""
        from hexa_plant import kernels

        u = np.ascontiguousarray(command_velocity_mm_s, dtype=float).reshape(-1, 6)
        load, motor = np.empty(u.shape), np.empty(u.shape)
        lim = self.limits
        kernels.second_order_axes(
            self.Phi,
            self.Gamma,
            float(lim.velocity_gain_Ns_per_m),
            float(lim.v_max_mm_s),
            float(self.force_max),
            u,
            self.state,
            load,
            motor,
        )
        return load, motor

    def step(self, command_velocity_mm_s) -> np.ndarray:
        """One tick: the leg lengths (6,)."""
        return self.move(command_velocity_mm_s)[0][0]
