"""Hydraulic 6-DOF Stewart platform plant (Pi & Wang 2011).

Model
-----
Legs are rigid links: the piston displacement follows the platform pose,
``x_L = q(X) - q0``, ``x_L' = J X'``.  State ``y``:

    y[0:6]   X   pose [x, y, z, psi_x, psi_y, psi_z] (DESIGN.md conventions)
    y[6:12]  X'  (Euler-angle rates)
    y[12:18] P1  cap-side pressures (Pa, gauge re tank)
    y[18:24] P2  rod-side pressures
    y[24:30] x_v spool positions (m)        } only with valve_dynamics = second_order
    y[30:36] x_v'                           }
    (+18 flow integrals  int Q1, int Q2, int C_t (P1 - P2)  when track_flows=True)

Per leg, hydraulic force ``F_h = A1 P1 - A2 P2 - b x_L' - F_c tanh(x_L'/v_c) + F_stop``.
The piston (mass m) moves with the leg, so with ``F_d = F_h - m q''`` the force that
the rod transmits to the platform (the load-cell reading),

    M X'' + V X' + G + J^T d = J^T F_d
    =>  (M + m J^T J) X'' = J^T (F_h - m (J' X') - d) - V X' - G,

``J' X'`` being ``q''`` at ``X'' = 0``.  ``d(t)`` is the per-leg external load
(``tau_r = J^T d``), so the load cell sees ``d`` in full.  Piston weight is neglected
as in the paper's eq. (2).  Chamber pressures follow eqs. (5)-(11), limited to
``[P_min, P_relief]`` by ideal anti-cavitation / relief valves (derivative set to zero
at a limit when pointing outward, plus a clamp after each RK4 sub-step).

Integration: fixed-step RK4, ``params.substeps`` sub-steps per call of
``step(u, dt)``; ``u`` is held (zero-order hold) over the period.  The RK4 is the
integrating-factor (Lawson) form for the chamber pressures: the diagonal of
``dP'/dP`` (orifice slope + leakage, ``L = -beta/V (|k_q x_v| dsqrt/ddP + C_t)``) is
frozen at the start of each sub-step and integrated exactly (``exp(L h)``), the rest
by classical RK4 (identical to it for L = 0).  Reason: near a source pressure (a
chamber draining to tank or filling to supply, e.g. at an end stop with the valve
open) the square-root orifice gives ``L -> -beta k x_v / (2 V sqrt(dP))``, which
makes plain RK4 stall at a spurious fixed point; the integrating factor removes that
stiffness while keeping order 4.  ``L`` is kept where a pressure limit is active at
the start of the sub-step (only the derivative is zeroed there), so the frozen
orifice slope keeps damping the stiff chamber in the later stages.

Implementation: the model and the integrator are the compiled kernels of
:mod:`hexapod_plant.kernels` (whole periods per call); this class packs the
parameters into arrays once, holds the state and the valve-independent part of the
right-hand side at the end of the last period (reused as the next period's first
stage and by ``measure``/``truth``), and models the sensors.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexapod_kinematics import kernels as _kk

from . import kernels as _k
from .disturbance import make_disturbance
from .params import PlantParams

G0 = 9.80665


class Measurement(NamedTuple):
    """What the DAQ delivers (after noise, low-pass and quantization in ``realistic``): time (s),
    leg lengths (6,) m, cap and rod pressures (6,) Pa, load-cell forces (6,) N, supply pressure Pa."""

    t_s: float
    leg_length_m: np.ndarray
    cap_pressure_pa: np.ndarray
    rod_pressure_pa: np.ndarray
    load_force_n: np.ndarray
    supply_pressure_pa: float


class TrueState(NamedTuple):
    """The simulated rig's true state at ``t_s`` (SI; arrays (6,))."""

    t_s: float
    pose: np.ndarray
    twist: np.ndarray
    stroke_m: np.ndarray
    stroke_velocity_m_s: np.ndarray
    cap_pressure_pa: np.ndarray
    rod_pressure_pa: np.ndarray
    load_force_n: np.ndarray
    disturbance_n: np.ndarray
    leg_length_m: np.ndarray = None
    spool_position_m: np.ndarray = None


def _ro(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class HexapodPlant:
    """Six hydraulic legs + rigid platform.  See the module docstring.

    Parameters
    ----------
    geometry : hexapod_kinematics.Geometry (duck-typed: ``base_joints_m``,
        ``platform_joints_m``, ``q0_m``, ``neutral_pose``; stroke from ``params``)
    inertia : object with ``mass_matrix(X)`` and ``gravity_vector(X)`` (e.g.
        ``hexapod_kinematics.PlatformInertia``), or None for Table 1 values.
    params : PlantParams (default: the ``paper`` profile defaults)
    disturbance : Disturbance / DisturbanceSpec / dict / scenario name / None
    seed : int, seeds the sensor-noise generator (numpy Generator)
    track_flows : also integrate the valve flows and leakage (oil-continuity tests)
    """

    def __init__(self, geometry, inertia=None, params: PlantParams | None = None, disturbance=None,
                 seed: int = 0, track_flows: bool = False):
        self.geometry = geometry
        self.inertia = inertia
        self.params = p = params if params is not None else PlantParams()
        if not isinstance(p, PlantParams):
            raise ValueError("params must be a PlantParams")
        self.seed = seed
        self.track_flows = bool(track_flows)

        self._q0 = np.broadcast_to(np.asarray(geometry.q0_m, dtype=float), (6,)).copy()
        geo = np.empty((6, 7))
        geo[:, _k.G_A:_k.G_A + 3] = np.asarray(geometry.base_joints_m, dtype=float).reshape(6, 3)
        geo[:, _k.G_B:_k.G_B + 3] = np.asarray(geometry.platform_joints_m, dtype=float).reshape(6, 3)
        geo[:, _k.G_Q0] = self._q0
        geo.setflags(write=False)
        self._geo = geo
        self._A = np.ascontiguousarray(geo[:, _k.G_A:_k.G_A + 3])
        self._B = np.ascontiguousarray(geo[:, _k.G_B:_k.G_B + 3])
        self._Xn = np.array(geometry.neutral_pose, dtype=float)
        # rigid body
        if inertia is None:
            mass, Ib, g = 550.3, np.array([78.5, 108.25, 185.26]), G0
        else:
            X0 = self._Xn.copy()
            X0[3:] = 0.0
            M0 = np.asarray(inertia.mass_matrix(X0), dtype=float)
            G0v = np.asarray(inertia.gravity_vector(X0), dtype=float)
            mass = float(M0[0, 0])
            Ib = np.diag(M0[3:, 3:]).copy()
            g = float(G0v[2]) / mass
            off = M0[3:, 3:] - np.diag(Ib)
            if np.max(np.abs(off)) > 1e-9 * np.max(Ib):
                raise ValueError("inertia: body inertia must be diagonal (principal axes of {P})")
        self.platform_mass_kg = mass
        self.platform_inertia = _ro(Ib)
        self.g = g
        self._L = p.stroke_m
        self._ka = p.spool_gain
        self._valve2 = p.valve_dynamics == "second_order"
        self.n_state = 24 + (12 if self._valve2 else 0)
        self._iflow = self.n_state
        self.n_total = self.n_state + (18 if self.track_flows else 0)
        prm = np.zeros(_k.N_PRM)
        prm[_k.I_A1], prm[_k.I_A2], prm[_k.I_L], prm[_k.I_MP] = p.cap_area_m2, p.rod_area_m2, p.stroke_m, p.piston_mass_kg
        prm[_k.I_KQ], prm[_k.I_PS], prm[_k.I_PR], prm[_k.I_DPREG] = (p.flow_gain, p.supply_pressure_pa,
                                                                    p.tank_pressure_pa, p.dp_reg_pa)
        prm[_k.I_BETA], prm[_k.I_V10] = p.bulk_modulus_pa, p.cap_dead_volume_m3
        prm[_k.I_V2L] = p.rod_dead_volume_m3 + p.rod_area_m2 * p.stroke_m
        prm[_k.I_CT], prm[_k.I_PMIN], prm[_k.I_PREL] = p.leakage_m3_s_pa, p.min_pressure_pa, p.relief_pressure_pa
        prm[_k.I_VISC], prm[_k.I_COUL], prm[_k.I_IVC] = p.viscous_n_s_m, p.coulomb_n, 1.0 / p.coulomb_velocity_m_s
        prm[_k.I_KS], prm[_k.I_CS] = p.stop_stiffness_n_m, p.stop_damping_n_s_m
        prm[_k.I_WV], prm[_k.I_2ZETA] = 2 * math.pi * p.valve_bandwidth_hz, 2.0 * p.valve_damping
        prm[_k.I_MASS], prm[_k.I_G] = mass, g
        prm[_k.I_I1:_k.I_I3 + 1] = Ib
        prm[_k.I_VALVE2], prm[_k.I_FLOWS], prm[_k.I_NSTATE] = float(self._valve2), float(self.track_flows), self.n_state
        prm[_k.I_UMAX], prm[_k.I_SUBSTEPS] = p.u_max, p.substeps
        prm[_k.I_DAC_LSB] = 2.0 * p.u_max / 2 ** p.dac_bits if p.dac_bits else 0.0
        prm[_k.I_VGAIN] = p.spool_gain if self._valve2 else p.flow_gain * p.spool_gain
        self._prm = prm
        self._mech = np.zeros((_k.N_MECH, 6))
        self._cached = False
        self._uin = np.zeros(6)
        self.disturbance = disturbance
        # sensors
        s = p.sensors
        self._sens_std = None
        self._sensors_on = (s.position_noise_std_m > 0 or s.pressure_noise_std_pa > 0 or s.force_noise_std_n > 0
                            or s.adc_bits > 0 or s.lpf_cutoff_hz > 0)
        self.reset()

    @property
    def disturbance(self):
        """The external-load scenario (a Disturbance; assign a spec, dict, name or None)."""
        return self._disturbance

    @disturbance.setter
    def disturbance(self, spec):
        self._disturbance = make_disturbance(spec)
        dprm, self._dist = self._disturbance.packed()
        self._prm[_k.I_DIST:] = dprm
        self._cached = False

    # ------------------------------------------------------------------ model
    def _valve_input(self, u) -> np.ndarray:
        """Kernel valve input for an applied u (6,): k_q k_a u (ideal valve) or k_a u (2nd order)."""
        return np.asarray(u, dtype=float) * self._prm[_k.I_VGAIN]

    def _eval(self, t, y, u):
        """Kernel right-hand side at (t, y) for an applied input u: (dy, L, ext, J, ok)."""
        y = np.array(y, dtype=float)   # writable C float64: one kernel signature
        dy, L, ext, J = np.empty(y.shape[0]), np.empty(12), np.empty((_k.N_EXT, 6)), np.empty((6, 6))
        ok = _k.rhs(float(t), y, self._valve_input(u), self._geo, self._prm, self._dist, dy, L, ext, J)
        return dy, L, ext, J, ok

    def plant_rhs(self, t, y, u):
        """dy/dt for scipy.integrate.solve_ivp (``fun=plant.plant_rhs, args=(u,)``); u passes
        the valve input stage as in :meth:`step` (:meth:`applied_input`)."""
        return self._eval(t, y, self.applied_input(u))[0]

    def diagnostics(self, y=None, u=None, t=None):
        """Internal quantities at a state (default: the current one), each (6,) unless noted:
        q, qd, qdd, J (6, 6), Fh, Fd, d, Q1, Q2, V1, V2, Xdd, Pd (2, 6) = (P1', P2'), qdd_bias, leak,
        dPd_dP (12,) the diagonal of d(P1', P2')/d(P1, P2) the integrator's exponential uses."""
        y = self._y if y is None else np.asarray(y, dtype=float)
        u = self._u if u is None else self.applied_input(u)
        dy, L, ext, J, ok = self._eval(self._t if t is None else t, y, u)
        e = {name: ext[row].copy() for name, row in (
            ("q", _k.E_Q), ("qd", _k.E_QD), ("Fd", _k.E_FD), ("d", _k.E_D), ("Fh", _k.E_FH), ("Q1", _k.E_Q1),
            ("Q2", _k.E_Q2), ("V1", _k.E_V1), ("V2", _k.E_V2), ("qdd", _k.E_QDD), ("qdd_bias", _k.E_QDDB),
            ("leak", _k.E_LEAK))}
        e.update(J=J, Xdd=dy[6:12].copy(), Pd=dy[12:24].reshape(2, 6).copy(), dPd_dP=L)
        return e

    # ------------------------------------------------------------- public API
    def static_leg_force(self, X, t=0.0):
        """Leg forces holding the platform at rest at pose X: J^{-T} G(X) + d(t)."""
        X = np.asarray(X, dtype=float).reshape(6)
        q, qd, J, qb = np.empty(6), np.empty(6), np.empty((6, 6)), np.empty(6)
        _kk.leg_kinematics(self._A, self._B, X, np.zeros(6), q, qd, J, qb)
        G = np.empty(6)
        _kk.bias_force(self.platform_mass_kg, self.g, np.asarray(self.platform_inertia), X, np.zeros(6), G)
        return np.linalg.solve(J.T, G) + self.disturbance(t, J)

    def reset(self, X0=None, t0: float = 0.0):
        """Start at rest at pose X0 (default neutral) with pressures holding the load.

        Rod side at ``rest_rod_pressure_fraction * P_s``; cap side from
        ``A1 P1 - A2 P2 = J^{-T} G + d(t0)``.
        """
        p = self.params
        X = self._Xn.copy() if X0 is None else np.asarray(X0, dtype=float).reshape(6).copy()
        y = np.zeros(self.n_total)
        y[0:6] = X
        q = np.empty(6)
        _kk.leg_lengths(self._A, self._B, X, q)
        xl = q - self._q0
        if np.any(xl < 0.0) or np.any(xl > self._L):
            raise ValueError(f"reset: pose {X} is outside the stroke (x_L = {xl})")
        F = self.static_leg_force(X, t0)
        P2 = np.full(6, p.rest_rod_pressure_fraction * p.supply_pressure_pa)
        P1 = (F + p.rod_area_m2 * P2) / p.cap_area_m2
        if np.any(P1 < p.min_pressure_pa) or np.any(P1 > p.relief_pressure_pa):
            raise ValueError(f"reset: equilibrium cap pressures {P1} outside [P_min, P_relief]")
        y[12:18] = P1
        y[18:24] = P2
        self._y = y
        self._t = float(t0)
        self._u = np.zeros(6)
        self._rng = np.random.default_rng(self.seed)
        self._cached = False
        self._filt = None
        self._meas_raw = None
        if self._sensors_on:
            self._update_sensors(0.0)
        return self.truth()

    def applied_input(self, u) -> np.ndarray:
        """The valve input (V, (6,)) the plant applies for the command ``u``: saturated at
        ``u_max`` and quantized by the ``dac_bits`` D/A converter (LSB ``2 u_max / 2**dac_bits``);
        ``ValueError`` if not finite."""
        ua = np.empty(6)
        if not _k.applied_input(np.array(u, dtype=float).reshape(6), self._prm, ua):
            raise ValueError("step: u must be finite")
        return ua

    def step(self, u, dt_s: float = 0.002):
        """Integrate one control period with u (6,) held; returns nothing (see measure/truth)."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        u = np.asarray(u, dtype=float)
        if u.shape != (6,) or not (u.flags.writeable and u.flags.c_contiguous):
            u = np.array(u).reshape(6)   # one kernel signature: writable C float64
        st = _k.step(self._y, self._mech, u, self._u, self._t, dt_s, self._cached, self._geo, self._prm,
                     self._dist)
        if st == _k.BAD_INPUT:
            raise ValueError("step: u must be finite")
        self._t += dt_s
        if st != _k.OK:
            self._cached = False
            raise FloatingPointError(f"plant state became non-finite at t={self._t}")
        self._cached = True
        if self._sensors_on:
            self._update_sensors(dt_s)

    def step_schedule(self, schedule, dt_s: float = 0.002):
        """Integrate one sample period with piecewise-constant valve inputs.

        What a DAQ's analog outputs do on the rig: a command written at some moment
        within the period holds from then on.  ``step(u, dt)`` is
        ``step_schedule([(0, u)], dt)``.

        Parameters
        ----------
        schedule : sequence of (offset_s, u)
            ``u`` (6,) V held from ``offset_s`` (s after the period's start) until the next
            entry's offset or the period's end.  Offsets ascending, the first 0,
            all in ``[0, dt_s)``.
        dt_s : float
            Period length (s), > 0.

        Notes
        -----
        Each piece gets ``max(1, round(substeps * len / dt_s))`` sub-steps, so two pieces
        cost what one does (a sub-step is then at most 1.5x the nominal ``dt_s / substeps``;
        the realtime plant runs this every period and its CPU time is the graph's on a
        small machine); pieces on the sub-step grid integrate exactly as :meth:`step`.
        The integrator's end-of-piece cache does not depend on the valve input, so pieces
        chain exactly.  Sensors are updated once, at the period's end.
        """
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        pieces = [(float(off), self.applied_input(u)) for off, u in schedule]
        offs = [off for off, _ in pieces]
        if not pieces or offs[0] != 0.0 or any(b <= a for a, b in zip(offs, offs[1:])) or not offs[-1] < dt_s:
            raise ValueError(f"step_schedule: offsets must start at 0, ascend and stay below dt_s, got {offs}")
        p = self.params
        t0 = self._t
        y = self._y.copy()
        ends = offs[1:] + [dt_s]
        ok = True
        for (off, ul), end in zip(pieces, ends):
            n = p.substeps if len(pieces) == 1 else max(1, round(p.substeps * (end - off) / dt_s))
            te = t0 + dt_s if end == dt_s else t0 + end
            ok = _k.period(y, self._mech, self._valve_input(ul), t0 + off, (end - off) / n, n, te, self._cached,
                           self._geo, self._prm, self._dist)
            self._cached = ok
            if not ok:
                break
        self._u = pieces[-1][1]
        self._t = t0 + dt_s
        self._y = y
        if not ok:
            self._cached = False
            raise FloatingPointError(f"plant state became non-finite at t={self._t}")
        if self._sensors_on:
            self._update_sensors(dt_s)

    def _legs(self) -> np.ndarray:
        """The valve-independent part at the current state, (N_MECH, 6) rows ``kernels.M_*``: the
        integrator's end-of-period evaluation, or evaluated here after reset/set_state."""
        if not self._cached:
            dy, L, ext, J, ok = self._eval(self._t, self._y, self._u)
            m = self._mech
            m[_k.M_Q], m[_k.M_QD], m[_k.M_FD], m[_k.M_D] = ext[_k.E_Q], ext[_k.E_QD], ext[_k.E_FD], ext[_k.E_D]
            m[_k.M_XL] = ext[_k.E_Q] - self._q0
            m[_k.M_P1], m[_k.M_P2] = self._y[12:18], self._y[18:24]
            m[_k.M_XDD] = dy[6:12]
            self._cached = bool(ok)
        return self._mech

    def _update_sensors(self, dt):
        s = self.params.sensors
        m = self._legs()
        rng = self._rng
        y = self._y
        if self._sens_std is None:
            self._sens_std = np.concatenate([np.full(6, s.position_noise_std_m), np.full(12, s.pressure_noise_std_pa),
                                             np.full(6, s.force_noise_std_n), [s.pressure_noise_std_pa]])
            lo = np.r_[np.zeros(18), np.full(6, -0.5 * s.force_range_n), 0.0]
            hi = np.r_[np.full(6, s.position_range_m), np.full(12, s.pressure_range_pa),
                       np.full(6, 0.5 * s.force_range_n), s.pressure_range_pa]
            self._qlo, self._qhi, self._qlsb = lo, hi, (hi - lo) / (2 ** s.adc_bits)
        raw = np.concatenate([m[_k.M_XL], y[12:24], m[_k.M_FD], [self.params.supply_pressure_pa]])
        raw = raw + self._sens_std * rng.standard_normal(raw.shape[0])
        if self._filt is None or s.lpf_cutoff_hz <= 0 or dt <= 0:
            self._filt = raw
        else:
            a = math.exp(-2 * math.pi * s.lpf_cutoff_hz * dt)
            self._filt = a * self._filt + (1 - a) * raw

    @staticmethod
    def _quant(x, lo, hi, bits):
        if bits <= 0:
            return x
        lsb = (hi - lo) / (2 ** bits)
        return np.clip(lo + np.round((x - lo) / lsb) * lsb, lo, hi)

    def _reading(self) -> np.ndarray:
        """The DAQ's 25 channels (strokes, P1, P2, F_d, P_s) after the low-pass and the ADC
        (sensors on only; a new array)."""
        f = self._filt
        if self.params.sensors.adc_bits > 0:   # = _quant per channel group, all 25 channels in one pass
            lo = self._qlo
            return np.clip(lo + np.round((f - lo) / self._qlsb) * self._qlsb, lo, self._qhi)
        return f.copy()

    def measure(self) -> Measurement:
        b = np.empty((4, 6))
        supply_pressure_pa = self.measure_into(b)
        return Measurement(self._t, b[0], b[1], b[2], b[3], supply_pressure_pa)

    def measure_into(self, rows: np.ndarray) -> float:
        """:meth:`measure` into caller-owned memory: ``rows`` (4, 6) receives the leg lengths,
        cap and rod pressures and load forces (the same values); returns the supply pressure."""
        if not self._sensors_on:
            rows[...] = self._legs()[_k.M_Q:_k.M_FD + 1]
            return self.params.supply_pressure_pa
        f = self._reading()
        np.add(f[0:6], self._q0, out=rows[0])
        rows[1:4] = f[6:24].reshape(3, 6)
        return float(f[24])

    def truth_into(self, pose: np.ndarray, stroke: np.ndarray, disturbance: np.ndarray) -> None:
        """Three fields of :meth:`truth` into caller-owned (6,) arrays (a recorder's rows):
        ``pose``, ``stroke_m`` and ``disturbance_n``."""
        m = self._legs()
        pose[...] = self._y[0:6]
        stroke[...] = m[_k.M_XL]
        disturbance[...] = m[_k.M_D]

    def truth(self) -> TrueState:
        m = self._legs()
        y = self._y
        return TrueState(
            t_s=self._t, pose=y[0:6].copy(), twist=y[6:12].copy(), stroke_m=m[_k.M_XL].copy(),
            stroke_velocity_m_s=m[_k.M_QD].copy(), cap_pressure_pa=y[12:18].copy(), rod_pressure_pa=y[18:24].copy(),
            load_force_n=m[_k.M_FD].copy(), disturbance_n=m[_k.M_D].copy(), leg_length_m=m[_k.M_Q].copy(),
            spool_position_m=(y[24:30].copy() if self._valve2 else self._ka * self._u))

    @property
    def t(self) -> float:
        return self._t

    @property
    def state(self) -> np.ndarray:
        """Copy of the full state vector (layout in the module docstring)."""
        return self._y.copy()

    def set_state(self, y, t=None):
        y = np.asarray(y, dtype=float)
        if y.shape != (self.n_total,):
            raise ValueError(f"state must have shape ({self.n_total},)")
        self._y = y.copy()
        if t is not None:
            self._t = float(t)
        self._cached = False

    @property
    def flow_integrals(self):
        """(int Q1 dt, int Q2 dt, int C_t (P1-P2) dt) per leg (m^3); needs track_flows=True."""
        if not self.track_flows:
            raise RuntimeError("construct the plant with track_flows=True")
        i = self._iflow
        y = self._y
        return y[i:i + 6].copy(), y[i + 6:i + 12].copy(), y[i + 12:i + 18].copy()
