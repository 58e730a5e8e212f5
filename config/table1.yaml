# The rig's nominal cylinder: Pi & Wang (2011) Table 1 [T1] and documented choices, SI.
# The plant profiles (plant.yaml) and the controller's model of the cylinder
# (controllers.yaml, section hydraulics) both start from these values; a profile or a
# scenario overrides one of them on purpose (an uncertainty study varies one side only).
cylinder:
  cap_area_m2: 4.03e-3            # [T1] A1
  rod_area_m2: 2.03e-3            # [T1] A2
  stroke_m: 0.5                   # [T1] L
  area_gradient_m: 0.008          # [T1] w
  bulk_modulus_pa: 690.0e+6       # [T1] beta_e
  supply_pressure_pa: 2.0e+6      # [T1] P_s, 2 MPa as printed
  tank_pressure_pa: 0.0           # paper: P_r = 0
  piston_mass_kg: 20.0            # [T1] m
  cap_dead_volume_m3: 2.0e-4      # V10: end-of-stroke chamber + ports/manifold + ~0.5 m of 3/4" hose (0.14 L)
  rod_dead_volume_m3: 2.0e-4      # V20: same reasoning
