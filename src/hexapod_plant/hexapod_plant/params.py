"""Plant parameters (frozen, validated) and the YAML profile loader.

Units are SI throughout (m, s, N, Pa, m^3/s, kg).  Pressures are gauge pressures
relative to the tank (the paper sets ``P_r = 0``).

Values from Pi & Wang (2011), Table 1: ``A1 = 4.03e-3 m^2``, ``A2 = 2.03e-3 m^2``,
``L = 0.5 m``, ``w = 0.008 m``, ``beta_e = 690 MPa``, ``P_s = 2 MPa`` (as printed),
piston mass ``m = 20 kg``.  Everything else is a documented choice (see also the
comments in ``config/plant.yaml``, which is the authoritative profile file):

* ``C_d = 0.62``: sharp-edged orifice discharge coefficient (Merritt 1967, sec. 3.2,
  the classic 0.61-0.62 value for turbulent flow through a sharp-edged port).
* ``rho = 850 kg/m^3``: mineral hydraulic oil ISO VG 32/46 at about 40 C.
* ``k_a``: spool gain in m per unit input.  Chosen so that
  ``theta4 = beta_e k_q k_a / m = 2.45`` (the paper's true value, Section 4), i.e.
  ``k_q k_a = 2.45 * 20 / 690e6 = 7.1014e-8``; with ``k_q = C_d w sqrt(2/rho)
  = 2.4058e-4`` this is ``k_a = 2.952e-4 m/V``.  ``u`` is read as a valve voltage,
  saturated at ``u_max = 10 V`` (x_v = 2.95 mm, 60 L/min at the full supply drop,
  i.e. a J661-class flow rating).
* ``C_t = 0`` in ``paper`` (theta2 = 0).  ``realistic``: ``2e-13 m^3/(s Pa)``
  (0.4 L/min at 2 MPa across the piston seal: a worn-but-serviceable seal).
* ``V10 = V20 = 2.0e-4 m^3`` (0.2 L): chamber dead volume at the end of stroke
  plus the port/manifold passages and about 0.5 m of 19 mm (3/4 in) ID hose
  (0.14 L) between the J661 manifold and the cylinder port.  It sets the hydraulic
  natural frequency (about 50 Hz in heave at mid-stroke, see the tests).
* ``dp_reg = 1e4 Pa`` (0.5 % of P_s): below this |dP| the square-root orifice law is
  replaced by the odd cubic ``sqrt(dp_reg) r (5 - r^2)/4``, ``r = dP/dp_reg``, which
  matches value and slope at ``|dP| = dp_reg`` (C1), so ``dQ/d dP`` is finite at 0.
  A test shows the effect on a tracking run is below the sensor resolution.
* Pressure limits: ``P_min = 0`` (cavitation floor; an anti-cavitation check/
  gas release keeps a chamber from going below tank pressure) and
  ``P_relief = 1.5 P_s = 3 MPa`` (cross-port relief).  Implemented in the dynamics
  as ideal limiting flows: when a pressure sits at a limit and its derivative points
  outward the derivative is set to zero (the relief/anti-cavitation valve absorbs
  the excess flow), plus a clamp of the RK stage/sub-step result to the interval.
  Flows through these ideal valves are not part of the valve flow Q1, Q2.
* End stops at ``x_L = 0`` and ``x_L = L``: one-sided spring-damper,
  ``k_stop = 1e8 N/m`` (steel-on-steel stop of a 63.5 mm cylinder, 80 um
  penetration at the full A1 P_s thrust), ``c_stop = 5e4 N s/m`` (damping ratio
  about 0.2 on the ~150 kg leg-equivalent mass; kept below the RK4 stability limit
  at the chosen sub-step).  The damper force never pulls (the contact force is
  clipped at zero).
* Equilibrium pressures at ``reset``: rod side at ``rest_rod_pressure_fraction
  * P_s`` (0.5: stiff oil column and room both ways), cap side from
  ``A1 P1 - A2 P2 = F_static``.
* ``substeps = 4`` RK4 sub-steps per 2 ms period (h = 0.5 ms), from the convergence
  study kept as a test (0.3 s sinusoidal run against 64 sub-steps): observed order
  4.1-4.3, error at n = 4 about 6.5 nm in stroke and 15 Pa in pressure (a 12-bit LSB
  of the ranges is 122 um / 1.2 kPa, the realistic 16-bit one 7.6 um / 76 Pa, the
  pressure noise 5 kPa).  n = 2 is 2x faster with 0.13 um / 290 Pa (0.24 pressure LSB,
  over the test's 1e-3 / 2e-2 LSB bounds).  The chatter of a held end stop at n = 2 is
  gone in ``paper`` (integrating factor kept at active pressure limits, see plant.py);
  ``realistic`` at n = 2 still settles there at a spurious 5 um/s stroke rate.
* Realistic profile: second-order servo valve, ``omega = 2 pi 120 Hz``, ``zeta = 0.7``
  (Moog J661 data sheets give a -90 deg frequency of roughly 100-160 Hz at 40 %
  input, depending on the spool/pilot option; 120 Hz is the middle), viscous
  ``b = 1000 N s/m`` and Coulomb ``F_c = 150 N`` smoothed by ``tanh(v / 1 mm/s)``
  (typical seal friction of a 63.5 mm bore servo cylinder at 2 MPa).
* DAQ of the realistic profile, from the cards the paper names (Sec. 5): two
  Advantech PCI-1716L (16-bit A/D, 32 single-ended inputs: enough for the 25 signals,
  6 positions, 12 chamber pressures, the supply pressure, 6 load cells), a PCL-812PG
  (12-bit A/D) and a PCL-726 (six 12-bit D/A outputs: the six valve commands).  So the
  inputs are 16-bit (``sensors.adc_bits``) and the valve commands 12-bit over +-10 V
  (``dac_bits``, LSB 4.9 mV; the plant applies ``round(u / LSB) LSB``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

K_Q_K_A_PAPER = 2.45 * 20.0 / 690e6  # theta4 m / beta_e  (= 7.1014e-8)


def _check_pos(obj, names):
    for n in names:
        v = getattr(obj, n)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0.0:
            raise ValueError(f"{type(obj).__name__}.{n} must be a finite positive number, got {v!r}")


def _check_nonneg(obj, names):
    for n in names:
        v = getattr(obj, n)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0.0:
            raise ValueError(f"{type(obj).__name__}.{n} must be a finite non-negative number, got {v!r}")


@dataclass(frozen=True)
class SensorParams:
    """DAQ model applied in ``measure()``: noise -> first-order low-pass -> quantization.

    ``*_noise_std`` are white-noise standard deviations (0 disables), ``adc_bits``
    the converter resolution (0 disables quantization), ``*_range`` the full-scale
    spans the ADC covers (``leg`` 0..stroke + margins, pressure 0..range, force
    +-range/2), ``lpf_cutoff_hz`` the anti-alias filter cutoff (0 disables),
    discretized at the control period with ``a = exp(-2 pi fc dt)``.
    """

    position_noise_std_m: float = 0.0
    pressure_noise_std_pa: float = 0.0
    force_noise_std_n: float = 0.0
    adc_bits: int = 0
    position_range_m: float = 0.5
    pressure_range_pa: float = 5e6
    force_range_n: float = 2e4
    lpf_cutoff_hz: float = 0.0

    def __post_init__(self):
        _check_nonneg(self, ["position_noise_std_m", "pressure_noise_std_pa", "force_noise_std_n",
                             "lpf_cutoff_hz"])
        _check_pos(self, ["position_range_m", "pressure_range_pa", "force_range_n"])
        if not isinstance(self.adc_bits, int) or isinstance(self.adc_bits, bool) or not 0 <= self.adc_bits <= 32:
            raise ValueError(f"SensorParams.adc_bits must be an int in [0, 32], got {self.adc_bits!r}")


@dataclass(frozen=True)
class PlantParams:
    """Hydraulic + mechanical parameters of the six identical legs (see module docstring)."""

    name: str = "paper"
    # Table 1
    cap_area_m2: float = 4.03e-3
    rod_area_m2: float = 2.03e-3
    stroke_m: float = 0.5
    area_gradient_m: float = 0.008
    bulk_modulus_pa: float = 690e6
    supply_pressure_pa: float = 2e6
    piston_mass_kg: float = 20.0
    # chosen
    discharge_coefficient: float = 0.62
    oil_density_kg_m3: float = 850.0
    spool_gain_m_per_v: float | None = None  # None -> from k_q k_a = 7.1014e-8
    tank_pressure_pa: float = 0.0
    leakage_m3_s_pa: float = 0.0
    cap_dead_volume_m3: float = 2.0e-4
    rod_dead_volume_m3: float = 2.0e-4
    dp_reg_pa: float = 1e4
    min_pressure_pa: float = 0.0
    relief_pressure_pa: float = 3e6
    u_max: float = 10.0
    dac_bits: int = 0  # valve-command D/A resolution over [-u_max, u_max] (0: continuous)
    viscous_n_s_m: float = 0.0
    coulomb_n: float = 0.0
    coulomb_velocity_m_s: float = 1e-3
    valve_dynamics: str = "none"  # "none" | "second_order"
    valve_bandwidth_hz: float = 120.0
    valve_damping: float = 0.7
    stop_stiffness_n_m: float = 1e8
    stop_damping_n_s_m: float = 5e4
    rest_rod_pressure_fraction: float = 0.5
    substeps: int = 4
    sensors: SensorParams = field(default_factory=SensorParams)

    def __post_init__(self):
        _check_pos(self, ["cap_area_m2", "rod_area_m2", "stroke_m", "area_gradient_m", "bulk_modulus_pa",
                          "supply_pressure_pa", "piston_mass_kg", "discharge_coefficient",
                          "oil_density_kg_m3", "cap_dead_volume_m3", "rod_dead_volume_m3", "dp_reg_pa",
                          "relief_pressure_pa", "u_max", "coulomb_velocity_m_s", "valve_bandwidth_hz",
                          "valve_damping", "stop_stiffness_n_m"])
        _check_nonneg(self, ["tank_pressure_pa", "leakage_m3_s_pa", "min_pressure_pa", "viscous_n_s_m",
                             "coulomb_n", "stop_damping_n_s_m", "rest_rod_pressure_fraction"])
        if self.spool_gain_m_per_v is not None:
            _check_pos(self, ["spool_gain_m_per_v"])
        if self.rod_area_m2 >= self.cap_area_m2:
            raise ValueError("PlantParams.rod_area_m2 must be smaller than cap_area_m2 (single-rod cylinder)")
        if self.discharge_coefficient > 1.0:
            raise ValueError("PlantParams.discharge_coefficient must be <= 1")
        if not self.supply_pressure_pa < self.relief_pressure_pa:
            raise ValueError("PlantParams.relief_pressure_pa must exceed supply_pressure_pa")
        if not self.min_pressure_pa <= self.tank_pressure_pa < self.supply_pressure_pa:
            raise ValueError("PlantParams.tank_pressure_pa must lie in [min_pressure_pa, supply_pressure_pa)")
        if self.rest_rod_pressure_fraction >= 1.0:
            raise ValueError("PlantParams.rest_rod_pressure_fraction must be < 1")
        if self.valve_dynamics not in ("none", "second_order"):
            raise ValueError(f"PlantParams.valve_dynamics must be 'none' or 'second_order', got {self.valve_dynamics!r}")
        if not isinstance(self.dac_bits, int) or isinstance(self.dac_bits, bool) or not 0 <= self.dac_bits <= 32:
            raise ValueError(f"PlantParams.dac_bits must be an int in [0, 32], got {self.dac_bits!r}")
        if not isinstance(self.substeps, int) or isinstance(self.substeps, bool) or self.substeps < 1:
            raise ValueError(f"PlantParams.substeps must be an int >= 1, got {self.substeps!r}")
        if not isinstance(self.sensors, SensorParams):
            raise ValueError("PlantParams.sensors must be a SensorParams")

    # derived -----------------------------------------------------------
    @property
    def flow_gain(self) -> float:
        """k_q = C_d w sqrt(2 / rho), eq. (11)."""
        return self.discharge_coefficient * self.area_gradient_m * math.sqrt(2.0 / self.oil_density_kg_m3)

    @property
    def spool_gain(self) -> float:
        """k_a (m per unit u)."""
        if self.spool_gain_m_per_v is not None:
            return float(self.spool_gain_m_per_v)
        return K_Q_K_A_PAPER / self.flow_gain

    @property
    def theta(self):
        """The paper's true theta = [beta/m, beta C_t/m, 1/m, beta k_q k_a/m]."""
        b, m = self.bulk_modulus_pa, self.piston_mass_kg
        return (b / m, b * self.leakage_m3_s_pa / m, 1.0 / m, b * self.flow_gain * self.spool_gain / m)

    def replace(self, **kw) -> "PlantParams":
        return dataclasses.replace(self, **kw)


def default_config_path() -> str:
    """``plant.yaml`` of the configuration directory (:func:`hexapod_kinematics.config.config_dir`)."""
    from hexapod_kinematics.config import config_dir
    return str(config_dir() / "plant.yaml")


def load_config(path: str | None = None) -> dict:
    """The mapping of ``plant.yaml`` (``path``, default :func:`default_config_path`);
    ConfigError (a ValueError) names a missing or bad file."""
    from hexapod_kinematics.config import read_yaml
    return read_yaml(path or default_config_path())


def _coerce(d: dict) -> dict:
    """YAML 1.1 reads '2.0e6' as a string: convert numeric-looking strings to float."""
    out = {}
    for k, v in d.items():
        if isinstance(v, str):
            try:
                v = float(v)
            except ValueError:
                pass
        out[k] = v
    return out


def params_from_dict(d: Mapping[str, Any], name: str = "custom") -> PlantParams:
    d = _coerce(dict(d))
    sens = SensorParams(**_coerce(dict(d.pop("sensors", {}) or {})))
    names = {f.name for f in dataclasses.fields(PlantParams)}
    unknown = set(d) - names
    if unknown:
        raise ValueError(f"unknown plant parameter(s): {sorted(unknown)}")
    d.setdefault("name", name)
    return PlantParams(sensors=sens, **d)


def load_profile(profile: str = "paper", path: str | None = None) -> PlantParams:
    """Plant parameters of a named profile (``paper`` or ``realistic``) from the YAML file.

    A profile may name a ``base`` profile whose values it overrides; the base-most
    profile overrides the nominal cylinder of ``table1.yaml``.
    """
    from hexapod_kinematics.config import nominal_cylinder

    cfg = load_config(path)
    profiles = cfg["profiles"]
    if profile not in profiles:
        raise ValueError(f"unknown plant profile {profile!r}; have {sorted(profiles)}")

    def resolve(n, seen=()):
        p = dict(profiles[n])
        base = p.pop("base", None)
        if base is None:
            return {**nominal_cylinder(), **p}
        if base in seen:
            raise ValueError(f"cyclic profile base {base!r}")
        out = resolve(base, seen + (n,))
        sens = dict(out.get("sensors", {}) or {})
        sens.update(p.pop("sensors", {}) or {})
        out.update(p)
        out["sensors"] = sens
        return out

    return params_from_dict(resolve(profile), name=profile)
