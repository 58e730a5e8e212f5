"""Topic names of the hexapod graph (types and rates: docs/DESIGN.md, README)."""

SETPOINT = '/hexapod/setpoint'
LEG_REFERENCE = '/hexapod/leg_reference'
LEG_STATE = '/hexapod/leg_state'
PLANT_TRUTH = '/hexapod/plant/truth'
VALVE_COMMAND = '/hexapod/valve_command'
CONTROLLER_STATUS = '/hexapod/controller/status'
POSE_ESTIMATE = '/hexapod/pose_estimate'
RUN_INFO = '/hexapod/run_info'
RECORDER_READY = '/hexapod/recorder/ready'
DIAGNOSTICS = '/diagnostics'
CLOCK = '/clock'
