# controller_node (hexapod_control) parameters, a ROS 2 params file:
#   ros2 run hexapod_control controller_node --ros-args \
#     --params-file config/geometry.yaml --params-file config/controller_node.yaml
# The gains (ncfs.*, ncfo.*, pid.*) and the controller's model (hydraulics.*,
# estimators.*) default to config/controllers.yaml (parameter controllers_file); set them
# here only to override, e.g. `pid.kp_v_per_m: 500.0`. `ros2 param describe` gives ranges.
# clock_mode and mode are left to the command line (scripts/graph.sh passes them): a
# node-specific entry here would take precedence over a `-p` on the command line.
controller_node:
  ros__parameters:
    control_period_s: 0.002      # read-only, 500 Hz; must equal estimators.sample_time_s
    # clock_mode: realtime       # read-only: realtime (wall-clock timer) | lockstep (one step per LegState, /clock)
    # mode: ncfs                 # dynamic: ncfs | ncfo | pid (bumpless switch)
    switch_blend_s: 0.05         # dynamic: blend into ncfs/ncfo after a switch or a safe state (s)
    watchdog_periods: 3          # read-only, realtime: safe state after this many periods without a fresh LegState
    realtime:
      delay_compensation: true   # dynamic: NCFS/NCFO predict over the estimated sample-to-command delay
      max_reference_shift_s: 0.03  # read-only: LegState/LegReference stamps further apart give the safe output
      reference_timeout_s: 0.02    # read-only: safe state when the newest LegReference is older (s); shorter gaps are bridged
    # controllers_file: /path/to/controllers.yaml   # read-only; default: the workspace's config/controllers.yaml
