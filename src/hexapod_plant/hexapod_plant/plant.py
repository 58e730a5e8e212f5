"""Hydraulic 6-DOF Stewart platform plant (Pi & Wang 2011), pure numpy.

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
as in the paper's eq. (2).  Chamber pressures follow eqs. (5)-(11) (see
:mod:`hexapod_plant.hydraulics`), limited to ``[P_min, P_relief]`` by ideal
anti-cavitation / relief valves (derivative set to zero at a limit when pointing
outward, plus a clamp after each RK4 sub-step).

Kinematics and rigid-body terms are evaluated by a fused, allocation-light
implementation of exactly the DESIGN.md conventions (ZYX Euler angles,
``R = Rz Ry Rx``, body angular velocity ``w_b = Wb(psi) psi'``,
``M = diag(m_p I3, Wb^T I_b Wb)``, ``V X' = [0; Wb^T (I_b Wb' psi' + w_b x I_b w_b)]``,
``G = [0, 0, m_p g, 0, 0, 0]``); the test-suite checks it against
``hexapod_kinematics`` (inverse_kinematics, leg_jacobian, leg_derivatives,
PlatformInertia).  Platform mass, principal inertia and g are read from the given
``inertia`` object's ``mass_matrix`` / ``gravity_vector`` at zero angles.

Integration: fixed-step RK4, ``params.substeps`` sub-steps per call of
``step(u, dt)``; ``u`` is held (zero-order hold) over the period.  The RK4 is the
integrating-factor (Lawson) form for the chamber pressures: the diagonal of
``dP'/dP`` (orifice slope + leakage, ``L = -beta/V (|k_q x_v| dsqrt/ddP + C_t)``) is
frozen at the start of each sub-step and integrated exactly (``exp(L h)``), the rest
by classical RK4 (identical to it for L = 0).  Reason: near a source pressure (a
chamber draining to tank or filling to supply, e.g. at an end stop with the valve
open) the square-root orifice gives ``L -> -beta k x_v / (2 V sqrt(dP))``, which made
plain RK4 stall at a spurious fixed point (P2 held at ~0.1-0.35 MPa with a spurious
stroke rate); the integrating factor removes that stiffness while keeping order 4.
``L`` is kept where a pressure limit is active at the start of the sub-step (only the
derivative is zeroed there): zeroing it too left the stiff chamber to plain RK4 in the
later stages, the cause of the numerical chatter of a stop held with the valve open at
2 sub-steps (any ``L`` gives a consistent order-4 scheme; it only changes stability).
4 sub-steps of 0.5 ms at dt = 2 ms: see the convergence test (observed order ~4; at
n = 4 about 6.5 nm in stroke and 15 Pa in pressure on its 0.3 s run, n = 2 gives
0.13 um / 290 Pa).

Implementation: ``step``, ``plant_rhs``, ``measure`` and ``truth`` run straight-line
plain-float code generated per plant by :mod:`hexapod_plant.fastrhs` (six legs
unrolled, constants baked in, 6x6 Cholesky unrolled, the whole period's RK4 in one
function; about 5x cheaper per evaluation than numpy on these tiny arrays).  The
valve-independent part of the right-hand side at the end of a period (kinematics,
leg forces, ``X''``, load-cell forces) is kept and reused as the first stage of the
next period (FSAL) and for ``measure``/``truth``.  ``_rhs`` / ``_kin`` /
``_step_ref`` are the numpy reference of exactly the same model and algorithm
(``diagnostics()`` uses it); the tests check the two against each other.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .disturbance import Disturbance, make_disturbance
from .params import PlantParams

G0 = 9.80665


@dataclass(frozen=True)
class Measurement:
    """What the DAQ delivers (after noise, low-pass and quantization in ``realistic``)."""

    t_s: float
    leg_length_m: np.ndarray
    cap_pressure_pa: np.ndarray
    rod_pressure_pa: np.ndarray
    load_force_n: np.ndarray
    supply_pressure_pa: float


@dataclass(frozen=True)
class TrueState:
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
        self._disturbance = make_disturbance(disturbance)
        self.seed = seed
        self.track_flows = bool(track_flows)

        self._A = np.array(geometry.base_joints_m, dtype=float).reshape(6, 3)
        self._B = np.array(geometry.platform_joints_m, dtype=float).reshape(6, 3)
        self._q0 = np.broadcast_to(np.asarray(geometry.q0_m, dtype=float), (6,)).copy()
        self._Xn = np.array(geometry.neutral_pose, dtype=float)
        self._r2 = np.einsum("ij,ij->i", self._B, self._B)  # |R b_i|^2 is pose invariant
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
        self._Ib = tuple(float(v) for v in Ib)

        # hydraulic constants, (2, 1) columns for the [cap; rod] stacked form
        A1, A2, L = p.cap_area_m2, p.rod_area_m2, p.stroke_m
        self._L = L
        self._sv = np.array([[-1.0], [1.0]])
        self._Acol = np.array([[A1], [A2]])
        self._svA = self._sv * self._Acol
        self._Vc = np.array([[p.cap_dead_volume_m3], [p.rod_dead_volume_m3 + A2 * L]])
        self._h1 = 0.5 * (p.supply_pressure_pa - p.tank_pressure_pa)
        self._pc = 0.5 * (p.supply_pressure_pa + p.tank_pressure_pa)
        self._kq = p.flow_gain
        self._ka = p.spool_gain
        self._kqka = self._kq * self._ka
        self._sqrt_reg = math.sqrt(p.dp_reg_pa)
        self._dpreg = p.dp_reg_pa
        self._idpreg = 1.0 / p.dp_reg_pa
        self._beta = p.bulk_modulus_pa
        self._leak = p.leakage_m3_s_pa > 0.0
        self._pmid = 0.5 * (p.min_pressure_pa + p.relief_pressure_pa)
        self._phalf = 0.5 * (p.relief_pressure_pa - p.min_pressure_pa)
        self._hL = 0.5 * L
        self._mp = p.piston_mass_kg
        self._ivc = 1.0 / p.coulomb_velocity_m_s
        self._2zeta = 2.0 * p.valve_damping
        self._zero6 = np.zeros(6)
        self._dist_on = self.disturbance.kind != "none"
        try:
            from scipy.linalg.lapack import dgesv

            def _solve(A, b):
                x = dgesv(A, b)[2]
                return x
            _solve(np.eye(6), np.ones(6))
        except Exception:  # pragma: no cover
            _solve = np.linalg.solve
        self._solve = _solve
        self._friction = p.viscous_n_s_m > 0 or p.coulomb_n > 0
        self._valve2 = p.valve_dynamics == "second_order"
        self._wv = 2 * math.pi * p.valve_bandwidth_hz
        self.n_state = 24 + (12 if self._valve2 else 0)
        self._iflow = self.n_state
        self.n_total = self.n_state + (18 if self.track_flows else 0)
        # work arrays / constants of the fused kinematics
        self._J = np.zeros((6, 6))
        self._top = np.zeros((4, 18))
        self._B1 = np.hstack([self._B, np.ones((6, 1))])
        self._Aoff = np.zeros((6, 18))
        self._Aoff[:, 0:3] = -self._A
        lb = [0, 1, 2]
        self._ia = np.array(lb * 3 + [3, 4, 5] + lb * 3)
        self._ib = np.array(lb + [3, 4, 5] + [6, 7, 8] + [3, 4, 5] + list(range(9, 18)))
        self._Ssum = np.kron(np.eye(7), np.ones((3, 1)))
        self._Mtr = np.zeros((6, 6))
        self._Mtr[0, 0] = self._Mtr[1, 1] = self._Mtr[2, 2] = mass
        self._mg = mass * g
        self._Avec = np.array([A1, -A2])
        self._k = [np.zeros(self.n_total) for _ in range(4)]
        self._ytmp = np.zeros(self.n_total)
        self._ztmp = np.zeros(self.n_total)
        self._u_cached = None
        self._Lv = np.zeros(self.n_total)
        self._gvec = np.zeros(6)
        self._build_fast()
        # sensors
        s = p.sensors
        self._sens_std = None
        self._sensors_on = (s.position_noise_std_m > 0 or s.pressure_noise_std_pa > 0 or s.force_noise_std_n > 0
                            or s.adc_bits > 0 or s.lpf_cutoff_hz > 0)
        self.reset()

    @property
    def disturbance(self):
        """The external-load scenario (assigning one recompiles the scalar kernels)."""
        return self._disturbance

    @disturbance.setter
    def disturbance(self, spec):
        self._disturbance = make_disturbance(spec)
        self._dist_on = self._disturbance.kind != "none"
        self._build_fast()
        self._cache = None
        self._diag = None

    # ------------------------------------------------------------------ model
    def _build_fast(self):
        """Compile the scalar kernels (:mod:`hexapod_plant.fastrhs`) for this configuration."""
        from . import fastrhs
        p = self.params
        dist = self.disturbance
        mode, DIST = None, None
        if self._dist_on:
            s = dist.spec
            if type(dist) is Disturbance and dist.kind == "paper":
                onset, amp, om, zero = float(s.onset_s), float(s.amplitude_n), float(s.omega_rad_s), (0.0,) * 6
                sin = math.sin

                def DIST(t):
                    if t < onset:
                        return zero
                    v = amp * sin(om * t)
                    return (v, v, v, v, v, v)
                mode = "t"
            elif type(dist) is Disturbance and dist.kind == "random":
                def DIST(t):
                    return dist(t).tolist()
                mode = "t"
            else:
                def DIST(t, Jflat):
                    return np.asarray(dist(t, np.array(Jflat).reshape(6, 6)), dtype=float).reshape(6).tolist()
                mode = "jac"
        c = dict(n_state=self.n_state, n_total=self.n_total, Ib=self._Ib, A=self._A.tolist(), B=self._B.tolist(),
                 q0=self._q0.tolist(), mp=p.piston_mass_kg, mass=self.platform_mass_kg, g=self.g,
                 dist=mode, DIST=DIST, A1=p.cap_area_m2, A2=p.rod_area_m2, L=p.stroke_m, valve2=self._valve2,
                 kq=self._kq, Ps=p.supply_pressure_pa, Pr=p.tank_pressure_pa, dpreg=p.dp_reg_pa,
                 sqreg=math.sqrt(p.dp_reg_pa), beta=p.bulk_modulus_pa, V10=p.cap_dead_volume_m3,
                 V2L=p.rod_dead_volume_m3 + p.rod_area_m2 * p.stroke_m, leak=self._leak, Ct=p.leakage_m3_s_pa,
                 Pmin=p.min_pressure_pa, Prel=p.relief_pressure_pa, visc=p.viscous_n_s_m, coul=p.coulomb_n,
                 ivc=self._ivc, ks=p.stop_stiffness_n_m, cs=p.stop_damping_n_s_m, wv=self._wv,
                 **{"2zeta": self._2zeta}, flows=self.track_flows)
        self._fast_consts = c
        self._fast = fastrhs.build(c)

    def _prm(self, u):
        """Per-period valve inputs of the scalar kernels: k_q k_a u (ideal valve) or k_a u (2nd order)."""
        return (u * (self._ka if self._valve2 else self._kqka)).tolist()

    def _kin(self, y):
        """Kinematics and rigid-body terms at state y.

        Returns (q, qd, J, qdd_bias, Mt, gen): leg lengths, rates, Jacobian, ``J' X'``,
        ``M + m J^T J`` and ``gen = -V X' - G``.  One (6,4)@(4,18) product gives, per
        leg, ``[l, l', l''(X''=0), W1 x r, W2 x r, W3 x r]``; one more gives the row dots.
        """
        X0, X1, X2, a, b, c, pd0, pd1, pd2, ad, bd, cd = y[0:12].tolist()
        ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
        r00, r01, r02 = cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa
        r10, r11, r12 = sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa
        r20, r21, r22 = -sb, cb * sa, cb * ca
        # body angular velocity w_b = Wb psi', and its psi''=0 derivative Wb' psi'
        wbx = ad - sb * cd
        wby = ca * bd + sa * cb * cd
        wbz = -sa * bd + ca * cb * cd
        wdx = -cb * bd * cd
        wdy = -sa * ad * bd + (ca * cb * ad - sa * sb * bd) * cd
        wdz = -ca * ad * bd + (-sa * cb * ad - ca * sb * bd) * cd
        I1, I2, I3 = self._Ib
        tx = I1 * wdx + (I3 - I2) * wby * wbz
        ty = I2 * wdy + (I1 - I3) * wbz * wbx
        tz = I3 * wdz + (I2 - I1) * wbx * wby
        # world angular velocity / acceleration (psi''=0)
        w0 = r00 * wbx + r01 * wby + r02 * wbz
        w1 = r10 * wbx + r11 * wby + r12 * wbz
        w2 = r20 * wbx + r21 * wby + r22 * wbz
        a0 = r00 * wdx + r01 * wdy + r02 * wdz
        a1 = r10 * wdx + r11 * wdy + r12 * wdz
        a2 = r20 * wdx + r21 * wdy + r22 * wdz
        ww = w0 * w0 + w1 * w1 + w2 * w2
        # right-multiplying matrices (rows r_i^T): r S(v)^T gives v x r
        # K^T = S(alpha)^T + w w^T - |w|^2 I   (l'' = alpha x r + w x (w x r))
        u0, u1, u2 = cc * cb, sc * cb, -sb   # W1 = Rz Ry e_x ; W2 = [-sc, cc, 0] ; W3 = e_z
        Tm = np.array([
            [r00, r10, r20, 0.0, w2, -w1, w0 * w0 - ww, w0 * w1 + a2, w0 * w2 - a1, 0.0, u2, -u1, 0.0, 0.0, -cc, 0.0, 1.0, 0.0],
            [r01, r11, r21, -w2, 0.0, w0, w1 * w0 - a2, w1 * w1 - ww, w1 * w2 + a0, -u2, 0.0, u0, 0.0, 0.0, -sc, -1.0, 0.0, 0.0],
            [r02, r12, r22, w1, -w0, 0.0, w2 * w0 + a1, w2 * w1 - a0, w2 * w2 - ww, u1, -u0, 0.0, cc, sc, 0.0, 0.0, 0.0, 0.0],
        ])
        top = self._top
        # rows of B @ R^T are r_i; compose so that B1 @ top = [r, w x r, l'', W_j x r] + [p, pd, 0...]
        Rt = Tm[:, 0:3]  # = R^T
        np.matmul(Rt, Tm, out=top[0:3])
        top[0:3, 0:3] = Rt
        top[3, 0:6] = (X0, X1, X2, pd0, pd1, pd2)
        U = self._B1 @ top
        U += self._Aoff
        D = (U[:, self._ia] * U[:, self._ib]) @ self._Ssum   # (6,7): ll, l.l', l.l'', l'.l', l.(Wj x r)
        q = np.sqrt(D[:, 0])
        iq = 1.0 / q
        qd = D[:, 1] * iq
        qdd_b = (D[:, 2] + D[:, 3] - qd * qd) * iq
        J = self._J
        iqc = iq[:, None]
        np.multiply(U[:, 0:3], iqc, out=J[:, 0:3])
        np.multiply(D[:, 4:7], iqc, out=J[:, 3:6])
        # M + m J^T J ; M = diag(m_p I3, Wb^T diag(I) Wb)
        Mt = J.T @ J
        Mt *= self.params.piston_mass_kg
        Mt += self._Mtr
        Mt[3, 3] += I1
        m35 = -I1 * sb
        Mt[3, 5] += m35
        Mt[5, 3] += m35
        Mt[4, 4] += I2 * ca * ca + I3 * sa * sa
        c45 = (I2 - I3) * ca * sa * cb
        Mt[4, 5] += c45
        Mt[5, 4] += c45
        Mt[5, 5] += I1 * sb * sb + (I2 * sa * sa + I3 * ca * ca) * cb * cb
        gen = np.array((0.0, 0.0, -self._mg, -tx, -(ca * ty - sa * tz), sb * tx - sa * cb * ty - ca * cb * tz))
        return q, qd, J, qdd_b, Mt, gen

    def _rhs(self, t, y, u, out, diag=False, Lout=None):
        p = self.params
        q, qd, J, qdd_b, Mt, gen = self._kin(y)
        xl = q - self._q0
        P = y[12:24].reshape(2, 6)
        # valve opening
        if self._valve2:
            xv = y[24:30]
            out[24:30] = y[30:36]
            out[30:36] = self._wv * (self._wv * (self._ka * u - xv) - self._2zeta * y[30:36])
            kx = self._kq * xv
            sgsv = np.sign(kx) * self._sv
            C1 = sgsv * np.abs(kx)                     # = sv * kx
        else:
            if u is not self._u_cached:
                self._set_input(u)
            kx, sgsv, C1 = self._kx, self._sgsv, self._C1
        # dP1 = P_s - P1, dP2 = P2 - P_r for x_v >= 0; P1 - P_r, P_s - P2 for x_v < 0
        dP = P - self._pc
        dP *= sgsv
        dP += self._h1
        adP = np.abs(dP)
        ssq = np.sqrt(adP)
        ssq *= np.sign(dP)
        small = adP < self._dpreg
        if small.any():
            rr = dP[small] * self._idpreg
            ssq[small] = self._sqrt_reg * rr * (5.0 - rr * rr) * 0.25
        V = self._Vc - self._svA * xl
        # P1' = beta/V1 (-A1 x_L' + Q1 - leak), P2' = beta/V2 (A2 x_L' - Q2 + leak); sv = [-1, 1]
        Pd = self._svA * qd
        Pd -= C1 * ssq
        if self._leak:
            leak = p.leakage_m3_s_pa * (P[0] - P[1])
            Pd += self._sv * leak
        else:
            leak = None
        Pd /= V
        Pd *= self._beta
        # ideal relief / anti-cavitation valves
        if np.abs(P - self._pmid).max() >= self._phalf:
            lim = ((P <= p.min_pressure_pa) & (Pd < 0.0)) | ((P >= p.relief_pressure_pa) & (Pd > 0.0))
            Pd[lim] = 0.0
        out[12:24] = Pd.ravel()
        if Lout is not None:
            # diagonal of d P' / d P (own orifice + leakage), for the integrating factor
            dss = np.empty_like(adP)
            big = ~small
            dss[big] = 0.5 / ssq[big] * np.sign(dP[big])
            if small.any():
                rr = dP[small] * self._idpreg
                dss[small] = (5.0 - 3.0 * rr * rr) * 0.25 / self._sqrt_reg
            Ld = np.abs(kx) * dss
            if self._leak:
                Ld += p.leakage_m3_s_pa
            Ld *= -self._beta
            Ld /= V
            # kept at an active pressure limit (derivative zeroed there): the frozen orifice
            # slope must keep damping the stiff chamber in the later stages of the sub-step
            Lout[12:24] = Ld.ravel()
        # leg force
        Fh = self._Avec @ P
        if self._friction:
            Fh = Fh - p.viscous_n_s_m * qd - p.coulomb_n * np.tanh(qd * self._ivc)
        if np.abs(xl - self._hL).max() > self._hL:
            k, c = p.stop_stiffness_n_m, p.stop_damping_n_s_m
            Fh = Fh + np.maximum(k * (-xl) - c * qd, 0.0) * (xl < 0.0) \
                - np.maximum(k * (xl - self._L) + c * qd, 0.0) * (xl > self._L)
        f = Fh - self._mp * qdd_b
        if self._dist_on:
            d = self.disturbance(t, J)
            f -= d
        else:
            d = self._zero6
        rhs = J.T @ f
        rhs += gen
        Xdd = self._solve(Mt, rhs)
        out[0:6] = y[6:12]
        out[6:12] = Xdd
        if self.track_flows or diag:
            Q = kx * ssq                               # (2,6): Q1 (into cap), Q2 (out of rod)
        if self.track_flows:
            i = self._iflow
            out[i:i + 6] = Q[0]
            out[i + 6:i + 12] = Q[1]
            out[i + 12:i + 18] = 0.0 if leak is None else leak
        if diag:
            qdd = J @ Xdd + qdd_b
            return dict(q=q, qd=qd, qdd=qdd, J=J.copy(), Fh=Fh, Fd=Fh - p.piston_mass_kg * qdd, d=np.array(d),
                        Q1=Q[0].copy(), Q2=Q[1].copy(), V1=V[0].copy(), V2=V[1].copy(), Xdd=Xdd, Pd=Pd.copy(),
                        qdd_bias=qdd_b, Mt=Mt, gen=gen)
        return out

    def _set_input(self, u):
        """Per-period constants of the ideal (no-dynamics) valve for the held input u."""
        self._u_cached = u
        self._kx = self._kqka * u
        self._sgsv = np.sign(self._kx) * self._sv
        self._C1 = self._sgsv * np.abs(self._kx)

    def plant_rhs(self, t, y, u):
        """dy/dt for scipy.integrate.solve_ivp (``fun=plant.plant_rhs, args=(u,)``); u passes
        the valve input stage as in :meth:`step` (:meth:`applied_input`)."""
        u = self.applied_input(u)
        return np.array(self._fast.rhs(float(t), np.asarray(y, dtype=float).tolist(), self._prm(u))[0])

    def diagnostics(self, y=None, u=None, t=None):
        """Internal quantities (q, qd, qdd, J, F_h, F_d, d, Q1, Q2, V1, V2, X'') at a state."""
        y = self._y if y is None else np.asarray(y, dtype=float)
        u = self._u if u is None else self.applied_input(u)
        return self._rhs(self._t if t is None else t, y, u, np.zeros(y.shape[0]), diag=True)

    # ------------------------------------------------------------- public API
    def static_leg_force(self, X, t=0.0):
        """Leg forces holding the platform at rest at pose X: J^{-T} G(X) + d(t)."""
        y = np.zeros(self.n_total)
        y[0:6] = X
        q, qd, J, qdd_b, Mt, gen = self._kin(y)
        J = J.copy()
        return np.linalg.solve(J.T, -gen) + self.disturbance(t, J)

    def reset(self, X0=None, t0: float = 0.0):
        """Start at rest at pose X0 (default neutral) with pressures holding the load.

        Rod side at ``rest_rod_pressure_fraction * P_s``; cap side from
        ``A1 P1 - A2 P2 = J^{-T} G + d(t0)``.
        """
        p = self.params
        X = self._Xn.copy() if X0 is None else np.asarray(X0, dtype=float).reshape(6).copy()
        y = np.zeros(self.n_total)
        y[0:6] = X
        q, *_ = self._kin(y)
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
        self._diag = None
        self._cache = None
        self._filt = None
        self._meas_raw = None
        if self._sensors_on:
            self._update_sensors(0.0)
        return self.truth()

    def _clipped(self, u) -> list:
        """The valve inputs the plant applies for a command u: clipped to +-u_max and, with
        ``dac_bits``, rounded to the D/A converter's LSB ``2 u_max / 2**dac_bits``."""
        ul = np.asarray(u, dtype=float).reshape(6).tolist()
        if not math.isfinite(sum(ul)):
            raise ValueError("step: u must be finite")
        um = self.params.u_max
        ul = [um if v > um else (-um if v < -um else v) for v in ul]
        if self.params.dac_bits:
            lsb = 2.0 * um / 2 ** self.params.dac_bits
            ul = [min(um, max(-um, round(v / lsb) * lsb)) for v in ul]
        return ul

    def applied_input(self, u) -> np.ndarray:
        """The valve input (V, (6,)) the plant applies for the command ``u``: saturated at
        ``u_max`` and quantized by the ``dac_bits`` D/A converter; ``ValueError`` if not
        finite."""
        return np.array(self._clipped(u))

    def step(self, u, dt_s: float = 0.002):
        """Integrate one control period with u (6,) held; returns nothing (see measure/truth)."""
        self.step_schedule([(0.0, u)], dt_s)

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
        pieces = [(float(off), self._clipped(u)) for off, u in schedule]
        offs = [off for off, _ in pieces]
        if not pieces or offs[0] != 0.0 or any(b <= a for a, b in zip(offs, offs[1:])) or not offs[-1] < dt_s:
            raise ValueError(f"step_schedule: offsets must start at 0, ascend and stay below dt_s, got {offs}")
        p = self.params
        g = self._kqka if not self._valve2 else self._ka
        t0 = self._t
        y, cache = self._y.tolist(), self._cache
        ends = offs[1:] + [dt_s]
        for (off, ul), end in zip(pieces, ends):
            n = p.substeps if len(pieces) == 1 else max(1, round(p.substeps * (end - off) / dt_s))
            te = t0 + dt_s if end == dt_s else t0 + end
            y, cache = self._fast.period(t0 + off, y, [g * v for v in ul], (end - off) / n, n, cache, te)
        self._cache = cache
        self._u = np.array(pieces[-1][1])
        self._t = t0 + dt_s
        self._diag = None
        if not math.isfinite(sum(y)):
            self._y = np.array(y)
            self._cache = None
            raise FloatingPointError(f"plant state became non-finite at t={self._t}")
        self._y = np.array(y)
        if self._sensors_on:
            self._update_sensors(dt_s)

    def _step_ref(self, u, dt_s: float = 0.002):
        """Reference (numpy) implementation of :meth:`step`, same algorithm; for the tests."""
        p = self.params
        u = self.applied_input(u)
        self._u = u
        n = p.substeps
        h = dt_s / n
        y = self._y
        t = self._t
        k1, k2, k3, k4 = self._k
        yt = self._ytmp
        rhs = self._rhs
        pmin, prel = p.min_pressure_pa, p.relief_pressure_pa
        h2, h6 = 0.5 * h, h / 6.0
        Lv = self._Lv
        z = self._ztmp
        for i in range(n):
            ti = t + i * h
            # Integrating-factor (Lawson) RK4: y' = L (y - y_i) + N(y), L the diagonal of
            # dP'/dP (orifice + leakage) frozen at y_i, exact exponential on that part.
            # With L = 0 this is classical RK4 (all non-pressure states).
            rhs(ti, y, u, k1, False, Lv)
            np.multiply(Lv, h2, out=z)
            E2 = np.exp(z)
            E = E2 * E2
            # stage 2
            np.multiply(k1, h2, out=z); z *= E2
            np.add(y, z, out=yt)
            rhs(ti + h2, yt, u, k2)
            z *= Lv; k2 -= z                       # N2
            # stage 3
            np.multiply(k2, h2, out=z)
            np.add(y, z, out=yt)
            rhs(ti + h2, yt, u, k3)
            z *= Lv; k3 -= z                       # N3
            # stage 4
            np.multiply(k3, h, out=z); z *= E2
            np.add(y, z, out=yt)
            rhs(ti + h, yt, u, k4)
            z *= Lv; k4 -= z                       # N4
            k2 += k3
            k2 *= E2
            k2 *= 2.0
            k1 *= E
            k1 += k4
            k1 += k2
            k1 *= h6
            y += k1
            Pv = y[12:24]
            np.maximum(Pv, pmin, out=Pv)
            np.minimum(Pv, prel, out=Pv)
        self._t = t + dt_s
        self._diag = None
        self._cache = None
        if not np.all(np.isfinite(y[:24])):
            raise FloatingPointError(f"plant state became non-finite at t={self._t}")
        if self._sensors_on:
            self._update_sensors(dt_s)

    def _d(self):
        """q, qd, Fd, d at the current state (scalar kernel, cached until the state changes)."""
        if self._diag is None:
            c = self._cache
            if c is None:
                q, qd, Fd, d = self._fast.rhs(self._t, self._y.tolist(), self._prm(self._u))[2]
            else:   # layout: d0..d11, xl, qd, q, Fd (, d) per leg
                q, qd, Fd = c[24:30], c[18:24], c[30:36]
                d = c[36:42] if len(c) > 36 else self._zero6
            self._diag = dict(q=np.array(q), qd=np.array(qd), Fd=np.array(Fd), d=np.array(d))
        return self._diag

    def _update_sensors(self, dt):
        s = self.params.sensors
        d = self._d()
        rng = self._rng
        y = self._y
        if self._sens_std is None:
            self._sens_std = np.concatenate([np.full(6, s.position_noise_std_m), np.full(12, s.pressure_noise_std_pa),
                                             np.full(6, s.force_noise_std_n), [s.pressure_noise_std_pa]])
            lo = np.r_[np.zeros(18), np.full(6, -0.5 * s.force_range_n), 0.0]
            hi = np.r_[np.full(6, s.position_range_m), np.full(12, s.pressure_range_pa),
                       np.full(6, 0.5 * s.force_range_n), s.pressure_range_pa]
            self._qlo, self._qhi, self._qlsb = lo, hi, (hi - lo) / (2 ** s.adc_bits)
        raw = np.concatenate([d["q"] - self._q0, y[12:24], d["Fd"], [self.params.supply_pressure_pa]])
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

    def measure(self) -> Measurement:
        p = self.params
        if not self._sensors_on:
            d = self._d()
            y = self._y
            return Measurement(self._t, d["q"].copy(), y[12:18].copy(), y[18:24].copy(), d["Fd"].copy(),
                               float(p.supply_pressure_pa))
        f = self._filt
        if p.sensors.adc_bits > 0:   # = _quant per channel group, all 25 channels in one pass
            lo = self._qlo
            f = np.clip(lo + np.round((f - lo) / self._qlsb) * self._qlsb, lo, self._qhi)
        else:
            f = f.copy()
        return Measurement(self._t, f[0:6] + self._q0, f[6:12], f[12:18], f[18:24], float(f[24]))

    def truth(self) -> TrueState:
        d = self._d()
        y = self._y
        return TrueState(
            t_s=self._t, pose=y[0:6].copy(), twist=y[6:12].copy(), stroke_m=d["q"] - self._q0,
            stroke_velocity_m_s=d["qd"].copy(), cap_pressure_pa=y[12:18].copy(), rod_pressure_pa=y[18:24].copy(),
            load_force_n=d["Fd"].copy(), disturbance_n=d["d"].copy(), leg_length_m=d["q"].copy(),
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
        self._diag = None
        self._cache = None

    @property
    def flow_integrals(self):
        """(int Q1 dt, int Q2 dt, int C_t (P1-P2) dt) per leg (m^3); needs track_flows=True."""
        if not self.track_flows:
            raise RuntimeError("construct the plant with track_flows=True")
        i = self._iflow
        y = self._y
        return y[i:i + 6].copy(), y[i + 6:i + 12].copy(), y[i + 12:i + 18].copy()
