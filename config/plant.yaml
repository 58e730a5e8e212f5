# Hydraulic plant profiles and disturbance scenarios (hexapod_plant).
# One file on purpose: the plant node and the library load both sections from here.
# SI units; pressures are gauge pressures relative to the tank (paper: P_r = 0).
# Every profile starts from the nominal cylinder of config/table1.yaml (Pi & Wang (2011)
# Table 1); the values here are documented choices (reason/source in the comment).
# See hexapod_plant/params.py.
profiles:
  paper:
    # "the equations as written": b = 0, C_t = 0, no valve dynamics, no noise; the
    # cylinder of table1.yaml.
    discharge_coefficient: 0.62     # sharp-edged orifice, turbulent (Merritt 1967)
    oil_density_kg_m3: 850.0        # ISO VG 32/46 mineral oil near 40 C
    spool_gain_m_per_v: null        # null -> k_a = 7.1014e-8 / k_q = 2.952e-4 m/V, so theta4 = 2.45 (paper Sec. 4)
    leakage_m3_s_pa: 0.0            # C_t = 0 (paper: theta2 = 0)
    dp_reg_pa: 1.0e+4                # orifice-law regularization band (0.5 % of P_s); effect < sensor LSB (test)
    min_pressure_pa: 0.0            # cavitation floor: anti-cavitation check valves to tank
    relief_pressure_pa: 3.0e+6       # cross-port relief at 1.5 P_s
    u_max: 10.0                     # valve command saturation (V): x_v max 2.95 mm, 60 L/min at full drop
    dac_bits: 0                     # valve command D/A converter resolution over +-u_max (0: continuous)
    viscous_n_s_m: 0.0              # b = 0 (paper eq. 14-18 assume b = 0)
    coulomb_n: 0.0
    coulomb_velocity_m_s: 1.0e-3    # tanh smoothing velocity (only used if coulomb_n > 0)
    valve_dynamics: none            # paper: x_v = k_a u
    valve_bandwidth_hz: 120.0
    valve_damping: 0.7
    stop_stiffness_n_m: 1.0e+8       # steel end stop; 80 um penetration at A1 P_s = 8.1 kN
    stop_damping_n_s_m: 5.0e+4       # ~0.2 damping ratio on ~150 kg, inside the RK4 stability region at h = 0.5 ms
    rest_rod_pressure_fraction: 0.5 # reset: P2 = 0.5 P_s (stiff column, room both ways); P1 from the static force
    substeps: 4                     # RK4 sub-steps per 2 ms period (h = 0.5 ms): converged (docs/FINDINGS.md)
    sensors: {}                     # ideal measurements
  realistic:
    base: paper
    leakage_m3_s_pa: 2.0e-13        # 0.4 L/min at 2 MPa across the piston seal (worn-but-serviceable)
    viscous_n_s_m: 1000.0           # seal + oil viscous friction of a 63.5 mm servo cylinder
    coulomb_n: 150.0                # seal Coulomb friction, ~2 % of the 8.1 kN A1 P_s thrust (typical servo-cylinder seals)
    coulomb_velocity_m_s: 1.0e-3    # tanh(v / 1 mm/s) smoothing
    valve_dynamics: second_order    # x_v'' = w^2 (k_a u - x_v) - 2 zeta w x_v'
    valve_bandwidth_hz: 120.0       # Moog J661: -90 deg phase at roughly 100-160 Hz (40 % input), mid value
    valve_damping: 0.7              # usual 2nd-order fit of servo-valve data sheets
    dac_bits: 12                    # paper Sec. 5: PCL-726, six 12-bit D/A outputs, +-10 V -> LSB 4.9 mV
    sensors:
      position_noise_std_m: 1.0e-5    # magnetostrictive transducer, ~10 um repeatability
      pressure_noise_std_pa: 5.0e+3    # 0.1 % of a 5 MPa transducer
      force_noise_std_n: 5.0          # 0.025 % of a 20 kN load cell + amplifier noise
      adc_bits: 16                    # paper Sec. 5: two PCI-1716L 16-bit A/D cards carry the 25 signals (params.py)
      position_range_m: 0.5           # stroke 0..0.5 m -> LSB 7.6 um
      pressure_range_pa: 5.0e+6        # 0..5 MPa -> LSB 76 Pa
      force_range_n: 2.0e+4            # -10..+10 kN -> LSB 0.31 N
      lpf_cutoff_hz: 100.0            # first-order anti-alias low-pass (paper: "all signals low-pass filtered")
disturbances:
  none:
    kind: none
  paper:                            # eq. (43), in every actuator
    kind: paper
    onset_s: 60.0
    amplitude_n: 2500.0
    omega_rad_s: 3.141592653589793
  payload_step:                     # 100 kg set on the platform centre at t0 (weight only)
    kind: payload_step
    mass_kg: 100.0
    t0_s: 60.0
    ramp_s: 0.0
  random:                           # band-limited noise, 300 N rms below 5 Hz, per leg independent
    kind: random
    std_n: 300.0
    bandwidth_hz: 5.0
    n_components: 32
    seed: 0
