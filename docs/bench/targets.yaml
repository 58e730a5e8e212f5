# What docs/BENCHMARKS.md shows of each benchmark's recorded JSON (docs/bench/NAME.json,
# written by `scripts/bench.sh --save NAME`), and the targets. The page is rendered by
# `python -m hexapod_tools.bench_page` (the layout of this file is in that module's
# docstring); the figures come from the JSON only, never from here.
header: |
  # Benchmarks

  Back to the [README](../README.md).

  `scripts/bench.sh NAME` prints one JSON line per benchmark, the figure beside its
  baseline measured in the same run. This page is generated: `scripts/bench.sh --save NAME...`
  also writes each line, with the commit, the time, the machine's CPUs and its load
  average at the start and the end of the run, to `docs/bench/NAME.json`, and
  `python -m hexapod_tools.bench_page` renders this page from those files and
  `docs/bench/targets.yaml` (which figures, their baselines, the targets; "met" is computed
  from the recorded figure). To refresh all of it:
  `scripts/bench.sh --save all && python -m hexapod_tools.bench_page`
  (`graph` and `startup` want a quiet machine). A test (`test_bench_page`) fails when the
  page and the JSON disagree.

  The machine these run on is a shared 2-core one: wall times go up with the load, so
  compare each figure with its same-run baseline, and read the load beside it. The
  figures are of the numba-compiled kernels (earlier CPython runs are in the git history
  of this page).
footer: |
  ## Where the time goes

  The plant's control period is one compiled kernel call: the right-hand side (leg
  kinematics, M + m J^T J, Cholesky) evaluated four times per RK4 sub-step, plus
  numba's dispatch and the Python around it (the D/A stage, `measure`). numba's dispatch
  has a cost per call and per array argument, so each hot path is one call on a few
  packed arrays. scipy's root and solve_ivp call the same compiled
  residual, Jacobian and right-hand side as ours, so the baselines measure the solvers
  and integrators, not Python against compiled code.

  In the nodes rclpy dominates: its cost per message, not the compiled compute, sets the
  nodes' CPU, and the SingleThreadedExecutor costs several times the EventsExecutor per
  message (`recorder` above measures the two for the recorder).
  The lockstep graph's rate is bound by its two DDS hops and rclpy's message handling
  per step, not by the compute, which is why it is compared with a bare rclpy
  ping-pong between two processes measured in the same run. The realtime latency is two
  DDS hops (the bare transport, measured beside it) plus the controller node's time from
  receipt to the published command (the law, message conversion, reference shift,
  supervision, publishing). The nodes keep the EventsExecutor
  (`HEXAPOD_EXECUTOR=single` switches).
benchmarks:
  - name: kinematics
    title: forward kinematics at 500 Hz
    description: >-
      FK along the paper_sim reference at 500 Hz with `ForwardKinematicsSolver` (what
      kinematics_node uses; the previous solution as the guess), against
      `scipy.optimize.root` (hybr, the same compiled residual and analytic Jacobian, the
      same warm starts); and on random reachable poses with the stateless
      `forward_kinematics`.
    figures:
      - label: paper_sim, median solve
        key: paper_sim_500hz.stateful_solver.fk_median_us
        unit: us
        baseline: paper_sim_500hz.scipy_median_us
        baseline_label: scipy root
        target: {op: '<=', value: 5}
      - label: paper_sim, speed-up over scipy, medians
        key: paper_sim_500hz.stateful_solver.speedup_median
        unit: x
        target: {op: '>=', value: 30}
      - label: paper_sim, p99 solve
        key: paper_sim_500hz.stateful_solver.fk_p99_us
        unit: us
        baseline: paper_sim_500hz.scipy_p99_us
        baseline_label: scipy root
      - label: paper_sim, mean iterations
        key: paper_sim_500hz.stateful_solver.fk_mean_iterations
      - label: paper_sim, failures or off by > 1e-9
        key: paper_sim_500hz.stateful_solver.fk_failures_or_off_by_1e-9
        target: {op: '==', value: 0}
      - label: random poses, stateless, median solve
        key: fk_median_us
        unit: us
        baseline: scipy_median_us
        baseline_label: scipy root
      - label: random poses, speed-up over scipy
        key: speedup_median
        unit: x
  - name: plant
    title: plant model
    description: >-
      120 s of paper_sim, RK4 with the profile's sub-steps per 2 ms period, `step` +
      `measure` timed in a closed loop; the baseline is `solve_ivp` (DOP853, the loosest
      rtol as accurate as the plant) on the same compiled right-hand side over the first
      1 s, period by period.
    figures:
      - label: real-time factor, wall time
        key: rtf_plant
        format: '.1f'
        baseline: rtf_ivp
        baseline_label: solve_ivp
        target: {op: '>=', value: 200}
      - label: speed-up over solve_ivp, the 1 s span
        key: speedup_vs_ivp
        unit: x
        target: {op: '>=', value: 10}
      - label: real-time factor, fastest 1 s
        key: rtf_plant_best_1s
        format: '.1f'
      - label: real-time factor, process CPU time
        key: rtf_plant_cpu
        format: '.1f'
        baseline: rtf_ivp_cpu
        baseline_label: solve_ivp
      - label: time per period
        key: us_per_period
        unit: us
      - label: pose error against 64 sub-steps, 1 s
        key: plant_pose_err
        format: '.2g'
        baseline: ivp_pose_err
        baseline_label: solve_ivp
      - label: right-hand-side evaluations per period
        key: plant_rhs_evals_per_period
        baseline: ivp_rhs_evals_per_period
        baseline_label: solve_ivp
  - name: controller
    title: one controller step
    description: >-
      Median wall time of one `LegController.step` (checks, estimators, law, adaptation,
      NCFO's forward kinematics and observer) over a closed loop of paper_sim; the
      baseline is the bare compiled kernel call inside that step, timed in a second run of
      the same loop.
    figures:
      - label: NCFS step
        key: ncfs_step_us
        unit: us
        baseline: baseline_kernel_us.ncfs
        baseline_label: its kernel
        target: {op: '<=', value: 20}
      - label: NCFO step
        key: ncfo_step_us
        unit: us
        baseline: baseline_kernel_us.ncfo
        baseline_label: its kernel
        target: {op: '<=', value: 20}
      - label: PID step
        key: pid_step_us
        unit: us
        baseline: baseline_kernel_us.pid
        baseline_label: its kernel
        target: {op: '<=', value: 20}
      - label: NCFO's forward kinematics inside its kernel
        key: ncfo_forward_kinematics_us
        unit: us
      - label: step p99
        key: step_p99_us
        unit: us
  - name: closed_loop
    title: offline closed loop
    description: >-
      paper_sim with NCFS for 100 s through `simulate.run_scenario` (the offline
      simulator), with the time per step split into plant, controller, kinematics
      (trajectory and leg references) and recording.
    figures:
      - label: real-time factor
        key: real_time_factor
        format: '.1f'
        target: {op: '>=', value: 50}
      - label: time per step
        key: per_step_us
        unit: us
      - label: wall time
        key: wall_time_s
        unit: s
  - name: graph
    title: the ROS graph
    description: >-
      The four nodes in lockstep (paper_sim, NCFS, 10 s) against the offline simulator
      and a bare rclpy ping-pong between two processes; then realtime (NCFS, 20 s after
      the warm-up, SCHED_FIFO where allowed) against a bare 500 Hz timer, the bare
      transport of its two hops and the offline loop over the same span; then the same
      without the real-time policy.
    figures:
      - label: lockstep real-time factor
        key: lockstep_graph.real_time_factor
        format: '.2f'
        baseline: ping_pong_floor.real_time_factor
        baseline_label: bare ping-pong floor
        target: {op: '>=', value: 3}
      - label: lockstep, fraction of the ping-pong floor
        key: targets.lockstep_vs_ping_pong
        format: '.2f'
        target: {op: '>=', value: 0.5}
      - label: offline simulator real-time factor, same span
        key: offline_simulator.real_time_factor
        format: '.1f'
      - label: realtime rate
        key: realtime_graph.mean_rate_hz
        unit: Hz
        format: '.2f'
        target: {op: between, value: [495, 505]}
      - label: realtime overruns, fraction of periods
        key: realtime_graph.overrun_fraction
        format: '.4f'
        target: {op: '<', value: 0.01}
      - label: realtime safe steps, fraction
        key: realtime_graph.safe_state_fraction
        format: '.4f'
      - label: realtime period error p99
        key: realtime_graph.period_error_p99_ms
        unit: ms
        format: '.3f'
        baseline: bare_timer_events.p99_ms
        baseline_label: bare 500 Hz timer, EventsExecutor
      - label: realtime sensor-to-command latency p99
        key: realtime_graph.sensor_to_command_latency_p99_ms
        unit: ms
        format: '.3f'
        baseline: realtime_graph.bare_two_hop_p99_ms
        baseline_label: bare transport, two hops
        target: {op: '<=', value: 0.5}
      - label: realtime latency p99 above the bare transport
        key: realtime_graph.latency_p99_above_bare_ms
        unit: ms
        format: '.3f'
        target: {op: '<=', value: 0.1}
      - label: realtime max leg error
        key: realtime_graph.leg_error_max_mm
        unit: mm
        format: '.3f'
        baseline: offline_realtime_window.leg_error_max_mm
        baseline_label: offline loop, same span
      - label: realtime max leg error over the offline loop's
        key: realtime_graph.leg_error_max_vs_lockstep
        unit: x
        format: '.2f'
        target: {op: '<=', value: 2}
      - label: realtime CPU, the graph's processes
        key: realtime_graph.cpu_cores
        unit: cores
        format: '.2f'
        target: {op: '<=', value: 0.8}
      - label: without the real-time policy, max leg error over the offline loop's
        key: realtime_graph_no_rt.leg_error_max_vs_lockstep
        unit: x
        format: '.2f'
        target: {op: '<=', value: 1.5}
      - label: views on (scene + live server + client), overrun fraction, median on minus off
        key: views_effect.overrun_fraction.difference
        format: '.4f'
        baseline: views_effect.overrun_fraction.spread
        baseline_label: spread of the runs without
      - label: views on, latency p99, median on minus off
        key: views_effect.sensor_to_command_latency_p99_ms.difference
        unit: ms
        format: '.3f'
        baseline: views_effect.sensor_to_command_latency_p99_ms.spread
        baseline_label: spread of the runs without
  - name: recorder
    title: the bag recorder
    description: >-
      The seven per-step topics published at 500 Hz for 10 s into an MCAP bag by
      `recorder_node` on the EventsExecutor (what it uses), against the same recorder on
      the SingleThreadedExecutor in the same run: its CPU time while the messages come,
      and the messages in the closed bag.
    figures:
      - label: CPU per message
        key: recorder.cpu_us_per_message
        unit: us
        baseline: baseline_single_threaded.cpu_us_per_message
        baseline_label: SingleThreadedExecutor
      - label: CPU at 500 Hz
        key: recorder.cores_at_500_hz
        unit: cores
        baseline: baseline_single_threaded.cores_at_500_hz
        baseline_label: SingleThreadedExecutor
      - label: messages recorded
        key: recorder.recorded
        baseline: baseline_single_threaded.recorded
        baseline_label: SingleThreadedExecutor
      - label: messages published
        key: recorder.published
  - name: startup
    title: start-up
    description: >-
      All kernels compiled from an empty numba cache, then loaded from it; each node from
      `Popen` to its `ready` log line with the workspace's cache warm, against a bare
      rclpy node process.
    figures:
      - label: slowest node to ready
        key: node_warm_start_s
        unit: s
        format: '.2f'
        baseline: bare_rclpy_node_start_s
        baseline_label: bare rclpy node
        target: {op: '<=', value: 2}
      - label: each node to ready
        key: nodes_s
        unit: s
        format: '.2f'
      - label: cold compile, the whole process
        key: cold_compile_s
        unit: s
        format: '.1f'
      - label: warm load from the cache, the whole process
        key: warm_load_s
        unit: s
        format: '.1f'
  - name: flood
    title: the realtime graph under a flood
    description: >-
      A rogue process floods one input of the realtime graph (ValveCommands with `writer`
      empty, as `ros2 topic pub -r` sends them; `--topic` for the others) at up to 10x the
      loop rate for 5 s; the controller's timing and the counters in the 5 s before (the
      machine's own noise), during and after the flood.
    figures:
      - label: flood rate reached
        key: sent_rate_hz
        unit: Hz
        format: '.0f'
        target: {op: '>=', value: 4750}
      - label: controller rate during the flood
        key: flood.mean_rate_hz
        unit: Hz
        format: '.2f'
        baseline: before.mean_rate_hz
        baseline_label: before the flood
      - label: period error p99 during the flood
        key: flood.period_error_p99_ms
        unit: ms
        format: '.3f'
        baseline: before.period_error_p99_ms
        baseline_label: before the flood
      - label: safe-state fraction during the flood
        key: flood.safe_state_fraction
        format: '.4f'
        baseline: before.safe_state_fraction
        baseline_label: before the flood
        target: {op: '<=', value: 0}
      - label: back on the figures after the flood
        key: recovery_s
        unit: s
        format: '.2f'
        target: {op: '<=', value: 1}
      - label: plant CPU during the flood
        key: flood.cpu_cores_by_process.plant_node
        unit: cores
        baseline: before.cpu_cores_by_process.plant_node
        baseline_label: before the flood
